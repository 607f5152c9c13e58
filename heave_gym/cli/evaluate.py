"""``heave-gym evaluate``: a trained agent beside the classical controller, pure RL and the
passive case on held-out waves."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from heave_gym.cli.options import (
    UsageError,
    checked_steps,
    controller_list,
    executor_of,
    executor_options,
    executor_report,
    name_list,
    plural,
    require,
    seeds_and_duration,
    trust_option,
    writable,
)
from heave_gym.config import load_config
from heave_gym.randomize import randomize_mode


def add(sub: argparse._SubParsersAction) -> None:
    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "evaluate", help="compare a trained agent with the classical controller",
        description="Evaluate a trained residual agent beside the classical controller, a "
        "pure-RL agent (--pure-model) and the passive case on held-out wave seeds: the "
        "benchmark's metrics and table, mean and 95 % CI, per sea state. Needs the rl extra: "
        "pip install 'heave-gym[rl]'.",
    )  # fmt: skip
    p.add_argument("--model", type=Path, required=True, help="the residual agent's model.zip")
    p.add_argument("--pure-model", type=Path, default=None, help="a pure-RL agent's model.zip")
    p.add_argument(
        "--sea-states",
        type=name_list(presets, "sea states"),
        default=["moderate", "rough"],
        help="default moderate,rough",
    )
    seeds_and_duration(p, seeds=20)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/evaluate"),
        help="output folder (default results/evaluate)",
    )
    p.add_argument("--randomize", choices=["on", "off", "plausible"], default=None,
                   help="domain randomisation: on (the env.randomize box), off or plausible "
                   "(every plant leaf's plausible range) (default: as trained)")  # fmt: skip
    p.add_argument(
        "--controllers",
        type=controller_list,
        default=[],
        help="more controllers to run alone beside the agent: comma-separated names or "
        "import paths module:Controller (the one it was trained on always runs)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    trust_option(p)
    executor_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    require("rl", "stable_baselines3", "torch")
    from heave_gym.env import make_config
    from heave_gym.rl import ModelError, evaluate

    checked_steps(make_config(None, {}), args.duration)
    overrides = {} if args.randomize is None else {"randomize": randomize_mode(args.randomize)}
    out = args.out
    writable(out)  # before any model is loaded
    executor = executor_of(args)
    paths = [m for m in (args.model, args.pure_model) if m]
    for path in paths:
        if not path.is_file():
            raise UsageError(f"argument --model: {path}: no such model file")
    how = ("in full, unpickling its objects (--trust-model)" if args.trust_model
           else "its policy's weights only")  # fmt: skip
    replaced = " (replacing the results there)" if (out / "summary.json").exists() else ""
    print(f"heave-gym evaluate: loading {' and '.join(map(str, paths))}, {how}; writing "
          f"{out}/{replaced}", file=sys.stderr)  # fmt: skip
    try:
        summary = evaluate(args.model, out, presets=args.sea_states, n_seeds=args.seeds,
                           duration=args.duration, pure_path=args.pure_model,
                           env_overrides=overrides, controllers=args.controllers,
                           progress=not args.no_progress, executor=executor,
                           trust=args.trust_model)  # fmt: skip
    except ModelError as exc:
        print(f"heave-gym evaluate: error: {exc}", file=sys.stderr)
        return 2
    executor_report(executor)
    print((out / "summary.md").read_text())
    seeds = plural(len(summary["seeds"]), "seed")
    print(f"wrote {out}/ (summary.json, summary.md, plots) for {seeds}")
    return 0
