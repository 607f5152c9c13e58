"""``heave-gym sensitivity`` and ``heave-gym robustness``: which assumed parameters decide the
controllers' compensation, and how the controllers hold over a box of plants
(:mod:`heave_gym.sensitivity`)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from heave_gym.cli.options import (
    UsageError,
    checked_overrides,
    compile_first,
    controller_list,
    executor_of,
    executor_report,
    positive_int,
    progress_bar,
    recorded_command,
    require,
    sweep_options,
)
from heave_gym.config import load_config
from heave_gym.evaluation import split_seeds

#: the study's default episode length, s: 25 s measured after the 5 s ramp-in
DURATION = 30.0
CONTROLLERS = ["classical", "enhanced"]


def _common(p: argparse.ArgumentParser, out: str) -> None:
    presets = list(load_config().waves.presets)
    p.add_argument("--controllers", type=controller_list, default=CONTROLLERS,
                   help="comma-separated controllers (default classical,enhanced); the "
                   "passive case always runs on the same plants")  # fmt: skip
    p.add_argument("--sea-state", choices=presets, default=None,
                   help="the sea state (default: waves.preset)")  # fmt: skip
    p.add_argument("--sample-seed", type=int, default=0,
                   help="seed of the plants' sampling (default 0)")  # fmt: skip
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    sweep_options(p, seeds=3, out=out, duration=DURATION)


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sensitivity", help="which assumed parameters matter: tornado, Morris and Sobol",
        description="Global sensitivity of the controllers' compensation to every plant "
        "parameter with a plausible range (the parameter file's 'plausible' entries): each "
        "alone at its ends (tornado), Morris elementary effects over all, then Sobol first-"
        "order and total indices over each controller's most influential ones (SALib). The "
        "controllers keep their nominal model; outputs RMS error, compensation ratio and "
        "stability on held-out seeds. Writes summary.json, summary.md and plots.",
    )  # fmt: skip
    p.add_argument("--trajectories", type=positive_int, default=12,
                   help="Morris trajectories (default 12: 12 (k + 1) plants)")  # fmt: skip
    p.add_argument("--levels", type=positive_int, default=4,
                   help="Morris grid levels (default 4)")  # fmt: skip
    p.add_argument("--sobol-factors", type=positive_int, default=10,
                   help="factors of the Sobol stage per controller, by Morris mu* (default 10)")
    p.add_argument("--sobol-samples", type=positive_int, default=128,
                   help="Sobol base samples N, a power of two (default 128: N (d + 2) plants)")
    _common(p, "results/sensitivity")
    p.set_defaults(func=run_sensitivity)
    p = sub.add_parser(
        "robustness", help="robustness map: the controllers over random plants of a box",
        description="Each controller (with the passive case) over uniform random plants of "
        "the plausible box (every 'plausible' range) or the randomisation box (env.randomize), "
        "their nominal model unchanged: the fraction of stable plants and the compensation "
        "ratio's median, 5th percentile and worst. Writes summary.json, summary.md and a plot.",
    )  # fmt: skip
    p.add_argument("--box", choices=["plausible", "randomization"], default="plausible",
                   help="the plants' box (default plausible)")  # fmt: skip
    p.add_argument("--samples", type=positive_int, default=200,
                   help="random plants (default 200)")  # fmt: skip
    _common(p, "results/robustness")
    p.set_defaults(func=run_robustness)


def _study(args: argparse.Namespace) -> Any:
    from heave_gym.sensitivity import Study

    config, overrides = checked_overrides(args)
    executor = executor_of(args)  # before any work: a missing extra fails at once
    compile_first(executor, list(args.controllers))
    return Study(config, str(args.config) if args.config else None, overrides,
                 list(args.controllers), args.sea_state or config.waves.preset,
                 split_seeds("test", args.seeds), args.duration, args.out, executor,
                 lambda label: progress_bar(args, label))  # fmt: skip


def _settings(args: argparse.Namespace, study: Any) -> dict[str, Any]:
    from heave_gym.sensitivity import TAIL, UNSTABLE

    return {"command": recorded_command(args.argv), "controllers": study.controllers,
            "sea_state": study.preset, "seeds": study.seeds, "duration": study.duration,
            "overrides": study.overrides, "sample_seed": args.sample_seed,
            "stability": {"tail_s": TAIL, "fraction_of_passive": UNSTABLE}}  # fmt: skip


def _cost(study: Any) -> str:
    """What the sweeps of this invocation cost (printed, not written: the files are the
    same whatever the machine), per stage and per episode."""
    parts = [f"{stage} {v['episodes']} episodes in {v['wall_s']:.0f} s"
             + (f" ({v['wall_s'] / v['episodes']:.3f} s each)" if v["episodes"] else "")
             for stage, v in study.seconds.items()]  # fmt: skip
    return "cost of this run (episodes found on disk not counted): " + "; ".join(parts)


def run_sensitivity(args: argparse.Namespace) -> int:
    from heave_gym import plots
    from heave_gym.sensitivity import run_study, study_markdown

    require("sensitivity", "SALib", why=" (the Morris and Sobol stages)")
    if args.sobol_samples & (args.sobol_samples - 1):
        raise UsageError(f"argument --sobol-samples: {args.sobol_samples} is not a power of two")
    study = _study(args)
    start = time.perf_counter()
    result = run_study(study, args.trajectories, args.levels, args.sobol_factors,
                       args.sobol_samples, args.sample_seed)  # fmt: skip

    def draw(summary: dict[str, Any]) -> str:
        folder = args.out / "plots"
        plots.plot_tornado(summary["tornado"], folder / "tornado.png")
        plots.plot_morris(summary["morris"], study.controllers, folder / "morris.png")
        plots.plot_morris(summary["morris"], study.controllers, folder / "morris_log.png",
                          "log_rms_e")  # fmt: skip
        plots.plot_sobol(summary["sobol"], study.controllers, folder / "sobol.png")
        plots.plot_sobol(summary["sobol"], study.controllers, folder / "sobol_log.png",
                         "log_rms_e")  # fmt: skip
        return "plots/"

    return _finish(args, study, result, study_markdown, draw, start)


def run_robustness(args: argparse.Namespace) -> int:
    from heave_gym import plots
    from heave_gym.sensitivity import robustness_markdown
    from heave_gym.sensitivity import run_robustness as robustness

    study = _study(args)
    start = time.perf_counter()
    result = robustness(study, args.box, args.samples, args.sample_seed)

    def draw(summary: dict[str, Any]) -> str:
        plots.plot_robustness(summary, study.controllers, args.out / "robustness.png")
        return "robustness.png"

    return _finish(args, study, result, robustness_markdown, draw, start)


def _finish(args: argparse.Namespace, study: Any, result: dict[str, Any],
            markdown_of: Callable[[dict[str, Any]], str],
            draw: Callable[[dict[str, Any]], str], start: float) -> int:  # fmt: skip
    """The summary files, the table on stdout, the plots, the cost and what was written."""
    from heave_gym.results import write_summary

    executor_report(study.executor)
    summary = {**_settings(args, study), **result}
    markdown = markdown_of(summary)
    write_summary(args.out, summary, markdown)
    print(markdown)
    made = "summary.json, summary.md, runs/" + ("" if args.no_plots else ", " + draw(summary))
    print(_cost(study))
    print(f"wrote {args.out}/ ({made}) in {time.perf_counter() - start:.0f} s")
    return 0
