"""The suite's order and its workers.

The slow tests run first (stable otherwise), so that pytest-xdist's workers start on them and
the short tests fill in around them, instead of a long test starting last while the other
workers stand idle. ``-n auto`` (pyproject's addopts) starts one worker more than the CPUs,
four at most: many tests spend part of their time waiting on something else (a Ray node
starting, a subprocess, the compile lock another worker holds), and the extra worker uses it.

OpenMP's idle threads sleep instead of spinning (``OMP_WAIT_POLICY=PASSIVE``, set here for the
workers and every process they start, unless already set): torch's threads and those of
numba's parallel kernels (its ``omp`` layer) otherwise spin between parallel regions, and with
more workers than CPUs the spinning threads take the CPUs from the ones that have work. The
numbers do not depend on it (the threads' work is the same; only how they wait changes).
"""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch or numba loads OpenMP


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    return min(4, (os.cpu_count() or 1) + 1)
