"""Time the mechanics kernels called from a compiled loop, as the integrator will call them.

    python scripts/bench_mechanics.py [calls]

Prints nanoseconds per call (best of five runs) of mass_bias_kernel, cylinder_kernel and
jacobian_kernel; the pose changes every call so nothing is hoisted out of the loop.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np
from numba import njit

from heave_gym import load_config
from heave_gym.dynamics import cylinder_kernel, mass_bias_kernel
from heave_gym.kinematics import jacobian_kernel, pack_mechanics


@njit(cache=True)
def _loop_mass_bias(n: int, mech: np.ndarray) -> float:
    q = np.array([1.9, 1.6, 0.1])
    qd = np.array([0.3, -0.2, 0.1])
    base = np.array([0.01, 0.1, -0.5, 0.05, 0.1, -0.3])
    mm = np.empty((3, 3))
    b = np.empty(3)
    acc = 0.0
    for k in range(n):
        q[0] = 1.9 + 1e-7 * k
        mass_bias_kernel(q, qd, base, mech, mm, b)
        acc += b[0] + mm[0, 0]
    return acc


@njit(cache=True)
def _loop_cylinders(n: int, mech: np.ndarray) -> float:
    q = np.array([1.9, 1.6, 0.1])
    lengths = np.empty(3)
    c = np.empty(3)
    acc = 0.0
    for k in range(n):
        q[0] = 1.9 + 1e-7 * k
        cylinder_kernel(q, mech, lengths, c)
        acc += lengths[0] + c[1]
    return acc


@njit(cache=True)
def _loop_jacobian(n: int, mech: np.ndarray) -> float:
    q = np.array([1.9, 1.6, 0.1])
    jac = np.empty((2, 3))
    acc = 0.0
    for k in range(n):
        q[0] = 1.9 + 1e-7 * k
        jacobian_kernel(q, mech, jac)
        acc += jac[0, 0]
    return acc


def ns_per_call(loop: Callable[[int, np.ndarray], float], n: int, mech: np.ndarray) -> float:
    loop(10, mech)  # compile
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        loop(n, mech)
        best = min(best, time.perf_counter() - start)
    return 1e9 * best / n


def main(argv: list[str]) -> None:
    n = int(argv[0]) if argv else 1_000_000
    mech = pack_mechanics(load_config())
    for name, loop in [
        ("mass_bias_kernel", _loop_mass_bias),
        ("cylinder_kernel", _loop_cylinders),
        ("jacobian_kernel", _loop_jacobian),
    ]:
        print(f"{name:18s} {ns_per_call(loop, n, mech):6.1f} ns/call ({n} calls)")


if __name__ == "__main__":
    main(sys.argv[1:])
