"""Speed of HeaveComp-v0 beside Gymnasium's Reacher-v5 (MuJoCo), measured in one process.

    python scripts/bench_env.py [--steps N] [--repeats R] [--controller SPEC]
                                [--reacher-n 2,4,8,16] [--against OTHER_CHECKOUT]

Prints steps per second and real-time factor (simulated s per wall s) of
``gym.make("HeaveComp-v0")`` stepped with zero action, of the vectorized env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``) at N = 16 and 64 (aggregate
over the batch; N = 64 also on one numba thread, the control), and of
``gym.make("Reacher-v5")`` with zero action as the reference, alone and through Gymnasium's
own vectorization (``gym.make_vec``, sync and async, N = 2, 4, 8, 16: ``--reacher-n``),
then the ratios the project's goals are stated in: of the medians over repeats, and the
median of the per-repeat ratios (the repeats interleave the candidates, so each pair is timed
within about 0.1 s and machine load hits both alike). Then the physics steps the adaptive
stepper took per controller tick in the single env and the N = 64 batch (steps, rejected
tries and cuts at end-stop contacts: ``env.unwrapped.step_counts``). The control's ratio,
two threads over one, is what the second core gave during the run. ``--controller SPEC``
(a name or import path, :mod:`heave_gym.controllers`) adds the single env and the N = 64
batch with that controller, interleaved with the others, and the cost of a step with it over
one with the paper's controller. Each timing is about ``--steps`` env-steps. Needs the
``bench`` extra (``pip install -e ".[bench]"``) for MuJoCo; without it the Reacher rows are
skipped.

``--against OTHER_CHECKOUT`` compares two versions of heave-gym instead (a refactor must not
slow the env down): the HeaveComp-v0 rows run in two worker processes, one importing this
checkout and one the other (e.g. ``git worktree add /tmp/before HEAD~1``), timed in
alternation, and the script prints each one's median and the ratios this / other, of the
medians and paired per repeat.
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numba
import numpy as np

import heave_gym  # noqa: F401  (registers HeaveComp-v0)

SINGLE = "HeaveComp-v0 (gym.make)"
REACHER = "Reacher-v5 (MuJoCo)"
VECTOR = "HeaveComp-v0 vector, N = 64"


def stepper(env: gym.Env | gym.vector.VectorEnv, threads: int) -> Callable[[int], None]:
    """``run(n)``: n steps with zero action on ``threads`` numba threads (episode ends reset;
    rare at 3000 steps)."""
    zero = np.zeros(env.action_space.shape, env.action_space.dtype)
    vector = isinstance(env, gym.vector.VectorEnv)

    def run(n: int) -> None:
        numba.set_num_threads(threads)
        for _ in range(n):
            _, _, term, trunc, _ = env.step(zero)
            if not vector and (term or trunc):
                env.reset()
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

    return run


Candidate = tuple[gym.Env | gym.vector.VectorEnv, int, float, int]


def candidates(controller: str | None, reacher_n: tuple[int, ...]) -> dict[str, Candidate]:
    """name → (env, envs per step, agent period, numba threads). The N = 64 batch on one
    thread is the control: its paired ratio to two threads is what the machine's second core
    gave during the run. ``controller``: two more rows with it."""
    out: dict[str, Candidate] = {}
    cores = numba.config.NUMBA_NUM_THREADS
    single = gym.make("HeaveComp-v0")
    out[SINGLE] = (single, 1, single.unwrapped.dt, cores)
    for n, threads in ((16, cores), (64, cores), (64, 1)):
        vec = gym.make_vec("HeaveComp-v0", num_envs=n, vectorization_mode="vector_entry_point")
        name = f"HeaveComp-v0 vector, N = {n}" + (", 1 thread" if threads != cores else "")
        out[name] = (vec, n, vec.unwrapped.dt, threads)
    if controller is not None:
        single = gym.make("HeaveComp-v0", controller=controller)
        out[f"{SINGLE}, {controller}"] = (single, 1, single.unwrapped.dt, cores)
        vec = gym.make_vec("HeaveComp-v0", num_envs=64, vectorization_mode="vector_entry_point",
                           controller=controller)  # fmt: skip
        out[f"HeaveComp-v0 vector, N = 64, {controller}"] = (vec, 64, vec.unwrapped.dt, cores)
    try:
        reacher = gym.make("Reacher-v5")
        out[REACHER] = (reacher, 1, reacher.unwrapped.dt, cores)
        for mode, n in itertools.product(("sync", "async"), reacher_n):
            vec = gym.make_vec("Reacher-v5", num_envs=n, vectorization_mode=mode)
            out[f"Reacher-v5 {mode}, N = {n}"] = (vec, n, reacher.unwrapped.dt, cores)
    except (gym.error.DependencyNotInstalled, ImportError) as exc:
        print(f"Reacher-v5 skipped: {exc}")
    for env, *_ in out.values():
        env.reset(seed=0)
    return out


#: a worker of ``--against``: builds the HeaveComp-v0 rows, then times "name steps" lines
WORKER = r"""
import sys, time, numba, numpy as np, gymnasium as gym
import heave_gym
cores = numba.config.NUMBA_NUM_THREADS
envs = {"single": gym.make("HeaveComp-v0")}
for n in (16, 64):
    envs[f"vector N = {n}"] = gym.make_vec("HeaveComp-v0", num_envs=n,
                                           vectorization_mode="vector_entry_point")
zero = {k: np.zeros(e.action_space.shape, e.action_space.dtype) for k, e in envs.items()}
for e in envs.values():
    e.reset(seed=0)
def run(name, n):
    env = envs[name]
    for _ in range(n):
        _, _, term, trunc, _ = env.step(zero[name])
        if name == "single" and (term or trunc):
            env.reset()
for name in envs:
    run(name, 50)
print(heave_gym.__file__, flush=True)
for line in sys.stdin:
    name, n = line.rsplit(" ", 1)
    start = time.perf_counter()
    run(name, int(n))
    print((time.perf_counter() - start) / int(n), flush=True)
"""


def _worker(tree: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.Popen([sys.executable, "-c", WORKER], cwd=tree, env=env, text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)  # fmt: skip
    print(f"worker {tree}: {proc.stdout.readline().strip()}")
    return proc


def compare(other: Path, steps: int, repeats: int) -> None:
    """The HeaveComp-v0 rows of this checkout against ``other``'s, interleaved."""
    here = Path(__file__).resolve().parents[1]
    workers = {"this": _worker(here), "other": _worker(other.resolve())}
    names = {"single": 1, "vector N = 16": 16, "vector N = 64": 64}
    times = {(w, n): [] for w in workers for n in names}
    for name, n_envs in names.items():  # one row at a time: no spinning threads of the other
        for r in range(repeats):
            order = list(workers) if r % 2 == 0 else list(workers)[::-1]
            for w in order:
                workers[w].stdin.write(f"{name} {max(20, round(steps / n_envs))}\n")
                workers[w].stdin.flush()
                times[(w, name)].append(float(workers[w].stdout.readline()))
    head = f"{'env':16s} {'this us/step':>13s} {'other us/step':>14s} {'ratio':>6s} {'paired':>7s}"
    print("\n" + head)
    for name in names:
        a, b = times[("this", name)], times[("other", name)]
        paired = np.median([x / y for x, y in zip(a, b, strict=True)])
        print(f"{name:16s} {1e6 * np.median(a):13.1f} {1e6 * np.median(b):14.1f} "
              f"{np.median(a) / np.median(b):6.3f} {paired:7.3f}")  # fmt: skip
    print("(ratio: time per step, this / other; below 1 is faster)")
    for proc in workers.values():
        proc.stdin.close()
        proc.wait()


def _sizes(text: str) -> tuple[int, ...]:
    sizes = tuple(int(n) for n in text.split(",") if n.strip())
    if any(n < 1 for n in sizes):
        raise argparse.ArgumentTypeError(f"batch sizes must be positive, got {text!r}")
    return sizes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1000, help="env-steps per timing (about)")
    parser.add_argument("--repeats", type=int, default=15, help="interleaved repeats")
    parser.add_argument("--against", type=Path, help="another checkout of heave-gym to compare")
    parser.add_argument("--controller", help="also time the env with this controller")
    parser.add_argument("--reacher-n", default="2,4,8,16", type=_sizes,
                        help="batch sizes of the vectorized Reacher-v5 rows (comma-separated)")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, numba {numba.__version__} with {numba.get_num_threads()} "
          f"threads, load {os.getloadavg()[0]:.2f}")  # fmt: skip
    if args.against is not None:
        compare(args.against, args.steps, args.repeats)
        return
    envs = candidates(args.controller, args.reacher_n)
    runs = {name: stepper(env, threads) for name, (env, _, _, threads) in envs.items()}
    steps = {name: max(20, round(args.steps / n)) for name, (_, n, *_) in envs.items()}
    for run in runs.values():
        run(50)  # warm-up: numba cache loads, MuJoCo model
    times: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run(steps[name])
            times[name].append((time.perf_counter() - start) / steps[name])
    rtf: dict[str, float] = {}
    width = max(40, *map(len, envs))
    print(f"\n{'env':{width}s} {'us/step':>9s} {'env-steps/s':>12s} {'RTF':>9s}")
    for name, (_, n, dt, _) in envs.items():
        per_step = float(np.median(times[name]))
        rtf[name] = n * dt / per_step
        print(f"{name:{width}s} {1e6 * per_step:9.1f} {n / per_step:12.0f} {rtf[name]:9.1f}")
    print_ratios(envs, times, rtf, args.controller)
    print_step_counts(envs)
    for env, *_ in envs.values():
        env.close()


def print_ratios(
    envs: dict[str, Candidate], times: dict[str, list[float]], rtf: dict[str, float],
    controller: str | None,
) -> None:  # fmt: skip
    """The ratios the goals are stated in, of the medians and paired per repeat."""
    print("\nratios of real-time factors (goals: single >= 1.0 x Reacher-v5, stretch 1.5; "
          "vector N = 64 >= 2 x the best vectorized Reacher-v5 in env-steps/s):\nof the "
          "medians, and the median of each repeat's ratio (paired: both timed within about "
          "0.1 s)")  # fmt: skip
    pairs = [(SINGLE, REACHER, "single / Reacher-v5")]
    vectorized = [name for name in rtf if name.startswith("Reacher-v5 ") and name != REACHER]
    if vectorized:
        best = max(vectorized, key=rtf.get)  # the same dt: RTF ranks as env-steps/s
        pairs.append((VECTOR, best, f"N = 64 / {best.removeprefix('Reacher-v5 ')}"))
    for n in (16, 64):
        pairs.append((f"HeaveComp-v0 vector, N = {n}", SINGLE, f"vector N = {n:2d} / single"))
    control = VECTOR
    pairs.append((control, f"{control}, 1 thread", "N = 64: 2 / 1 threads"))
    if controller:  # the step cost with the controller over the paper's: RTF classical / it
        pairs.append((SINGLE, f"{SINGLE}, {controller}", "step cost, single"))
        pairs.append((control, f"{control}, {controller}", "step cost, N = 64"))
    for a, b, label in pairs:
        if a in rtf and b in rtf:
            paired = [(envs[a][1] * envs[a][2] / ta) / (envs[b][1] * envs[b][2] / tb)
                      for ta, tb in zip(times[a], times[b], strict=True)]  # fmt: skip
            print(f"  {label:24s} {rtf[a] / rtf[b]:5.2f}   paired {np.median(paired):5.2f}")
    if controller:
        print(f"(step cost: time per step with {controller} / with classical)")
    print("(the last: what the second core gave during the run; vector N = 64 / single is that"
          " times the batch's own gain on one thread)")  # fmt: skip
    print("(N = 64 / the best vectorized Reacher-v5: env-steps/s over env-steps/s)")


def print_step_counts(envs: dict[str, Candidate]) -> None:
    """The adaptive stepper's physics steps per controller tick over everything timed."""
    print("\nphysics steps per controller tick (since each episode's reset):")
    for name in (SINGLE, VECTOR):
        if name not in envs:
            continue
        env = envs[name][0].unwrapped
        counts = env.step_counts
        ticks = np.asarray(env.batch.sim.clock, dtype=float).sum()
        steps, rejected, cuts = (float(np.sum(counts[k])) for k in ("steps", "rejected", "cuts"))
        print(f"  {name:32s} {steps / ticks:6.3f} steps, {rejected / ticks:6.3f} rejected, "
              f"{cuts / ticks:6.3f} cut at a stop")  # fmt: skip


if __name__ == "__main__":
    main()
