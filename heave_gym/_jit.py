"""The two numba decorators every compiled part of heave-gym uses.

``kernel``: small pure functions of the hot path, inlined into their callers at numba-IR level
so that no call boundary (argument structs, reference counts) is left inside the integrator's
inner loop; ``error_model="numpy"`` drops Python's division-by-zero checks (a zero division
gives inf/nan, which the env's failure check catches). ``entry``: the compiled entry points
called from Python. Both cache to disk, so a fresh process compiles nothing twice.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy", inline="always")
entry = njit(cache=True, error_model="numpy")
entry_parallel = njit(cache=True, error_model="numpy", parallel=True)

__all__ = ["entry", "entry_parallel", "kernel"]
