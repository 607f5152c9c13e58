"""Speed of HeaveComp-v0 beside Gymnasium's Reacher-v5 (MuJoCo), measured in one process.

    python scripts/bench_env.py [--steps N] [--repeats R]

Prints steps per second and real-time factor (simulated s per wall s) of
``gym.make("HeaveComp-v0")`` stepped with zero action, of the vectorized env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``) at N = 16 and 64 (aggregate
over the batch), and of ``gym.make("Reacher-v5")`` with zero action as the reference, then the
ratios the project's goals are stated in: of the medians over repeats, and the median of the
per-repeat ratios (the repeats interleave the candidates, so each pair is timed within about
0.1 s and machine load hits both alike). Every timing is a whole number of sensor-noise blocks
(25 agent steps; each environment draws its noise a block at a time), about ``--steps``
env-steps. Needs the ``bench`` extra
(``pip install -e ".[bench]"``) for MuJoCo; without it the Reacher rows are skipped.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import numba
import numpy as np

import heave_gym  # noqa: F401  (registers HeaveComp-v0)
from heave_gym.simulation import NOISE_BLOCK

SINGLE = "HeaveComp-v0 (gym.make)"


def stepper(env: gym.Env | gym.vector.VectorEnv) -> Callable[[int], None]:
    """``run(n)``: n steps with zero action (episode ends reset; rare at 3000 steps)."""
    zero = np.zeros(env.action_space.shape, env.action_space.dtype)
    vector = isinstance(env, gym.vector.VectorEnv)

    def run(n: int) -> None:
        for _ in range(n):
            _, _, term, trunc, _ = env.step(zero)
            if not vector and (term or trunc):
                env.reset()

    return run


def candidates() -> dict[str, tuple[gym.Env | gym.vector.VectorEnv, int, float]]:
    """name → (env, envs per step, agent period)."""
    out: dict[str, tuple[gym.Env | gym.vector.VectorEnv, int, float]] = {}
    single = gym.make("HeaveComp-v0")
    out[SINGLE] = (single, 1, single.unwrapped.dt)
    for n in (16, 64):
        vec = gym.make_vec("HeaveComp-v0", num_envs=n, vectorization_mode="vector_entry_point")
        out[f"HeaveComp-v0 vector, N = {n}"] = (vec, n, vec.unwrapped.dt)
    try:
        reacher = gym.make("Reacher-v5")
        out["Reacher-v5 (MuJoCo)"] = (reacher, 1, reacher.unwrapped.dt)
    except (gym.error.DependencyNotInstalled, ImportError) as exc:
        print(f"Reacher-v5 skipped: {exc}")
    for env, _, _ in out.values():
        env.reset(seed=0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=1000, help="env-steps per timing (about)")
    parser.add_argument("--repeats", type=int, default=15, help="interleaved repeats")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, numba {numba.__version__} with {numba.get_num_threads()} "
          f"threads, load {os.getloadavg()[0]:.2f}")  # fmt: skip
    envs = candidates()
    runs = {name: stepper(env) for name, (env, _, _) in envs.items()}
    # whole noise blocks per timing: each timing holds the same share of sensor-noise refills
    block = NOISE_BLOCK // envs[SINGLE][0].unwrapped.batch.sim.ticks_per_agent
    per_env = args.steps / block
    steps = {name: block * max(1, round(per_env / n)) for name, (_, n, _) in envs.items()}
    for run in runs.values():
        run(50)  # warm-up: numba cache loads, MuJoCo model
    times: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run(steps[name])
            times[name].append((time.perf_counter() - start) / steps[name])
    rtf: dict[str, float] = {}
    print(f"\n{'env':32s} {'us/step':>9s} {'env-steps/s':>12s} {'RTF':>9s}")
    for name, (_, n, dt) in envs.items():
        per_step = float(np.median(times[name]))
        rtf[name] = n * dt / per_step
        print(f"{name:32s} {1e6 * per_step:9.1f} {n / per_step:12.0f} {rtf[name]:9.1f}")
    print("\nratios of real-time factors (goals: single >= 0.5 x Reacher-v5; vector N = 64 >= "
          "1.7 x single):\nof the medians, and the median of each repeat's ratio (paired: both "
          "timed within about 0.1 s)")  # fmt: skip
    single = SINGLE
    pairs = [(single, "Reacher-v5 (MuJoCo)", "single / Reacher-v5")]
    for n in (16, 64):
        pairs.append((f"HeaveComp-v0 vector, N = {n}", single, f"vector N = {n:2d} / single"))
    for a, b, label in pairs:
        if a in rtf and b in rtf:
            paired = [(envs[a][1] * envs[a][2] / ta) / (envs[b][1] * envs[b][2] / tb)
                      for ta, tb in zip(times[a], times[b], strict=True)]  # fmt: skip
            print(f"  {label:24s} {rtf[a] / rtf[b]:5.2f}   paired {np.median(paired):5.2f}")
    for env, _, _ in envs.values():
        env.close()


if __name__ == "__main__":
    main()
