"""``heave-gym operability``: the compensation ratio, joint margin and valve saturation of
the classical controller over a grid of Hs × T1 (the weather window)."""

from __future__ import annotations

import argparse

from heave_gym.cli.options import (
    checked_overrides,
    compile_first,
    controller_name,
    executor_of,
    executor_report,
    floats,
    progress_bar,
    sweep_options,
)
from heave_gym.config import load_config
from heave_gym.evaluation import split_seeds


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "operability", help="operability map: ratio and joint margin over Hs x T1",
        description="Run the classical controller and the passive case over a grid of "
        "full-scale significant wave height x mean period (Froude-scaled like the presets) "
        "and map the compensation ratio, smallest joint margin and valve saturation: where "
        "the controller holds the tool point and where saturation or joint limits break it.",
    )  # fmt: skip
    p.add_argument(
        "--hs",
        type=floats,
        default=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        help="full-scale significant wave heights in m (default 1,2,3,4,5,6)",
    )
    p.add_argument(
        "--t1",
        type=floats,
        default=[5.0, 6.0, 7.0, 8.0, 9.0, 10.0],
        help="full-scale mean periods T1 in s (default 5,6,7,8,9,10)",
    )
    p.add_argument(
        "--envelope",
        choices=["free", "platform"],
        default="free",
        help="free (default): the scaled sea as it is; platform: down-scaled to the "
        "lab platform's envelope like the presets",
    )
    p.add_argument(
        "--controller",
        type=controller_name,
        default="classical",
        help="the controller mapped: a name (default classical) or an import path "
        "module:Controller",
    )
    sweep_options(p, seeds=3, out="results/operability")  # fmt: skip
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from heave_gym import plots
    from heave_gym.benchmark import (
        operability_cell,
        operability_grid,
        operability_key,
        operability_markdown,
        run_sweep,
    )
    from heave_gym.results import Run, write_summary

    config, overrides = checked_overrides(args)
    executor = executor_of(args)  # before any work: a missing extra fails at once
    seeds = split_seeds("test", args.seeds)
    duration = args.duration or config.sim.episode_duration
    compile_first(executor, [args.controller, "passive"])
    cells = {operability_key(hs, t1): operability_cell(hs, t1, args.envelope, overrides)
             for hs in args.hs for t1 in args.t1}  # fmt: skip
    for cell in cells.values():
        load_config(args.config, overrides=cell)  # fail early, naming the key
    runs = [
        Run(c, "moderate", k, s) for c in cells for k in (args.controller, "passive") for s in seeds
    ]
    update, close = progress_bar(args, "operability")
    try:
        records = run_sweep(str(args.config) if args.config else None, cells, runs, duration,
                            args.out, executor=executor, progress=update)  # fmt: skip
    finally:
        close()
    executor_report(executor)
    grid = operability_grid(records, args.hs, args.t1, seeds, duration, args.envelope,
                            args.controller)  # fmt: skip
    write_summary(args.out, grid, operability_markdown(grid))
    plots.plot_operability(grid, args.out / "operability.png")
    print(operability_markdown(grid))
    print(f"wrote {args.out}/ (summary.json, summary.md, operability.png)")
    return 0
