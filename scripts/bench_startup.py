"""Seconds from a fresh process to the first step, on an empty kernel cache and on a warm one.

    python scripts/bench_startup.py [--only single,vector,faults,benchmark,train,edits]
                                    [--repeats 1]

Each entry point runs in a fresh Python process, first with an empty numba cache (a new
``NUMBA_CACHE_DIR``: everything it calls compiles), then again on the cache the first run
wrote, and the script prints the seconds of each, measured from before ``import heave_gym``:

- ``single``: ``gym.make("HeaveComp-v0")``, ``reset`` and the first ``step``;
- ``vector``: the same through ``gym.make_vec(..., num_envs=8,
  vectorization_mode="vector_entry_point")`` (the threaded loop);
- ``faults``: the single env's first episode with a fault, on a cache that holds the loop
  without faults (what the fault hooks add: :attr:`heave_gym.core.LoopParams.hooks`);
- ``benchmark``: ``heave-gym benchmark --seeds 1 --controllers classical --duration 30`` to
  its end (its two runs, the paper's controller and the passive case, no plots);
- ``train``: ``heave-gym train --steps 256 --no-progress`` to its end (torch's import
  included; needs the ``rl`` extra, skipped without it);
- ``edits``: on a copy of the package with a warm cache, the first step after an edit to the
  code of the paper's controller (``controller.py``), of the stronger baseline
  (``enhanced.py``, its env) and of the friction kernel (``hydraulics.py``), and after a
  comment-only edit (what recompiles: :func:`heave_gym._jit.function_stamp`).

The Performance page (docs/performance.md) quotes a run of this script on a 2-core machine.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "heave_gym"

#: the first step of an env; argv[1]: the folder to import heave_gym from, argv[2]: the
#: number of envs (1: gym.make), argv[3]: the controller, argv[4]: the first episode's faults
#: (JSON)
FIRST_STEP = """
import json, sys, time
start = time.perf_counter()
sys.path.insert(0, sys.argv[1])
import gymnasium as gym
import numpy as np
import heave_gym
n, controller = int(sys.argv[2]), sys.argv[3]
if n == 1:
    env = gym.make("HeaveComp-v0", controller=controller)
else:
    env = gym.make_vec("HeaveComp-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       controller=controller)
env.reset(seed=0, options={"faults": json.loads(sys.argv[4])})
env.step(np.zeros(env.action_space.shape, env.action_space.dtype))
print(time.perf_counter() - start)
"""

#: the first episode's faults in the ``faults`` row (any fault compiles the hooks)
FAULTS = [{"kind": "valve_null_bias", "target": "1", "onset": 0.1, "magnitude": 0.05}]

#: the command line, as the ``heave-gym`` script runs it
CLI = "import sys; from heave_gym.cli import main; sys.exit(main(sys.argv[1:]))"

#: code edits that keep the numbers (a product commuted, a factor 1.0), and a comment
EDITS = {
    "comment": ("core.py", "import numpy as np\n", "import numpy as np\n\n# a comment\n",
                "classical"),
    "controller": ("controller.py", "    v_hat = c_i * y[Y.QD + i]\n",
                   "    v_hat = y[Y.QD + i] * c_i\n", "classical"),
    "enhanced": ("enhanced.py", "    b = cp[EP.HPALPHA]\n", "    b = 1.0 * cp[EP.HPALPHA]\n",
                 "enhanced"),
    "hydraulics": ("hydraulics.py", "    level = row[HYD.F_COULOMB]\n",
                   "    level = 1.0 * row[HYD.F_COULOMB]\n", "classical"),
}


def _seconds(cmd: list[str], cache: Path, cwd: Path | None = None) -> float:
    """Wall seconds of ``cmd`` in a fresh process with ``cache`` as numba's cache."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} failed:\n{done.stderr[-2000:]}")
    return time.perf_counter() - start


def _first_step(
    root: Path, n: int, cache: Path, controller: str = "classical", faults: list | None = None
) -> float:
    """Seconds to the first step (measured inside the process, from before the imports)."""
    faults_json = json.dumps(faults or [])
    cmd = [sys.executable, "-c", FIRST_STEP, str(root), str(n), controller, faults_json]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise SystemExit(f"the first step failed:\n{done.stderr[-2000:]}")
    return float(done.stdout.split()[-1])


def _cli(args: list[str], cache: Path, work: Path) -> float:
    cmd = [sys.executable, "-c", CLI, *args]
    return _seconds(cmd, cache, cwd=work)


def measure(only: set[str], work: Path) -> list[tuple[str, float, float]]:
    """(entry point, seconds on an empty cache, seconds on the warm cache) per row."""
    rows = []
    root = PACKAGE.parent
    cases = {
        "single": lambda c: _first_step(root, 1, c),
        "vector": lambda c: _first_step(root, 8, c),
        "faults": lambda c: _first_step(root, 1, c, faults=FAULTS),
        "benchmark": lambda c: _cli(["benchmark", "--seeds", "1", "--controllers", "classical",
                                     "--duration", "30", "--no-plots", "--out",
                                     str(work / f"bench-{c.name}")], c, work),
        "train": lambda c: _cli(["train", "--steps", "256", "--no-progress", "--eval-freq",
                                 "100000", "--checkpoint-freq", "0", "--out",
                                 str(work / f"train-{c.name}")], c, work),
    }  # fmt: skip
    if importlib.util.find_spec("stable_baselines3") is None:
        cases.pop("train")
    for name, case in cases.items():
        if name not in only:
            continue
        cache = work / f"cache-{name}"
        if name == "faults":  # on a cache that holds the loop without faults
            _first_step(root, 1, cache)
        cold = case(cache)
        rows.append((name, cold, case(cache)))
        print(f"{name:10s} {cold:7.1f} s cold {rows[-1][2]:7.1f} s warm", file=sys.stderr)
    if "edits" in only:
        rows += _edits(work)
    return rows


def _edits(work: Path) -> list[tuple[str, float, float]]:
    """First steps after each edit of :data:`EDITS` in turn, on one copy of the package whose
    cache holds the code before the edit (the single env with the edited module's
    controller); beside each, that first step before the edit (warm)."""
    rows = []
    copy, cache = work / "edited", work / "cache-edited"
    shutil.copytree(PACKAGE, copy / "heave_gym", ignore=shutil.ignore_patterns("__pycache__"))
    _first_step(copy, 1, cache, "enhanced")  # both controllers compiled and cached
    _first_step(copy, 1, cache, "classical")
    for name, (module, old, new, controller) in EDITS.items():
        warm = _first_step(copy, 1, cache, controller)
        path = copy / "heave_gym" / module
        text = path.read_text(encoding="utf-8")
        if text.count(old) != 1:
            raise SystemExit(f"{module}: the line to edit is not there once: {old!r}")
        path.write_text(text.replace(old, new), encoding="utf-8")
        rows.append((f"edit {module} ({name})", _first_step(copy, 1, cache, controller), warm))
        print(f"{rows[-1][0]:30s} {rows[-1][1]:7.1f} s", file=sys.stderr)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default="single,vector,faults,benchmark,train,edits",
                        help="comma-separated rows to measure")  # fmt: skip
    parser.add_argument("--repeats", type=int, default=1, help="runs of each row (medians)")
    args = parser.parse_args()
    only = set(args.only.split(","))
    runs = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="heave-gym-startup-") as folder:
            runs.append(measure(only, Path(folder)))
    cpus = os.cpu_count()
    print(f"{cpus} CPUs, Python {sys.version.split()[0]}, medians of {args.repeats} run(s)\n")
    print("| entry point or edit | empty cache or after the edit (s) | warm cache (s) |")
    print("|---|---|---|")
    for i, (name, _, _) in enumerate(runs[0]):
        cold = statistics.median(r[i][1] for r in runs)
        warm = statistics.median(r[i][2] for r in runs)
        print(f"| {name} | {cold:.1f} | {warm:.1f} |")
    print(json.dumps({r[0]: [round(r[1], 2), round(r[2], 2)] for r in runs[0]}),
          file=sys.stderr)  # fmt: skip


if __name__ == "__main__":
    main()
