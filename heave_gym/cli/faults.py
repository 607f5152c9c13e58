"""``heave-gym faults``: the fault matrix, each fault kind at two levels on held-out waves,
for the paper's controller, the stronger baseline, the passive case and a trained agent."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from heave_gym.cli.options import (
    UsageError,
    checked_overrides,
    compile_first,
    controller_list,
    executor_of,
    executor_report,
    name_list,
    positive_float,
    progress_bar,
    recorded_command,
    require,
    sweep_options,
    trust_option,
)
from heave_gym.config import load_config
from heave_gym.evaluation import split_seeds
from heave_gym.fault_matrix import LEVELS


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "faults", help="the fault matrix: every fault kind at two levels, per controller",
        description="Run each fault kind at two levels (heave_gym.fault_matrix.LEVELS), and "
        "no fault, on held-out waves for the given controllers, the passive case and, with "
        "--model, trained residual agents: RMS and peak tool-point error while the fault "
        "acts, time above 10 mm, time to recover, time beyond a joint or pressure limit, "
        "detection by a fault-detecting controller; a table per metric, summary.json, "
        "per-run JSON (runs/, resumed) and a heat map (faults.png).",
    )  # fmt: skip
    p.add_argument(
        "--kinds",
        type=name_list(list(LEVELS), "fault kinds"),
        default=list(LEVELS),
        help="comma-separated fault kinds (default all)",
    )
    p.add_argument(
        "--controllers",
        type=controller_list,
        default=["classical", "supervised", "enhanced"],
        help="comma-separated controllers (default classical,supervised,enhanced) or import "
        "paths; the passive case always runs",
    )
    p.add_argument(
        "--model", type=model_row, action="append", default=[], metavar="[NAME=]ZIP",
        help="a trained residual agent's zip, its row NAME (default 'residual'); repeatable "
        "(needs the rl extra)",
    )  # fmt: skip
    trust_option(p)
    p.add_argument(
        "--sea-state", default="moderate", choices=list(load_config().waves.presets),
        help="the sea state (default moderate)",
    )  # fmt: skip
    p.add_argument("--onset", type=positive_float, default=20.0,
                   help="each fault's onset, s (default 20)")  # fmt: skip
    p.add_argument(
        "--fault-duration",
        type=positive_float,
        default=10.0,
        help="each fault's duration, s, unless its level sets one (default 10)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the heat map")
    sweep_options(p, seeds=5, out="results/faults")
    p.set_defaults(func=run)


def model_row(text: str) -> tuple[str, Path]:
    """``[NAME=]ZIP`` as (row name, path); the name defaults to ``residual``."""
    name, sep, path = text.rpartition("=")
    name = name.strip() if sep else "residual"
    if not name or not path.strip() or ":" in name or "/" in name:
        raise argparse.ArgumentTypeError(f"expected [NAME=]ZIP, got {text!r}")
    return name, Path(path.strip())


def run(args: argparse.Namespace) -> int:
    from heave_gym import fault_matrix, plots
    from heave_gym.benchmark import run_sweep
    from heave_gym.results import Run, aggregate, write_summary

    config, overrides = checked_overrides(args)
    executor = executor_of(args)  # before any work: a missing extra fails at once
    duration = args.duration or config.sim.episode_duration
    if not config.waves.ramp_time < args.onset < duration:
        raise UsageError(f"argument --onset: {args.onset:g} s must lie after the ramp-in "
                         f"({config.waves.ramp_time:g} s) and before the episode's end "
                         f"({duration:g} s)")  # fmt: skip
    preset = args.sea_state
    seeds = split_seeds("test", args.seeds)
    faults = {name: {**overrides, **cell}
              for name, cell in fault_matrix.cells(args.kinds, args.onset,
                                                   args.fault_duration).items()}  # fmt: skip
    cells = {fault_matrix.HEALTHY: dict(overrides), **faults}
    for cell in cells.values():
        load_config(args.config, overrides=cell)  # fail early, naming the key
    models = dict(args.model)
    if len(models) < len(args.model):
        raise UsageError("argument --model: two models with one row name")
    clash = set(models) & {*args.controllers, "passive"}
    if clash:
        raise UsageError(f"argument --model: row name {sorted(clash)[0]!r} is a controller's")
    policies = {}
    for name, path in models.items():
        require("rl", "stable_baselines3", "torch")
        if not path.is_file():
            raise UsageError(f"argument --model: {path} is not a file")
        policies[name] = {"model": str(path), "env": {"randomize": False},
                          "trust": args.trust_model}  # fmt: skip
    rows = list(dict.fromkeys([*args.controllers, *models, "passive"]))
    compile_first(executor, [*args.controllers, "passive"], faults=True)
    runs = [Run(c, preset, k, s) for c in cells for k in rows for s in seeds]
    update, close = progress_bar(args, "faults")
    start = time.perf_counter()
    try:
        records = run_sweep(str(args.config) if args.config else None, cells, runs, duration,
                            args.out, executor=executor, progress=update,
                            policies=policies)  # fmt: skip
    finally:
        close()
    executor_report(executor)
    results = {c: aggregate(records, c, [preset], rows, seeds) for c in faults}
    summary = {"command": recorded_command(args.argv), "sea_state": preset, "seeds": seeds,
               "duration": duration, "onset": args.onset,
               "fault_duration": args.fault_duration, "overrides": overrides,
               "controllers": rows, "models": {k: str(v) for k, v in models.items()},
               "faults": {c: faults[c]["faults.schedule"][0] for c in faults},
               "healthy": aggregate(records, fault_matrix.HEALTHY, [preset], rows, seeds),
               "results": results}  # fmt: skip
    markdown = fault_matrix.markdown(summary)
    write_summary(args.out, summary, markdown)
    if not args.no_plots:
        plots.plot_fault_matrix(summary, args.out / "faults.png")
    print(markdown)
    made = "summary.json, summary.md, runs/" + ("" if args.no_plots else ", faults.png")
    print(f"wrote {args.out}/ ({made}) in {time.perf_counter() - start:.0f} s")
    return 0
