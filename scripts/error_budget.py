"""Error budget of a classical controller: what each imperfection of the loop costs.

The benchmark's held-out seeds, re-run with one effect switched off at a time (the rest as in
the parameter file), so the drop of RMS‖e‖ from the default row is what that effect adds:

- the motion reference unit's latency and its noise, the encoders' quantisation, the
  potentiometer's and the pressure transducers' noise; all sensors exact (``sensors.clean``:
  true values and velocities, no latency, no filter);
- the lightly damped hydraulic modes moved up an octave (bulk modulus × 4, the physics step
  halved to keep RK4's margin), once with the feed-forward's calibrated valve flow and once
  with the catalogue flow (the calibration ``controller.ff_flow_scale`` compensates the
  chambers' compliance, which stiffer oil takes away); the valves' spool dynamics 4 × faster;
- valve saturation is not switched off (the valves' stroke is what it is): its share is the
  fraction of ticks with a saturated valve, printed beside.

``--controller`` picks the controller (default ``classical``, the paper's; ``enhanced``, the
stronger baseline, or any name or import path of :mod:`heave_gym.controllers`). Runs go through
:func:`heave_gym.benchmark.run_sweep` (resumable, worker processes, a
progress bar); the script writes ``summary.json``, ``summary.md`` and ``error_budget.png``
into ``--out`` (default ``results/error_budget``). The benchmark page's table was made with
``--out baselines/results/error_budget``.

    python scripts/error_budget.py [--controller NAME] [--seeds N] [--sea-state moderate]
                                   [--workers W] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import heave_gym
from heave_gym.benchmark import run_sweep
from heave_gym.cli.options import controller_name, progress_bar
from heave_gym.evaluation import split_seeds
from heave_gym.metrics import mean_ci
from heave_gym.plots import plot_error_budget
from heave_gym.results import Run, aggregate, write_summary

OUT = Path("results/error_budget")


def cells(config: heave_gym.Config) -> dict[str, dict[str, Any]]:
    """Effect switched off → the parameter overrides that do it (``default``: none)."""
    h = config.hydraulics
    return {
        "default": {},
        "no MRU latency": {"sensors.mru_latency": 0},
        "no MRU noise": {f"sensors.{k}": 0.0 for k in (
            "mru_heave_noise", "mru_heave_rate_noise", "mru_pitch_noise", "mru_pitch_rate_noise")},
        "no encoder quantisation": {"sensors.encoder_resolution": [1e-12, 1e-12]},
        "no potentiometer noise": {"sensors.potentiometer_noise": 0.0},
        "no pressure noise": {"sensors.pressure_noise": 0.0},
        "exact sensors": {"sensors.clean": True},
        "stiffer oil (modes an octave up)": {"hydraulics.bulk_modulus": 4.0 * h.bulk_modulus,
                                             "sim.dt_phys": config.sim.dt_phys / 2.0},
        "stiffer oil, catalogue feed-forward": {"hydraulics.bulk_modulus": 4.0 * h.bulk_modulus,
                                                "sim.dt_phys": config.sim.dt_phys / 2.0,
                                                "controller.ff_flow_scale": [1.0, 1.0, 1.0]},
        "valves 4x faster": {"hydraulics.valve.bandwidth": [4.0 * b for b in h.valve.bandwidth]},
    }  # fmt: skip


def markdown(
    budget: dict[str, dict[str, Any]], preset: str, n_seeds: int, duration: float, who: str
) -> str:
    title = "Classical controller" if who == "classical" else f"Controller {who}"
    lines = [f"{title}, {preset} sea, {n_seeds} held-out seeds, {duration:g} s "
             "episodes: RMS‖e‖ with one effect switched off (mean ± 95 % CI), its drop from "
             "the default (mean of the per-seed differences), compensation ratio, valve "
             "saturation.", "",
             "| switched off | RMS‖e‖ (mm) | drop (mm) | ratio | valve sat. |",
             "|---|---|---|---|---|"]  # fmt: skip
    for name, row in budget.items():
        drop = "–" if name == "default" else f"{row['drop']:.2f} ± {row['drop_ci']:.2f}"
        lines.append(f"| {name} | {row['rms_e']:.2f} ± {row['rms_e_ci']:.2f} | {drop} | "
                     f"{row['ratio']:.3f} | {row['saturation']:.3f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="held-out seeds (default 20)")
    parser.add_argument("--sea-state", default="moderate", help="preset (default moderate)")
    parser.add_argument("--duration", type=float, default=None, help="s (default: the file's)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=OUT, help=f"folder (default {OUT})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--controller", type=controller_name, default="classical",
                        help="a name or import path (default classical)")  # fmt: skip
    args = parser.parse_args()
    who = args.controller
    config = heave_gym.load_config()
    if args.sea_state not in config.waves.presets:
        parser.error(f"--sea-state: {args.sea_state!r} is not one of {list(config.waves.presets)}")
    seeds = split_seeds("test", args.seeds)
    duration = args.duration or config.sim.episode_duration
    grid = cells(config)
    runs = [Run(c, args.sea_state, k, s) for c in grid for k in (who, "passive")
            for s in seeds]  # fmt: skip
    update, close = progress_bar(args, "error budget")
    try:
        records = run_sweep(None, grid, runs, duration, args.out, workers=args.workers,
                            progress=update)  # fmt: skip
    finally:
        close()
    stats = {c: aggregate(records, c, [args.sea_state], [who], seeds)[args.sea_state][who]
             for c in grid}  # fmt: skip
    base = stats["default"]["rms_e"]["values"]
    budget: dict[str, dict[str, Any]] = {}
    for name, st in stats.items():
        drop, drop_ci = mean_ci([b - v for b, v in zip(base, st["rms_e"]["values"], strict=True)])
        budget[name] = {"overrides": grid[name], "rms_e": st["rms_e"]["mean"],
                        "rms_e_ci": st["rms_e"]["ci"], "drop": drop, "drop_ci": drop_ci,
                        "ratio": st["ratio"]["mean"], "saturation": st["saturation"]["mean"],
                        "values": st["rms_e"]["values"]}  # fmt: skip
    table = markdown(budget, args.sea_state, len(seeds), duration, who)
    summary = {"sea_state": args.sea_state, "seeds": seeds, "duration": duration,
               "budget": budget}  # fmt: skip
    if who != "classical":
        summary = {"controller": who, **summary}
    write_summary(args.out, summary, table)
    plot_error_budget(budget, args.out / "error_budget.png", args.sea_state, who)
    print(table)
    print(f"wrote {args.out}/ (summary.json, summary.md, error_budget.png, runs/)")


if __name__ == "__main__":
    main()
