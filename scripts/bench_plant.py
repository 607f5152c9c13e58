"""Real-time factor of the compiled plant, and its speed-up over scipy's solve_ivp on the same
model at the same accuracy.

    python scripts/bench_plant.py [--quick] [--cold]

Measured in one run (medians of several repeats, numba warmed up first):

1. Real-time factor (simulated s per wall s) of :meth:`Plant.advance` on the moderate sea from
   rest at the mid pose, in chunks of 20 ticks (one 20 ms agent period, as ``env.step`` calls
   it), small stepping valve commands: one env (serial kernel) and a batch of 64 (parallel
   kernel on all numba threads, then on one; aggregate and per env; the same waves in every
   env), each without and with the per-chunk base-motion table of
   :class:`heave_gym.waves.BaseMotionStream`.
2. Accuracy-matched comparison: a tight Radau solution is the
   reference; the RK4 core's largest tool-point and chamber-pressure errors against it set the
   target; for each solve_ivp method the loosest rtol (half decades) meeting both is timed on the
   same window (the right-hand side is the compiled :func:`heave_gym.core.rhs`, called from
   Python, with the exact base motion; restarted at each command switch).

3. Real-time factor of the closed loop (plant + sensors + classical controller + base-motion
   stream, :meth:`heave_gym.simulation.Simulation.run`): one env and a batch of 64.

The first calls (JIT compile, or a load from numba's on-disk cache) are timed separately;
``--cold`` also times a compile from scratch in a subprocess with an empty cache.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import NamedTuple

import numba
import numpy as np
from scipy.integrate import solve_ivp

from heave_gym import core, load_config
from heave_gym.config import Config
from heave_gym.plant import Plant
from heave_gym.simulation import Simulation, start_episode
from heave_gym.waves import BaseMotion, BaseMotionStream, CosineSeries, make_base_motion

AGENT_TICKS = 20  # one agent period of 20 ms at dt_ctrl = 1 ms
BATCH = 64
U_SMALL = 0.1
SWITCH_PERIOD = 0.5  # s: commands step through U_SMALL · (1, 0, -1, 0), phases per joint
COMPARE_TICKS = 10  # accuracy compared every 10 ms
# solve_ivp absolute tolerances at rtol = 1e-9, scaled with rtol: q, q̇, p_A, p_B, s, ṡ
ATOL_1E9 = np.repeat([1e-12, 1e-10, 1e-3, 1e-3, 1e-12, 1e-9], 3)
REFERENCE_RTOL = 1e-11
RTOLS = [10.0 ** (-0.5 * k) for k in range(6, 23)]  # 1e-3 .. 1e-11, half decades
METHODS = ("Radau", "BDF", "LSODA", "RK45", "DOP853")

COLD = """
import time
import numpy as np
from heave_gym import core, load_config
from heave_gym.plant import Plant
from heave_gym.simulation import Simulation, start_episode
for n in (1, {batch}):
    plant = Plant(load_config(), n_envs=n)
    plant.reset(np.array([1.9, 1.59, 0.1]))
    start = time.perf_counter()
    plant.advance(np.zeros((n, 2, 6)), np.zeros((n, 1, 3)))
    print(time.perf_counter() - start)
start = time.perf_counter()
core.rhs(plant.state[0], np.zeros(6), np.zeros(3), plant.mech[0], plant.hyd[0])
print(time.perf_counter() - start)
"""


class Case(NamedTuple):
    """A run from rest at the mid pose just after the ramp-in."""

    x0: np.ndarray
    t0: float
    u: np.ndarray  # (n, 3) commands per tick
    table: np.ndarray  # (n+1, 6) base motion at the ticks


def commands(n: int, dt_ctrl: float) -> np.ndarray:
    """Small valve steps (n, 3): each joint cycles open, shut, open the other way, shut."""
    cycle = U_SMALL * np.array([1.0, 0.0, -1.0, 0.0])
    k = np.arange(n)[:, None] // round(SWITCH_PERIOD / dt_ctrl)
    return cycle[(k + np.arange(3)) % cycle.size]


def make_case(plant: Plant, motion: BaseMotion, t0: float, duration: float) -> Case:
    n = round(duration / plant.dt_ctrl)
    x0 = plant.rest_state(0.5 * (plant.manipulator.q_min + plant.manipulator.q_max))
    return Case(x0, t0, commands(n, plant.dt_ctrl), motion.table(t0, plant.dt_ctrl, n))


def median_time(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


# --- 1. real-time factors --------------------------------------------------------------------


def rtf_runs(
    cfg: Config, series: CosineSeries, case: Case, n_envs: int
) -> tuple[Callable[[], None], Callable[[], None]]:
    """Two rollouts of ``case`` for ``n_envs`` envs: plant only (tables precomputed) and with
    the base-motion stream producing each chunk's table."""
    plant = Plant(cfg, n_envs)
    n = case.u.shape[0]
    bounds = [(k, k + AGENT_TICKS) for k in range(0, n - AGENT_TICKS + 1, AGENT_TICKS)]
    # contiguous per-chunk arrays, as an env hands them over (other layouts compile anew)
    tables = [np.repeat(case.table[None, k0 : k1 + 1], n_envs, axis=0) for k0, k1 in bounds]
    u = [np.repeat(case.u[None, k0:k1], n_envs, axis=0) for k0, k1 in bounds]

    def plant_only() -> None:
        plant.set_state(np.broadcast_to(case.x0, (n_envs, core.NX)))
        for table, cmd in zip(tables, u, strict=True):
            plant.advance(table, cmd)

    def with_stream() -> None:
        stream = BaseMotionStream([series] * n_envs, plant.dt_ctrl, case.t0)
        plant.set_state(np.broadcast_to(case.x0, (n_envs, core.NX)))
        out = np.empty((n_envs, AGENT_TICKS + 1, 6))
        for cmd in u:
            plant.advance(stream.next(AGENT_TICKS, out), cmd)

    return plant_only, with_stream


def first_calls(cfg: Config, case: Case) -> dict[str, float]:
    """Seconds of the first call of each compiled entry point in this process."""
    out = {}
    for n_envs in (1, BATCH):
        plant = Plant(cfg, n_envs)
        plant.set_state(np.broadcast_to(case.x0, (n_envs, core.NX)))
        start = time.perf_counter()
        plant.advance(np.zeros((n_envs, 2, 6)), np.zeros((n_envs, 1, 3)))
        out[f"Plant.advance, {n_envs} env(s)"] = time.perf_counter() - start
    start = time.perf_counter()
    core.rhs(case.x0, case.table[0], case.u[0], plant.mech[0], plant.hyd[0])
    out["core.rhs (for solve_ivp)"] = time.perf_counter() - start
    start = time.perf_counter()
    BaseMotionStream([CosineSeries([1.0], [1.0], [1.0])], 1e-3).next(AGENT_TICKS)
    out["BaseMotionStream.next"] = time.perf_counter() - start
    return out


def cold_compile() -> list[float]:
    """First-call seconds of the serial and parallel kernels and core.rhs, empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        run = subprocess.run(
            [sys.executable, "-c", COLD.format(batch=BATCH)],
            env=env, capture_output=True, text=True, check=True,
        )  # fmt: skip
    return [float(line) for line in run.stdout.split()]


# --- 2. accuracy-matched comparison with solve_ivp --------------------------------------------


def rk4_states(plant: Plant, case: Case) -> np.ndarray:
    """States of the compiled core every COMPARE_TICKS ticks."""
    plant.set_state(case.x0[None])
    states = [case.x0]
    for k in range(0, case.u.shape[0], COMPARE_TICKS):
        tick = slice(k, k + COMPARE_TICKS)
        plant.advance(case.table[None, k : k + COMPARE_TICKS + 1], case.u[None, tick])
        states.append(plant.state[0])
    return np.array(states)


def ivp_states(
    plant: Plant, motion: BaseMotion, case: Case, method: str, rtol: float
) -> np.ndarray | None:
    """solve_ivp states at the instants of :func:`rk4_states`; None if it fails."""
    dt, mech, hyd = plant.dt_ctrl, plant.mech[0], plant.hyd[0]
    n = case.u.shape[0]
    switches = np.flatnonzero(np.any(np.diff(case.u, axis=0) != 0.0, axis=1)) + 1

    def fun(t: float, y: np.ndarray, uk: np.ndarray) -> np.ndarray:
        return core.rhs(y, motion(t), uk, mech, hyd)

    states, x = [case.x0], case.x0
    for ka, kb in itertools.pairwise([0, *switches, n]):
        ticks = np.arange(ka + 1, kb + 1)
        ticks = ticks[(ticks % COMPARE_TICKS == 0) | (ticks == kb)]
        sol = solve_ivp(
            fun, (case.t0 + ka * dt, case.t0 + kb * dt), x, method=method, rtol=rtol,
            atol=ATOL_1E9 * rtol / 1e-9, t_eval=case.t0 + ticks * dt, args=(case.u[ka].copy(),),
        )  # fmt: skip
        if not sol.success:
            return None
        states.extend(sol.y.T[ticks % COMPARE_TICKS == 0])
        x = sol.y[:, -1]
    return np.array(states)


def errors(plant: Plant, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Largest tool-point distance (m) and chamber-pressure difference (Pa)."""
    man = plant.manipulator
    joints, pressures = slice(core.X.Q, core.X.Q + 3), slice(core.X.PA, core.X.PB + 3)
    tool = [
        man.tool_position(sa[joints]) - man.tool_position(sb[joints])
        for sa, sb in zip(a, b, strict=True)
    ]
    return float(np.linalg.norm(tool, axis=1).max()), float(np.abs(a - b)[:, pressures].max())


class Matched(NamedTuple):
    """The loosest rtol of one solve_ivp method that reaches the target accuracy."""

    method: str
    rtol: float | None  # None: no rtol in RTOLS did
    seconds: float
    tool_error: float
    pressure_error: float


def match_accuracy(
    plant: Plant,
    motion: BaseMotion,
    case: Case,
    ref: np.ndarray,
    target: tuple[float, float],
    repeats: int,
) -> list[Matched]:
    """Per method, the loosest rtol in RTOLS whose errors are within ``target``; its time is
    the median of ``repeats`` runs."""
    rows = []
    for method in METHODS:
        found = Matched(method, None, float("nan"), float("nan"), float("nan"))
        for rtol in RTOLS:
            run = functools.partial(ivp_states, plant, motion, case, method, rtol)
            start = time.perf_counter()
            states = run()
            seconds = time.perf_counter() - start
            if states is None:
                continue
            err = errors(plant, states, ref)
            if err[0] <= target[0] and err[1] <= target[1]:
                more = [median_time(run, 1) for _ in range(repeats - 1)]
                found = Matched(method, rtol, float(np.median([seconds, *more])), *err)
                break
        rows.append(found)
    return rows


# --- report ------------------------------------------------------------------------------------


def report_first_calls(cfg: Config, case: Case, cold: bool) -> None:
    """Print the first-call (and with ``cold``, from-scratch compile) times."""
    print("\nfirst calls (JIT compile, or load from numba's on-disk cache):")
    for name, seconds in first_calls(cfg, case).items():
        print(f"  {name:32s} {seconds:8.3f} s")
    if cold:
        names = ("Plant.advance, 1 env", f"Plant.advance, {BATCH} envs", "core.rhs")
        for name, seconds in zip(names, cold_compile(), strict=True):
            print(f"  {'cold compile, ' + name:32s} {seconds:8.3f} s")


def report_rtf(
    cfg: Config, series: CosineSeries, plant: Plant, durations: tuple[float, float], repeats: int
) -> None:
    """Print the real-time factors of one env and of a batch (all threads and one)."""
    threads = numba.get_num_threads()
    print(f"\nreal-time factor, chunks of {AGENT_TICKS} ticks, median of {repeats}:")
    print(f"  {'run':40s} {'sim s':>6s} {'RTF total':>10s} {'RTF/env':>9s} {'us/step':>9s}")
    runs = [(1, durations[0], 1), (BATCH, durations[1], threads), (BATCH, durations[1], 1)]
    for n_envs, seconds, n_threads in runs:
        numba.set_num_threads(n_threads)
        case = make_case(plant, series, cfg.waves.ramp_time, seconds)
        labels = ("plant", "plant + stream")
        for label, run in zip(labels, rtf_runs(cfg, series, case, n_envs), strict=True):
            run()  # warm-up (also compiles the stream for this batch size)
            wall = median_time(run, repeats)
            rtf = n_envs * seconds / wall
            steps = seconds / (AGENT_TICKS * cfg.sim.dt_ctrl)
            name = f"{n_envs:3d} env(s), {n_threads} thread(s), {label}"
            print(f"  {name:40s} {seconds:6.1f} {rtf:10.1f} {rtf / n_envs:9.1f} "
                  f"{1e6 * wall / steps:9.1f}")  # fmt: skip
    numba.set_num_threads(threads)


def report_closed_loop(cfg: Config, durations: tuple[float, float], repeats: int) -> None:
    """Print the real-time factor of plant + sensors + classical controller + waves
    (:meth:`Simulation.run`, one compiled call per agent period), one env and a batch."""
    print(f"\nclosed loop (plant + sensors + classical controller + base motion), median of "
          f"{repeats}:")  # fmt: skip
    print(f"  {'run':40s} {'sim s':>6s} {'RTF total':>10s} {'RTF/env':>9s} {'us/step':>9s}")
    for n_envs, seconds in ((1, durations[0]), (BATCH, durations[1])):
        steps = round(seconds / cfg.sim.dt_agent)
        sim = Simulation(cfg, n_envs)
        for i in range(n_envs):
            start_episode(sim, i, i)  # episode set-up (wave synthesis) not timed
        sim.run()  # warm-up

        def run(sim: Simulation = sim, steps: int = steps) -> None:
            for _ in range(steps):
                sim.run()

        wall = median_time(run, repeats)  # the episodes go on from repeat to repeat
        rtf = n_envs * seconds / wall
        name = f"{n_envs:3d} env(s), {numba.get_num_threads()} thread(s)"
        print(f"  {name:40s} {seconds:6.1f} {rtf:10.1f} {rtf / n_envs:9.1f} "
              f"{1e6 * wall / steps:9.1f}")  # fmt: skip


def report_ivp(
    cfg: Config, series: CosineSeries, plant: Plant, window: float, repeats: int
) -> None:
    """Print the accuracy-matched solve_ivp comparison."""
    case = make_case(plant, series, cfg.waves.ramp_time, window)
    start = time.perf_counter()
    ref = ivp_states(plant, series, case, "Radau", REFERENCE_RTOL)
    ref_s = time.perf_counter() - start
    if ref is None:
        raise RuntimeError("the Radau reference failed")
    rk4_s = median_time(lambda: rk4_states(plant, case), repeats)
    before = plant.step_counts()[0]
    target = errors(plant, rk4_states(plant, case), ref)
    steps, rejected, cuts = (plant.step_counts()[0] - before) / case.u.shape[0]
    print(f"\naccuracy-matched, {window:g} s window, commands ±{U_SMALL} stepping every "
          f"{SWITCH_PERIOD:g} s, compared every {COMPARE_TICKS} ticks")  # fmt: skip
    print(f"  reference: Radau, rtol {REFERENCE_RTOL:g} ({ref_s:.1f} s)")
    print(f"  RK4 core, {cfg.sim.stepping} stepping ({steps:.2f} steps, {rejected:.2f} rejected "
          f"and {cuts:.2f} cut a tick): tool error {1e3 * target[0]:.2e} mm, "
          f"pressure error {target[1]:.3g} Pa; {1e3 * rk4_s:.2f} ms, "
          f"RTF {window / rk4_s:.0f}")  # fmt: skip
    print(f"  {'method':8s} {'rtol':>7s} {'wall s':>8s} {'tool mm':>10s} {'p Pa':>9s} "
          f"{'RTF':>8s} {'RK4 speed-up':>13s}")  # fmt: skip
    for row in match_accuracy(plant, series, case, ref, target, repeats):
        if row.rtol is None:
            print(f"  {row.method:8s} no rtol down to {RTOLS[-1]:g} reached the RK4 errors")
            continue
        print(f"  {row.method:8s} {row.rtol:7.1e} {row.seconds:8.2f} "
              f"{1e3 * row.tool_error:10.2e} {row.pressure_error:9.3g} "
              f"{window / row.seconds:8.3f} {row.seconds / rk4_s:13.0f}")  # fmt: skip


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs, fewer repeats")
    parser.add_argument("--cold", action="store_true", help="also time a compile from scratch")
    args = parser.parse_args(argv)
    single_s, batch_s, window, repeats = (2.0, 0.5, 1.0, 3) if args.quick else (20.0, 2.0, 2.0, 5)

    cfg = load_config()
    series = make_base_motion(cfg, np.random.default_rng(0))
    assert isinstance(series, CosineSeries)  # the mpm sea of the default parameters
    plant = Plant(cfg)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    threads = numba.get_num_threads()
    print(f"numba {numba.__version__}, {threads} threads, {os.cpu_count()} CPUs, load {load}")
    print(f"{cfg.sim.stepping} stepping (largest step {cfg.sim.dt_phys:g} s), dt_ctrl "
          f"{cfg.sim.dt_ctrl:g} s; moderate sea, seed 0")  # fmt: skip
    report_first_calls(cfg, make_case(plant, series, cfg.waves.ramp_time, 0.1), args.cold)
    report_rtf(cfg, series, plant, (single_s, batch_s), repeats)
    report_closed_loop(cfg, (single_s, batch_s), repeats)
    report_ivp(cfg, series, plant, window, repeats)


if __name__ == "__main__":
    main(sys.argv[1:])
