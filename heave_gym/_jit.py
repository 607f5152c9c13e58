"""The numba decorators every compiled part of heave-gym uses.

``kernel``: small pure functions of the hot path, inlined into their callers at numba-IR level
so that no call boundary is left inside the integrator's inner loop; ``error_model="numpy"``
drops Python's division-by-zero checks (a zero division gives inf/nan, which the env's failure
check catches). ``tick``: the once-per-controller-tick stages (sensors, controller, one tick
of RK4 steps, the tick log), compiled as functions of their own and called: inlined, each use
of an array argument of a function with loops or branches keeps an atomic reference-count
increment and decrement that numba's pruning cannot pair, ~100 per tick (measured: 1988
reference-count operations per 20-tick agent step inlined, 560 called; the closed loop 11 %
faster). ``entry``: the compiled entry points called from Python. All cache to disk, so a
fresh process compiles nothing twice.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy", inline="always")
tick = njit(cache=True, error_model="numpy")
entry = njit(cache=True, error_model="numpy")
entry_parallel = njit(cache=True, error_model="numpy", parallel=True)

__all__ = ["entry", "entry_parallel", "kernel", "tick"]
