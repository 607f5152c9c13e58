"""The numba decorators every compiled part of heave-gym uses, and how their cache is keyed.

``kernel``: small pure functions of the hot path, compiled once each and inlined into their
callers by LLVM (``forceinline``: the ``alwaysinline`` attribute), so that no call boundary is
left in the inner loops; ``error_model="numpy"`` drops Python's division-by-zero checks (a
zero division gives inf/nan, which the env's failure check catches). ``ir_kernel``: the
integrator's own kernels (:mod:`heave_gym.core`: the right-hand side, the stepper's trial
step, error and bookkeeping), inlined at numba-IR level instead, into each caller.

numba's IR-level inlining re-translates a kernel's whole call tree at every call site, which
was most of a cold compile when every kernel used it (numba's pass timings: 47 s of the
physics tick's 96 s in the inliner, then lowering the inlined IR; the LLVM passes a few
seconds): 125 s to the first step on a 2-core machine. With LLVM inlining everywhere the first
step takes 33 s, but the step itself 4-8 % longer; with the integrator's kernels IR-inlined
and the others LLVM-inlined, 46 s and within 1-3 % (``scripts/bench_env.py --against``, one
core, paired; the numbers are the same bit for bit either way). The fixed-step stepper and
the fault hooks compile only for a loop that takes them (:func:`heave_gym.core.physics_tick`,
:attr:`heave_gym.core.LoopParams.hooks`), and the loop copies rows with loops, not slice
assignments (each array type's shape check compiles its error message, ~1.5 s): 27 s to the
first step.

``tick``: the once-per-controller-tick stages (sensors, controller, one tick of RK4 steps, the
tick log), compiled as functions of their own and called: inlined, each use of an array
argument of a function with loops or branches keeps an atomic reference-count increment and
decrement that numba's pruning cannot pair, ~100 per tick (measured: 1988 reference-count
operations per 20-tick agent step inlined, 560 called; the closed loop 11 % faster).
``entry``: the compiled entry points called from Python. All cache to disk, so a fresh
process compiles nothing twice; :func:`compile_notice` says so once when a process is about
to compile them.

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

numba keys a cached function on its own source file's time stamp and size, but a compiled
function carries the code of the functions it inlines, and a caller's cached object code holds
its own copy of those it calls: edit ``hydraulics.py`` and ``core``'s cached loop would still
run the old code. So every function compiled with these decorators (and every controller
step, :func:`heave_gym.controllers.compiled`) is cached under :func:`function_stamp`: a digest
of what numba compiles for it, its bytecode (not its docstring, comments or line numbers), its
constants, defaults and closure, and the value of every global it reads, the functions it
calls by their own stamps. An edit recompiles the functions whose code it changes and those
that call them, directly or not; a comment or docstring recompiles nothing. A controller is
called through its address (:func:`heave_gym.controllers.as_controller`), so an edit to one
recompiles that controller alone. The cache files are numba's, in numba's places (the
in-tree ``__pycache__``, ``NUMBA_CACHE_DIR``, the user-wide cache for a read-only install),
named after the function and its stamp: going back to an earlier version of a function finds
its earlier files.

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
import types as pytypes
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, types
from numba.core import caching, cgutils
from numba.core.dispatcher import Dispatcher
from numba.extending import intrinsic

PACKAGE = Path(__file__).resolve().parent
#: a module defines compiled functions when a line starts with one of the decorators below,
#: numba's own ``@njit`` or ``@intrinsic`` (the controller call), or ``@compiled`` (a
#: controller step, :mod:`heave_gym.controllers`)
_COMPILED = re.compile(
    rb"^@(kernel|ir_kernel|tick|entry|entry_parallel|stamped|njit|intrinsic|compiled)\b", re.M
)
#: modules compiled code depends on without defining any: these decorators, the row layouts
_ALWAYS = ("_jit.py", "layout.py")


def package_stamp(package: Path = PACKAGE) -> str:
    """SHA-256 over the names and bytes of the modules of ``package`` (and its subpackages)
    that define compiled functions, and of ``_jit.py`` and ``layout.py``: one digest of the
    package's compiled source, which a Ray worker compares with its driver's."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        data, name = path.read_bytes(), path.relative_to(package).as_posix()
        if name in _ALWAYS or _COMPILED.search(data):
            digest.update(name.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


# --- function stamps ---------------------------------------------------------------------

_STAMPS: dict[Any, str] = {}
_BUSY: set[Any] = set()
#: modules whose functions are read by name, not by their code (their version is numba's or
#: numpy's, which numba's cache index and the environment pin)
_BY_NAME = ("numba", "numpy", "builtins", "math", "cmath")
#: globals the stamps could not read by value, which took their module's whole file instead
#: (``tests/test_cache.py`` checks that the package's kernels need none)
FALLBACKS: list[str] = []


def _names(code: pytypes.CodeType) -> set[str]:
    """Every global or attribute name ``code`` and the code nested in it read."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, pytypes.CodeType):
            names |= _names(const)
    return names


def _code(code: pytypes.CodeType, doc: str | None = None) -> bytes:
    """The bytecode, constants and names of ``code`` (no line numbers; the docstring
    ``doc`` left out)."""
    consts = code.co_consts
    if doc is not None and consts and consts[0] == doc:
        consts = consts[1:]
    head = repr((code.co_argcount, code.co_kwonlyargcount, code.co_flags, code.co_names))
    parts = [code.co_code, head.encode()]
    for const in consts:
        parts.append(_code(const) if isinstance(const, pytypes.CodeType) else _value(const))
    return b"\0".join(parts)


def _function(fn: pytypes.FunctionType) -> bytes:
    """What numba compiles of ``fn``: its code, defaults and closure, and each global it reads
    by value (of a module of this package, each attribute read from it)."""
    names = _names(fn.__code__)
    parts = [_code(fn.__code__, fn.__doc__), _value(fn.__defaults__), _value(fn.__kwdefaults__)]
    parts += [_value(cell.cell_contents) for cell in fn.__closure__ or ()]
    scope = fn.__globals__
    for name in sorted(names & scope.keys()):
        value = scope[name]
        parts.append(name.encode() + b"=" + _value(value))
        if isinstance(value, pytypes.ModuleType) and not value.__name__.startswith(_BY_NAME):
            for attr in sorted(a for a in names if hasattr(value, a)):
                parts.append(f"{name}.{attr}=".encode() + _value(getattr(value, attr)))
    return b"\0".join(parts)


def _guarded(key: Any, label: str, digest: Callable[[], bytes]) -> bytes:
    """``digest()``, or a placeholder when ``key`` is being digested already (recursion)."""
    if key in _BUSY:
        return f"recursive:{label}".encode()
    _BUSY.add(key)
    try:
        return digest()
    finally:
        _BUSY.discard(key)


def _value(value: Any) -> bytes:
    """A digestible form of a global a compiled function reads: numba freezes numbers,
    tuples and arrays into the code, and compiles the functions it calls."""
    if value is None or isinstance(value, bool | int | float | complex | str | bytes):
        return f"{type(value).__name__}:{value!r}".encode()
    if isinstance(value, Dispatcher):
        return b"jit:" + function_stamp(value).encode()
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return _value(type(value)) + _value(tuple(value))
    if isinstance(value, tuple | list):
        return f"{type(value).__name__}(".encode() + b",".join(map(_value, value)) + b")"
    if isinstance(value, np.ndarray):
        data = hashlib.sha256(np.ascontiguousarray(value).tobytes()).digest()
        return f"array:{value.dtype.str}{value.shape}:".encode() + data
    if isinstance(value, np.generic | types.Type):
        return f"{type(value).__name__}:{value!r}".encode()
    if isinstance(value, pytypes.ModuleType):
        return f"module:{value.__name__}".encode()
    if isinstance(value, type):
        fields = getattr(value, "_fields", None)
        return f"class:{value.__module__}.{value.__qualname__}{fields!r}".encode()
    defn = getattr(value, "_defn", None)  # an @intrinsic: its typing and code generation
    if isinstance(defn, pytypes.FunctionType):
        return b"intrinsic:" + _guarded(value, defn.__qualname__, lambda: _value(defn))
    if isinstance(value, pytypes.FunctionType | pytypes.BuiltinFunctionType):
        module = getattr(value, "__module__", None) or ""
        name = f"{module}.{value.__qualname__}"
        if isinstance(value, pytypes.BuiltinFunctionType) or module.startswith(_BY_NAME):
            return f"function:{name}".encode()
        return b"function:" + _guarded(value, name, lambda: _function(value))
    kind = f"{type(value).__module__}.{type(value).__qualname__}"
    FALLBACKS.append(kind)
    path = getattr(sys.modules.get(type(value).__module__), "__file__", None)
    data = Path(path).read_bytes() if path else b""
    return f"object:{kind}:".encode() + hashlib.sha256(data).digest()


def function_stamp(dispatcher: Any) -> str:
    """SHA-256 over what numba compiles for ``dispatcher`` (a numba function): its options and
    :func:`_function` of its Python function. Computed once per process, from the code the
    process imported: the code it would compile."""
    fn = dispatcher.py_func
    stamp = _STAMPS.get(fn)
    if stamp is None:
        options = repr(sorted(dispatcher.targetoptions.items())).encode()
        body = _guarded(fn, fn.__qualname__, lambda: _function(fn))
        if fn in _BUSY:  # asked again while its own digest is being taken (recursion): the
            # placeholder digest, not stored
            return hashlib.sha256(options + b"\0" + body).hexdigest()
        stamp = _STAMPS[fn] = hashlib.sha256(options + b"\0" + body).hexdigest()
    return stamp


class StampedCache(caching.FunctionCache):
    """numba's per-function disk cache, its files named after the function and its
    :func:`function_stamp` (no line number: moving a function recompiles nothing) and its
    index keyed on that stamp instead of the file's time stamp and size. The stamp is taken
    when the cache is first read or written, once every global of the module exists."""

    def __init__(self, py_func: Any, dispatcher: Any) -> None:
        super().__init__(py_func)
        self._dispatcher = dispatcher
        self._stamp: str | None = None

    def _index(self) -> Any:
        if self._stamp is None:
            stamp = function_stamp(self._dispatcher)
            module = Path(self._py_func.__code__.co_filename).stem
            name = f"{module}.{self._py_func.__qualname__}".replace("<", "").replace(">", "")
            version = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
            self._cache_file = caching.IndexDataCacheFile(
                cache_path=self._cache_path, filename_base=f"{name}-{stamp[:16]}.{version}",
                source_stamp=stamp)  # fmt: skip
            self._stamp = stamp
        return self._cache_file

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        self._index()
        return super().load_overload(sig, target_context)

    def save_overload(self, sig: Any, data: Any) -> None:
        self._index()
        super().save_overload(sig, data)

    def holds_any(self) -> bool:
        """Whether the cache holds a compiled version of the function as it is now."""
        return bool(self._index()._load_index())

    def signatures(self) -> list[tuple]:
        """The argument types of each compiled version the cache holds of the function as it
        is now."""
        return [key[0] for key in self._index()._load_index()]


def stamped(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """numba's ``njit(**options)``, cached under :func:`function_stamp` (:class:`StampedCache`)."""

    def decorate(fn: Callable[..., Any]) -> Any:
        dispatcher = njit(**options)(fn)
        dispatcher._cache = StampedCache(dispatcher.py_func, dispatcher)
        return dispatcher

    return decorate


def is_stamped(fn: Any) -> bool:
    """Whether ``fn`` is a numba function made by :func:`stamped` (cached under its stamp)."""
    return isinstance(getattr(fn, "_cache", None), StampedCache)


#: no C-callable wrapper (numba's cfunc wrapper serves first-class function calls, which only
#: the controllers take part in; one less function to compile per kernel)
_OPTIONS = {"error_model": "numpy", "no_cfunc_wrapper": True}
kernel = stamped(**_OPTIONS, forceinline=True)
ir_kernel = stamped(**_OPTIONS, inline="always")
tick = stamped(**_OPTIONS)
entry = stamped(**_OPTIONS)
entry_parallel = stamped(**_OPTIONS, parallel=True)

__all__ = ["ENV_ENTRIES", "borrow", "compile_notice", "entry", "entry_parallel", "entry_points",
           "function_stamp", "ir_kernel", "is_stamped", "keep_alive", "kernel", "kernels_cached",
           "package_stamp", "stamped", "tick"]  # fmt: skip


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

#: measured (``scripts/bench_startup.py``, docs/performance.md) on a 2-core machine: the first
#: closed-loop entry point a process compiles takes about 27 s from the process's start to its
#: first step (the per-tick stages it calls compile with it, and the paper's controller); each
#: other one then about 3 s (the vector env on an empty cache takes 1-3 s longer than the
#: single env); an entry point's version with the fault hooks about 8 s
COMPILE_SECONDS = {"first": 27, "second": 3, "hooks": 8}
#: what each entry point is, for the notice
ENTRY_MEANING = {"step": "the single env's step", "threaded": "the threaded batch loop",
                 "serial": "the serial loop"}  # fmt: skip
_notice = {"given": False, "hooks": False}


def _cached(dispatcher: Any, hooks: bool = False) -> bool:
    """Whether the on-disk cache holds a compiled version of ``dispatcher`` as it is now; with
    ``hooks``, one that runs the fault hooks (:attr:`heave_gym.core.LoopParams.hooks`)."""
    if not hooks:
        return bool(dispatcher._cache.holds_any())
    return any(_runs_hooks(signature) for signature in dispatcher._cache.signatures())


def _runs_hooks(signature: tuple) -> bool:
    """Whether an entry point's argument types hold a :class:`heave_gym.core.LoopParams` whose
    ``hooks`` is a boolean (not None: a loop compiled with the fault hooks)."""
    from heave_gym.core import LoopParams

    size = len(LoopParams._fields)
    return any(isinstance(t, types.BaseTuple) and len(t) == size and t[size - 1] == types.boolean
               for t in signature)  # fmt: skip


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


def kernels_cached(names: tuple[str, ...] = ENV_ENTRIES, hooks: bool = False) -> bool:
    """Whether numba's cache holds the named entry points (:func:`entry_points`) for the
    package's source as it is now (with ``hooks``, their versions with the fault hooks)."""
    entries = entry_points()
    return all(_cached(entries[name], hooks) for name in names)


def compile_notice(*names: str, hooks: bool = False) -> None:
    """Print to stderr, once per process, what is about to compile and for about how long,
    when the cache lacks one of the named entry points (:func:`entry_points`) the caller is
    about to call; the estimate (:data:`COMPILE_SECONDS`) counts the per-tick stages when
    they are not cached (:func:`stages`) and each missing entry. With ``hooks``: a batch's
    first episode with faults, about to call the loop with the fault hooks (once per process
    too)."""
    if hooks:
        _hooks_notice(names)
        return
    if _notice["given"]:
        return
    entries = entry_points()
    missing = [name for name in names if not _cached(entries[name])]
    if missing:
        seconds = len(missing) * COMPILE_SECONDS["second"]
        what = " and ".join(ENTRY_MEANING[name] for name in missing)
        if not _cached(stages()):
            seconds += COMPILE_SECONDS["first"] - COMPILE_SECONDS["second"]
            what = f"the closed loop (physics, sensors, controller) for {what}"
        _notice["given"] = True
        print(f"heave-gym: compiling {what}, about {seconds} s on a 2-core machine, once per "
              "install and after an edit to the compiled code (later runs load it from the "
              "cache)", file=sys.stderr, flush=True)  # fmt: skip


def _hooks_notice(names: tuple[str, ...]) -> None:
    """:func:`compile_notice` for the loops with the fault hooks."""
    if _notice["hooks"]:
        return
    entries = entry_points()
    missing = [name for name in names if not _cached(entries[name], hooks=True)]
    if missing:
        _notice["hooks"] = True
        what = " and ".join(ENTRY_MEANING[name] for name in missing)
        seconds = len(missing) * COMPILE_SECONDS["hooks"]
        print(f"heave-gym: compiling the fault hooks into {what}, about {seconds} s on a 2-core "
              "machine, once per install and after an edit to the compiled code",
              file=sys.stderr, flush=True)  # fmt: skip


def quiet_compile_notice() -> None:
    """No notice in this process (a worker whose parent has given it)."""
    _notice["given"] = _notice["hooks"] = True
