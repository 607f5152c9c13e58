"""Command line: ``heave-gym COMMAND [options]`` (console script, see pyproject.toml).

Commands:
    seastates    plot each sea-state preset's platform heave and pitch (like the paper's
                 Fig. 7) and print the presets' full- and lab-scale figures.
    benchmark    the classical controller, its ablations and the passive case on held-out
                 waves: table, JSON and plots (the main job).
    operability  compensation ratio and joint margin over a grid of Hs × T1 (weather window).
    faults       the fault matrix: each fault kind at two levels, per controller and agent.
    sensitivity  which assumed plant parameters matter: tornado, Morris and Sobol indices.
    robustness   the controllers over random plants of the plausible or randomisation box.
    train        a residual RL agent (SAC, TD3, PPO) on top of the classical controller.
    evaluate     a trained agent beside the classical controller, pure RL and passive.
    sweep        a training campaign: a grid of trainings as Ray Tune trials.

Each command is a module of this package with ``add(subparsers)``, which registers its
parser, and ``run(args) -> int``, its handler; the options they share are in
:mod:`heave_gym.cli.options`. Outputs are written atomically (:func:`heave_gym.io.write_atomic`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from heave_gym import __version__
from heave_gym.cli import (
    benchmark,
    evaluate,
    faults,
    operability,
    seastates,
    sensitivity,
    sweep,
    train,
)
from heave_gym.cli.options import OneLineParser, UsageError, assignment
from heave_gym.config import ConfigError

__all__ = ["assignment", "build_parser", "main"]

COMMANDS = (seastates, benchmark, operability, faults, sensitivity, train, evaluate, sweep)


def build_parser() -> argparse.ArgumentParser:
    """The ``heave-gym`` parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog="heave-gym",
        description="Heave-compensated redundant hydraulic manipulator on a wave-driven base.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=OneLineParser
    )
    for command in COMMANDS:
        command.add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``heave-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return args.func(args)
    except (ConfigError, UsageError) as exc:
        print(f"heave-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
