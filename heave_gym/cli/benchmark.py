"""``heave-gym benchmark``: the classical controller, its ablations and the passive case on
held-out waves (the main job): table, JSON, per-run files and plots."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from heave_gym.cli.options import (
    checked_overrides,
    compile_first,
    controller_list,
    executor_of,
    executor_report,
    name_list,
    progress_bar,
    recorded_command,
    sweep_options,
)
from heave_gym.config import Config, load_config
from heave_gym.controller import ABLATIONS
from heave_gym.evaluation import split_seeds

#: the paper's controller, the stronger baseline, then the paper's ablations
DEFAULT = ["classical", "enhanced", *(name for name in ABLATIONS if name != "classical")]


def add(sub: argparse._SubParsersAction) -> None:
    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "benchmark", help="benchmark the classical controllers and the ablations (main job)",
        description="Run the paper's classical controller, the stronger baseline (enhanced), "
        "each ablation and the passive case (valves closed) on held-out wave seeds; print a "
        "table (mean and 95 % CI over seeds) and write summary.json, summary.md, per-run JSON "
        "(runs/), the traces the plots use (traces/) and the plots into the output folder.",
    )  # fmt: skip
    p.add_argument(
        "--sea-states",
        type=name_list(presets, "sea states"),
        default=None,
        help=f"comma-separated presets (default: waves.preset); of {', '.join(presets)}",
    )
    p.add_argument(
        "--controllers",
        type=controller_list,
        default=DEFAULT,
        help=f"comma-separated names (default all of {', '.join(DEFAULT)}) or import paths "
        "module:Controller of your own; the passive case always runs (the ratio needs it)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")  # fmt: skip
    sweep_options(p, seeds=20, out="results/benchmark")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from heave_gym.benchmark import run_sweep
    from heave_gym.results import Run, aggregate, summary_markdown, write_summary

    config, overrides = checked_overrides(args)
    executor = executor_of(args)  # before any work: a missing extra fails at once
    presets = args.sea_states or [config.waves.preset]
    controllers = list(dict.fromkeys([*args.controllers, "passive"]))
    compile_first(executor, controllers)
    seeds = split_seeds("test", args.seeds)
    duration = args.duration or config.sim.episode_duration
    runs = [Run("default", p, c, s) for p in presets for c in controllers for s in seeds]
    traces = [Run("default", p, c, seeds[0]).key for p in presets for c in controllers]
    update, close = progress_bar(args, "benchmark")
    start = time.perf_counter()
    try:
        records = run_sweep(str(args.config) if args.config else None, {"default": overrides},
                            runs, duration, args.out, executor=executor, traces=traces,
                            progress=update)  # fmt: skip
    finally:
        close()
    executor_report(executor)
    results = aggregate(records, "default", presets, controllers, seeds)
    markdown = summary_markdown(results, len(seeds), duration)
    summary = {"command": recorded_command(args.argv),
               "seeds": seeds, "duration": duration, "overrides": overrides,
               "controllers": controllers, "sea_states": presets, "results": results}  # fmt: skip
    write_summary(args.out, summary, markdown)
    print(markdown)
    if not args.no_plots:
        plots_of_benchmark(args.out, config, presets, controllers, seeds[0], summary)
    made = "summary.json, summary.md, runs/, traces/" + ("" if args.no_plots else ", plots/")
    print(f"wrote {args.out}/ ({made}) in {time.perf_counter() - start:.0f} s")
    return 0


def plots_of_benchmark(
    out: Path,
    config: Config,
    presets: list[str],
    controllers: list[str],
    seed: int,
    summary: dict,
) -> None:
    from heave_gym import plots
    from heave_gym.benchmark import load_trace
    from heave_gym.results import Run

    man = config.manipulator
    for preset in presets:
        tr = {c: load_trace(out, Run("default", preset, c, seed)) for c in controllers}
        main = tr.get("classical", tr[controllers[0]])
        folder = out / "plots" / preset
        plots.plot_base_motion(main, folder / "base_motion.png")
        plots.plot_pressures(main, folder / "pressures.png", config.hydraulics.supply_pressure)
        pick = [c for c in ("classical", "no_nullspace") if c in tr] or controllers[:1]
        plots.plot_joints({c: tr[c] for c in pick}, folder / "joints.png", man.q_min, man.q_max)
        pick = [c for c in ("classical", "passive") if c in tr]
        plots.plot_errors({c: tr[c] for c in pick}, folder / "errors.png")
        plots.plot_controllers(summary, folder / "controllers.png", preset)
