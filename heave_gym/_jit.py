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
fresh process compiles nothing twice; :func:`compile_notice` says so once when a process is
about to compile them.
"""

import sys
from typing import Any

from numba import njit

kernel = njit(cache=True, error_model="numpy", inline="always")
tick = njit(cache=True, error_model="numpy")
entry = njit(cache=True, error_model="numpy")
entry_parallel = njit(cache=True, error_model="numpy", parallel=True)

__all__ = ["compile_notice", "entry", "entry_parallel", "kernel", "tick"]

#: measured (README, Performance) on a 2-core machine: the first closed-loop entry point a
#: process compiles takes about 25 s (the per-tick stages it calls are compiled with it), the
#: other one (serial or threaded) then about 3 s
COMPILE_SECONDS = {"first": 25, "second": 3}
_notice = {"given": False}


def _cached(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds a compiled version of ``dispatcher`` for its
    source as it is now (an index whose source stamp matches)."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # numba's cache internals moved: say nothing rather than guess
        return True


def compile_notice(parallel: bool = False) -> None:
    """Print to stderr, once per process, that the simulation kernels are being compiled,
    when the cache lacks the closed loop's entry point (``parallel``: the threaded one too)."""
    from heave_gym import core

    if _notice["given"]:
        return
    serial, threaded = _cached(core.advance_closed_loop), _cached(core.advance_closed_loop_parallel)
    missing = (not serial) + (parallel and not threaded)
    if missing:  # the first entry compiled brings the per-tick stages with it
        first = "second" if serial or threaded else "first"
        seconds = COMPILE_SECONDS[first] + (missing - 1) * COMPILE_SECONDS["second"]
        _notice["given"] = True
        print(f"heave-gym: compiling the simulation kernels, about {seconds} s, once per "
              "install (later runs load them from the cache)",
              file=sys.stderr, flush=True)  # fmt: skip


def quiet_compile_notice() -> None:
    """No notice in this process (a worker whose parent has given it)."""
    _notice["given"] = True
