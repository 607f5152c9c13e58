"""The suite's order and its workers.

pytest-xdist's ``worksteal`` (pyproject's addopts) hands each worker a contiguous share of the
collected tests, then lets idle workers take half of the longest queue. So the order here
deals the long tests (``@pytest.mark.slow``, with ``seconds``: about how long the test takes
in the suite on a 2-CPU machine, the figure ``--durations`` gives in CI) into those shares
before the short ones, each to the share with the least work so far, longest first: every
worker starts on long tests, and no two of the longest queue up behind each other while
another worker has none; tests that share an ``xdist_group`` (a costly module fixture) go
into one share together. The order only schedules; it changes no test. ``-n auto`` starts one
worker more than the CPUs, four at most: many tests spend part of their time waiting on
something else (a Ray node starting, a subprocess, the compile lock another worker holds),
and the extra worker uses it.

OpenMP's idle threads sleep instead of spinning (``OMP_WAIT_POLICY=PASSIVE``, set here for the
workers and every process they start, unless already set): torch's threads and those of
numba's parallel kernels (its ``omp`` layer) otherwise spin between parallel regions, and with
more workers than CPUs the spinning threads take the CPUs from the ones that have work. The
numbers do not depend on it (the threads' work is the same; only how they wait changes).

The suite's processes write Python's bytecode caches (``__pycache__``, ignored by git, where
numba's caches are too), even where ``PYTHONDONTWRITEBYTECODE`` is set: about two hundred
processes import the package (the README's commands, their sweep workers, the Ray workers,
the trainings), and each would compile its modules from source again.

The workers share the checkout's numba cache: before its first test (any test but those
marked ``cold_cache``, which use caches of their own), a worker compiles the closed loop's
entry points (and their versions with the fault hooks) unless they are cached, as Ray's
workers do (:func:`heave_gym.executors.compile_once`), so that the first compiles them while
the others wait and then load them; otherwise each worker, and the processes its first tests
start, compiled the same kernels at once. The ``cold_cache`` tests (``tests/test_cache.py``,
``tests/test_wheel.py``) start without waiting.
"""

from __future__ import annotations

import os
import sys

import pytest

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch or numba loads OpenMP
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # for the workers and what they start
sys.dont_write_bytecode = False


def _seconds(item: pytest.Item) -> float:
    """A slow test's expected seconds (1 unless its marker says), 0 for the others."""
    marker = item.get_closest_marker("slow")
    return 0.0 if marker is None else float(marker.kwargs.get("seconds", 1.0))


def _shares(count: int, workers: int) -> list[int]:
    """How many tests worksteal first sends each worker: what is left over the workers left."""
    sizes = []
    for k in range(workers):
        sizes.append((count - sum(sizes)) // (workers - k))
    return sizes


def _units(slow: list[pytest.Item]) -> list[list[pytest.Item]]:
    """The slow tests in the units dealt out: one test, or the tests that share an
    ``xdist_group`` (a costly module fixture, made once in the worker that runs them)."""
    groups: dict[str, list[pytest.Item]] = {}
    units = []
    for item in slow:
        marker = item.get_closest_marker("xdist_group")
        if marker is None:
            units.append([item])
        else:
            name = marker.args[0] if marker.args else marker.kwargs["name"]
            if name not in groups:
                units.append(groups.setdefault(name, []))
            groups[name].append(item)
    return sorted(units, key=lambda unit: -sum(map(_seconds, unit)))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    slow = [i for i in items if _seconds(i) > 0]
    fast = [i for i in items if _seconds(i) == 0]
    sizes = _shares(len(items), workers)
    shares: list[list[pytest.Item]] = [[] for _ in sizes]
    load = [0.0] * workers
    for unit in _units(slow):
        room = [k for k in range(workers) if len(shares[k]) + len(unit) <= sizes[k]]
        k = min(room or range(workers), key=load.__getitem__)
        shares[k].extend(unit)
        load[k] += sum(map(_seconds, unit))
    for k, share in enumerate(shares):
        room = max(0, sizes[k] - len(share))
        share.extend(fast[:room])
        del fast[:room]
    items[:] = [item for share in shares for item in share] + fast


@pytest.fixture(autouse=True)
def _kernels(request: pytest.FixtureRequest) -> None:
    if request.node.get_closest_marker("cold_cache") is None:
        request.getfixturevalue("_kernels_compiled_once")


@pytest.fixture(scope="session")
def _kernels_compiled_once() -> None:
    from heave_gym.executors import compile_once

    compile_once(faults=True)


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    return min(4, (os.cpu_count() or 1) + 1)
