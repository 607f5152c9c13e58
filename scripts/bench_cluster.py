"""Cost of the sweeps on Ray beside the local executor, on this machine (the ray extra).

    python scripts/bench_cluster.py [--repeats R] [--seeds N] [--duration S] [--hs H,..] [--t1 T,..]

Times the operability map (``heave-gym operability``'s grid, Hs 1-6 m × T1 5-10 s by default,
``--hs`` and ``--t1`` another, the paper's controller and the passive case) three ways,
interleaved over ``--repeats``, each into a fresh folder: the local executor (one worker
process per CPU, the default), Ray tasks on a Ray already running on this machine (one node;
joining costs what ``--address`` costs), and Ray started and stopped by the sweep itself
(``--executor ray`` without an address). It prints the medians, the ratios Ray / local, the
cost of one run in CPU seconds, and from it the expected wall time of the map on N nodes of
this machine's size; then the cost of a campaign trial from the committed agent's training
time.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import tempfile
import time
from pathlib import Path

from heave_gym.benchmark import operability_cell, operability_key, run_sweep
from heave_gym.cli.options import floats
from heave_gym.config import load_config
from heave_gym.evaluation import split_seeds
from heave_gym.executors import Local, RayTasks
from heave_gym.results import Run

HS = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
T1 = [5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
COMMITTED = Path(__file__).resolve().parents[1] / "agents/models/sac_residual/model.json"


def sweep(
    executor: Local | RayTasks, seeds: int, duration: float, hs: list[float] = HS,
    t1: list[float] = T1,
) -> float:  # fmt: skip
    cells = {operability_key(h, t): operability_cell(h, t, "free", {}) for h in hs for t in t1}
    runs = [Run(c, "moderate", k, s) for c in cells for k in ("classical", "passive")
            for s in split_seeds("test", seeds)]  # fmt: skip
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run_sweep(None, cells, runs, duration, Path(out), executor=executor)
        return time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seeds", type=int, default=3, help="held-out seeds per cell (default 3)")
    p.add_argument("--duration", type=float, default=None, help="episode s (default 60)")
    p.add_argument("--hs", type=floats, default=HS, help="significant wave heights, m "
                   "(default the map's, 1-6)")  # fmt: skip
    p.add_argument("--t1", type=floats, default=T1, help="mean wave periods, s (default "
                   "the map's, 5-10)")  # fmt: skip
    args = p.parse_args()
    import ray

    cpus = os.cpu_count() or 1
    duration = args.duration or load_config().sim.episode_duration
    n_runs = len(args.hs) * len(args.t1) * 2 * args.seeds
    grid = {"hs": args.hs, "t1": args.t1}
    sweep(Local(cpus), 1, 6.0, **grid)  # kernels compiled and loaded before any timing
    times: dict[str, list[float]] = {"local": [], "ray, joined": [], "ray, started": []}
    for _ in range(args.repeats):
        times["local"].append(sweep(Local(cpus), args.seeds, duration, **grid))
        ray.init(address="local", num_cpus=cpus, include_dashboard=False,
                 logging_level=logging.WARNING)  # fmt: skip
        sweep(RayTasks(), 1, 6.0, **grid)  # the workers started, as on a running cluster
        times["ray, joined"].append(sweep(RayTasks(), args.seeds, duration, **grid))
        ray.shutdown()
        times["ray, started"].append(sweep(RayTasks(num_cpus=cpus), args.seeds, duration,
                                           **grid))  # fmt: skip
    median = {k: statistics.median(v) for k, v in times.items()}
    print(f"operability map: {n_runs} runs of {duration:g} s, {cpus} CPUs, "
          f"medians of {args.repeats} interleaved repeats")
    for name, value in median.items():
        ratio = value / median["local"]
        print(f"  {name:13s} {value:7.1f} s   ratio to local {ratio:.3f}   "
              f"({', '.join(f'{t:.1f}' for t in times[name])})")
    per_run = median["local"] * cpus / n_runs
    print(f"one run: {per_run:.2f} CPU s (local median × {cpus} CPUs / {n_runs} runs)")
    for nodes in (1, 2, 4, 8):
        print(f"  the map on {nodes} node(s) of {cpus} CPUs: "
              f"{n_runs * per_run / (nodes * cpus):.0f} s of runs")
    meta = json.loads(COMMITTED.read_text())
    trial = meta["train_seconds"]
    print(f"a campaign trial (the committed agent: {meta['timesteps']} steps of {meta['algo']}): "
          f"{trial / 60:.0f} min on one CPU")
    for nodes in (1, 2, 4, 8):
        waves = -(-30 // (nodes * cpus))
        print(f"  30 trials of 1 CPU on {nodes} node(s) of {cpus} CPUs: {waves} round(s), "
              f"{waves * trial / 3600:.1f} h")


if __name__ == "__main__":
    main()
