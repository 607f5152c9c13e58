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

Entry points take bundled arguments, at most six (``tests/test_layering.py``): NamedTuples of
arrays and scalars such as :class:`heave_gym.core.LoopState` and
:class:`heave_gym.core.LoopParams`, declared once and shared by an entry point and its
parallel twin. They cross from Python as plain tuples (``tuple(bundle)``), which numba's
dispatcher types in C (a NamedTuple argument costs about 0.7 µs more per call, measured), and
the kernel names them again with ``Bundle(*args)``, which compiles to nothing. numba's
parallel loops take no nested tuples, so a bundle holds arrays and scalars only. Each call
costs about 0.2 µs per array it unboxes, whatever its size (measured): the single env's step
is therefore one call of 42 arrays (:meth:`heave_gym.task.Task.advance`) rather than the
three a batch's step makes (the residual, the threaded loop, the results).

numba keys a cached function on its own source file only, but inlining and calls compile
the functions of other modules into it: edit ``hydraulics.py`` and ``core``'s cached loop would
still run the old code. So the functions of this package are keyed on
:func:`package_stamp`, a digest of every module of the package that defines compiled
functions, of this one and of :mod:`heave_gym.layout` (the packed rows' index constants): any
edit to any of them recompiles all of them in the next process, and an edit to any other
module recompiles nothing. The locators are numba's own
(in-tree ``__pycache__``, ``NUMBA_CACHE_DIR``, the user-wide cache for a read-only install)
with that stamp; they are put in front of numba's list for this package's files only.

Inside an entry point the tick loop runs on borrowed arrays (:func:`borrow`): numba counts
the references a compiled function holds to each array with an atomic increment and decrement
(``lock inc``/``lock dec``), several per array argument of every call and inlined function,
which its pruning leaves in place around loops and branches. Borrowed arrays carry no
reference count, so those become a test of a null pointer; the entry point's arguments and the
work arrays it allocates (kept alive to its end with :func:`keep_alive`) own the memory.
Measured with ``scripts/bench_env.py --against`` a checkout that counts them: a step of the
single env takes 0.88× the time (paired per repeat 0.83×), one of the vectorized env 0.81×
at N = 16 and 0.88× at N = 64; the numbers are the same bit for bit.
"""

import hashlib
import re
import sys
from pathlib import Path
from typing import Any

from numba import njit, types
from numba.core import caching, cgutils
from numba.extending import intrinsic

PACKAGE = Path(__file__).resolve().parent
#: a module defines compiled functions when a line starts with one of the decorators below,
#: numba's own ``@njit`` (the wave-stream kernels) or ``@intrinsic`` (the controller call), or
#: ``@compiled`` (a controller step, :mod:`heave_gym.controllers`)
_COMPILED = re.compile(rb"^@(kernel|tick|entry|entry_parallel|njit|intrinsic|compiled)\b", re.M)
#: modules compiled code depends on without defining any: these decorators, the row layouts
_ALWAYS = ("_jit.py", "layout.py")


def package_stamp(package: Path = PACKAGE) -> str:
    """SHA-256 over the names and bytes of the modules of ``package`` (and its subpackages)
    that define compiled functions, and of ``_jit.py`` and ``layout.py`` (the index constants
    of the packed rows): what every cached kernel of the package depends on."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        data, name = path.read_bytes(), path.relative_to(package).as_posix()
        if name in _ALWAYS or _COMPILED.search(data):
            digest.update(name.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


#: files outside the package whose compiled functions depend on it (controllers compiled with
#: :func:`heave_gym.controllers.compiled`): stamped with the package and their own bytes
_STAMPED: set[Path] = set()


def stamp_file(py_file: str) -> None:
    """Key the cached functions of ``py_file`` on this package's source and on the file's own
    bytes (it inlines the package's kernels: an edit to either recompiles it)."""
    path = Path(py_file).resolve()
    if PACKAGE not in path.parents:
        _STAMPED.add(path)


class _PackageStamped:
    """A numba cache locator for this package's files, stamped with :func:`package_stamp`
    (computed once per process: the source the process compiled is the source it loaded),
    and for the files of :func:`stamp_file`, with that and their own digest."""

    _stamp: str | None = None

    def get_source_stamp(self) -> str:
        if _PackageStamped._stamp is None:
            _PackageStamped._stamp = package_stamp()
        path = Path(self._py_file).resolve()
        if path in _STAMPED:
            return _PackageStamped._stamp + hashlib.sha256(path.read_bytes()).hexdigest()
        return _PackageStamped._stamp

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        path = Path(py_file).resolve()
        if PACKAGE not in path.parents and path not in _STAMPED:
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


def _numba_locator(name: str) -> type:
    """numba's locator class ``name`` (public in recent numba, underscored in older ones)."""
    return getattr(caching, name, None) or getattr(caching, "_" + name)


class _InTree(_PackageStamped, _numba_locator("InTreeCacheLocator")):  # type: ignore[misc]
    pass


class _UserProvided(_PackageStamped, _numba_locator("UserProvidedCacheLocator")):  # type: ignore[misc]
    pass


class _UserWide(_PackageStamped, _numba_locator("UserWideCacheLocator")):  # type: ignore[misc]
    pass


_LOCATORS = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
if not any(issubclass(c, _PackageStamped) for c in _LOCATORS):  # once, however often imported
    _LOCATORS[:0] = [_UserProvided, _InTree, _UserWide]

kernel = njit(cache=True, error_model="numpy", inline="always")
tick = njit(cache=True, error_model="numpy")
entry = njit(cache=True, error_model="numpy")
entry_parallel = njit(cache=True, error_model="numpy", parallel=True)

__all__ = ["ENV_ENTRIES", "borrow", "compile_notice", "entry", "entry_parallel", "entry_points",
           "keep_alive", "kernel", "kernels_cached", "package_stamp", "stages", "tick"]


def _borrowed(context: Any, builder: Any, typ: Any, value: Any) -> Any:
    """``value`` of numba type ``typ`` with the meminfo of every array in it set to null."""
    if isinstance(typ, types.Array):
        array = context.make_array(typ)(context, builder, value=value)
        array.meminfo = cgutils.get_null_value(array.meminfo.type)
        array.parent = cgutils.get_null_value(array.parent.type)
        return array._getvalue()
    if isinstance(typ, types.BaseTuple):
        for i, member in enumerate(typ):
            item = _borrowed(context, builder, member, builder.extract_value(value, i))
            value = builder.insert_value(value, item, i)
    return value


@intrinsic
def borrow(typingctx: Any, value: Any) -> Any:
    """``value`` (an array, or a tuple or NamedTuple of arrays, scalars and such tuples) with
    its arrays as borrowed references: the same data, shape and strides, no reference count,
    so numba's counting of them costs nothing. Views of a borrowed array are borrowed too.
    The caller keeps an owner of the memory alive for as long as they are used: an argument
    of the entry point, or an array it allocated and hands to :func:`keep_alive` at its end."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return _borrowed(context, builder, value, args[0])

    return value(value), codegen


@intrinsic
def keep_alive(typingctx: Any, owner: Any) -> Any:
    """A use of ``owner`` that does nothing: numba releases a variable after its last use, so
    ``owner`` (the arrays behind borrowed ones) lives until here."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return context.get_dummy_value()

    return types.none(owner), codegen

#: measured (README, Performance) on a 2-core machine: the first closed-loop entry point a
#: process compiles takes about 190 s from the env's construction to its first step (the
#: per-tick stages it calls are compiled with it), each other one then up to 15 s (the
#: threaded one 13 s, the serial one 4 s)
COMPILE_SECONDS = {"first": 190, "second": 15}
_notice = {"given": False}


def _cached(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds a compiled version of ``dispatcher`` for its
    source as it is now (an index whose source stamp matches)."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # numba's cache internals moved: say nothing rather than guess
        return True


def entry_points() -> dict[str, Any]:
    """The closed loop's entry points by name: ``step`` (a batch of one environment stepped
    by its task, :meth:`heave_gym.task.Task.advance`), ``threaded`` (a batch of several,
    :func:`heave_gym.core.advance_closed_loop_parallel`) and ``serial``
    (:func:`heave_gym.core.advance_closed_loop`, a bare simulation of one environment)."""
    from heave_gym import core, task

    return {"step": task.advance_step, "threaded": core.advance_closed_loop_parallel,
            "serial": core.advance_closed_loop}  # fmt: skip


def stages() -> Any:
    """What every closed-loop entry point calls, with the per-tick stages under it
    (:func:`heave_gym.core.closed_loop_member`): not cached, they compile with the first."""
    from heave_gym import core

    return core.closed_loop_member


#: the entry points environments and evaluations call (:func:`entry_points`)
ENV_ENTRIES = ("step", "threaded")


def kernels_cached(names: tuple[str, ...] = ENV_ENTRIES) -> bool:
    """Whether numba's cache holds the named entry points (:func:`entry_points`) for the
    package's source as it is now."""
    entries = entry_points()
    return all(_cached(entries[name]) for name in names)


def compile_notice(*names: str) -> None:
    """Print to stderr, once per process, that the simulation kernels are being compiled,
    when the cache lacks one of the named entry points (:func:`entry_points`) the caller is
    about to call; the estimate (:data:`COMPILE_SECONDS`) counts the per-tick stages when
    they are not cached (:func:`stages`) and each missing entry."""
    if _notice["given"]:
        return
    entries = entry_points()
    missing = sum(not _cached(entries[name]) for name in names)
    if missing:
        seconds = missing * COMPILE_SECONDS["second"]
        if not _cached(stages()):
            seconds += COMPILE_SECONDS["first"] - COMPILE_SECONDS["second"]
        _notice["given"] = True
        print(f"heave-gym: compiling the simulation kernels, about {seconds} s, once per "
              "install (later runs load them from the cache)",
              file=sys.stderr, flush=True)  # fmt: skip


def quiet_compile_notice() -> None:
    """No notice in this process (a worker whose parent has given it)."""
    _notice["given"] = True
