"""The controller interface: any compiled controller in the closed loop, chosen by name.

A controller is a numba function compiled for :data:`SIGNATURE` with :func:`compiled`,

    step(y, res, p, s, u) -> None

called once per controller tick inside the compiled loop (no Python per tick), with

- ``y`` (N_Y,): the sensor vector (:data:`heave_gym.sensors.MEASUREMENT`, ``Y.*``);
- ``res`` (N_RES,): the agent's residual (:data:`heave_gym.controller.RESIDUAL`, ``RES.*``),
  held over the agent period; a controller reads the levels it supports and leaves the rest;
- ``p``: its parameter row (its own :class:`~heave_gym.layout.Layout`, packed from the
  parameter file, one row per environment so rows may differ: ablations, tuning);
- ``s``: its state row (its own layout), which it updates in place; the row starts with the
  :data:`REPORT` fields, which the controller writes every tick (the tick log reads the
  valve commands there, the observation all four);
- ``u`` (3,): out, the three valve commands, clipped to [−1, 1] by the controller.

A :class:`Controller` bundles the step with its two layouts, the state a new episode starts
from (:class:`Start` → state row), and the residual modes it supports. The paper's
controller is one (:data:`heave_gym.controller.CLASSICAL`); ``examples/pi_controller.py``
is a worked example. :func:`resolve` turns a name (``"classical"``, an ablation such as
``"pi_only"``, a :func:`register` ed name) or an import path (``"my_pkg.module:MyController"``)
into a :class:`Selection`: the controller and the parameter overrides it runs with.

Inside the loop the controller is a first-class function (numba's ``FunctionType``): the
loop reads each environment's pair of addresses from a uint64 row (:func:`handles`) and calls
through it, so one cached compiled loop runs any controller (measured: about 12 ns per call).
A controller compiled with :func:`compiled` is cached like the package's own kernels, keyed on
its code and on the kernels it calls, so an edit to either recompiles it; it compiles when an
environment first runs it (a user's controller named by its import path, when resolved).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from pathlib import Path
from typing import Any, NamedTuple, NoReturn

import numpy as np
from numba import types
from numba.core import cgutils
from numba.experimental.function_type import _get_jit_address, _get_wrapper_address
from numba.extending import intrinsic

from heave_gym import _jit
from heave_gym.config import Config, ConfigError
from heave_gym.layout import Field, Layout, field

__all__ = ["ALARM_REPORT", "REPORT", "RP", "SIGNATURE", "Controller", "Selection", "Start",
           "as_controller", "compile_step", "compiled", "handles", "names", "own_sections",
           "register", "resolve", "source_digest"]  # fmt: skip

_ROW = types.float64[::1]
#: the step's signature: (y, res, p, s, u) -> None, every array float64, C-contiguous, 1-D
SIGNATURE = types.void(_ROW, _ROW, _ROW, _ROW, _ROW)
STEP_TYPE = types.FunctionType(SIGNATURE)

#: the fields every controller state row starts with, written by the controller each tick
REPORT: tuple[Field, ...] = (
    field("U", "1", "valve commands before the clip, last tick (the log and observation)",
          size=3),
    field("XERR", "m", "estimated tool error x_ref − x̂ in {b}, last tick (observation)", size=2),
    field("XDREF", "m/s", "reference tool velocity ẋ_ref in {b}, last tick (observation)",
          size=2),
    field("QDREF", "rad/s, rad/s, m/s", "joint-velocity reference q̇_ref, last tick "
          "(observation; zero for a controller without one)", size=3),
)  # fmt: skip
RP = Layout("report", "RP", "Controller report (the start of every controller state)",
            list(REPORT)).index  # fmt: skip
N_REPORT = sum(f.size for f in REPORT)

#: the fields a fault-detecting controller adds to its state (anywhere after REPORT), written
#: each tick; the evaluation reads them for its alarm metrics (heave_gym.metrics.ALARM_METRICS)
ALARM_REPORT: tuple[Field, ...] = (
    field("ALARMS", "1", "alarms raised since the episode's start (rising edges of ALARM_ON)"),
    field("ALARM_T", "s", "time of the last alarm raised (−1 before the first)"),
    field("ALARM_ON", "1", "the detectors that fired on the last tick (the controller's bits; "
          "0: none)"),
)  # fmt: skip


def compiled(fn: Callable[..., None]) -> Any:
    """A controller step, compiled for :data:`SIGNATURE` when a loop first needs its address
    (:meth:`Controller.handle`; importing a controller compiles nothing) and cached like the
    package's kernels, under the digest of its code and of what it calls
    (:func:`heave_gym._jit.function_stamp`): an edit to it or to a kernel it calls recompiles
    it. numba's ``error_model="numpy"``: a division by zero gives inf or nan, which the loop's
    failure check catches."""
    code = fn.__code__
    if code.co_argcount != len(SIGNATURE.args) or code.co_flags & (0x04 | 0x08):
        raise TypeError(f"controller step {fn.__qualname__}: takes (y, res, p, s, u), "
                        f"{code.co_argcount} positional arguments given")  # fmt: skip
    return _jit.stamped(error_model="numpy")(fn)


def compile_step(step: Any, name: str) -> None:
    """Compile ``step`` for :data:`SIGNATURE` now (from the cache when it holds it), or a
    ConfigError naming the controller ``name`` with numba's first line."""
    if SIGNATURE.args in step.signatures:
        return
    try:
        step.compile(SIGNATURE.args)
    except Exception as exc:
        raise ConfigError(f"controller {name!r}: its step does not compile for (y, res, p, s, "
                          f"u), float64 rows ({_first_line(exc)})") from None  # fmt: skip
    step.disable_compile()


class Start(NamedTuple):
    """What a controller's state is initialised from when an episode starts (at rest)."""

    q: np.ndarray  # (3,) joint positions, rad, rad, m
    target: np.ndarray  # (2,) the global target X_T, m (the tool point's global start)
    base: np.ndarray  # (6,) the base motion h, ḣ, ḧ, φ, φ̇, φ̈ at t = 0
    p_a: np.ndarray  # (3,) piston-side pressures, Pa
    p_b: np.ndarray  # (3,) rod-side pressures, Pa


def _zero_state(controller: Controller, p: np.ndarray, start: Start) -> np.ndarray:
    return np.zeros(controller.state.size)


@dataclass(frozen=True, eq=False)
class Controller:
    """A controller for the closed loop.

    ``step``: compiled with :func:`compiled`; ``params``, ``state``: its layouts (``state``
    begins with :data:`REPORT`); ``init_state(controller, p, start)``: the state row of a new
    episode from its parameter row ``p`` and the :class:`Start` (default zeros);
    ``residual_modes``: the env's residual modes it honours (``"valve"``,
    ``"joint_velocity"``, ``"task_velocity"``); ``pure``: for pure RL (``classical=False``),
    a function (rows, mode) → rows with the controller's part of that level switched off, or
    None when the controller has no such switch; ``section``: a section of the parameter file
    that this controller alone reads (sweep digests count it for its runs only, so adding a
    controller leaves every other result valid). A state layout that contains
    :data:`ALARM_REPORT` makes it a fault-detecting controller (:attr:`alarms`).
    """

    name: str
    step: Any
    params: Layout
    state: Layout
    init_state: Callable[[Controller, np.ndarray, Start], np.ndarray] = _zero_state
    residual_modes: tuple[str, ...] = ("valve",)
    pure: Callable[[np.ndarray, str], np.ndarray] | None = None
    description: str = ""
    section: str | None = None
    _handle: list = dataclass_field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        check(self)

    @property
    def alarms(self) -> int | None:
        """The offset of :data:`ALARM_REPORT` in its state row, or None (no detection)."""
        return getattr(self.state.index, "ALARMS", None)

    def pack(self, config: Config) -> np.ndarray:
        """Its parameter row from a root Config."""
        return self.params.pack(config)

    def handle(self) -> np.ndarray:
        """(2,) uint64: the compiled step's C-wrapper and native addresses (the loop calls
        the native one)."""
        if not self._handle:
            compile_step(self.step, self.name)
            addresses = (_get_wrapper_address(self.step, SIGNATURE),
                         _get_jit_address(self.step, SIGNATURE))  # fmt: skip
            self._handle.append(np.array(addresses, np.uint64))
        return self._handle[0]

    def start_state(self, p: np.ndarray, start: Start) -> np.ndarray:
        """The state row of a new episode, checked against the state layout."""
        s = np.asarray(self.init_state(self, p, start), dtype=np.float64)
        if s.shape != (self.state.size,):
            raise ValueError(f"controller {self.name}: init_state returned shape {s.shape}, "
                             f"its state layout has ({self.state.size},)")  # fmt: skip
        return s


def check(c: Controller) -> None:
    """A ConfigError naming the controller when it does not fit the interface."""
    where = f"controller {c.name!r}"
    if not _jit.is_stamped(c.step):
        raise ConfigError(f"{where}: its step must be compiled with @heave_gym.controllers"
                          ".compiled (signature (y, res, p, s, u))")  # fmt: skip
    for name, layout in (("params", c.params), ("state", c.state)):
        if not isinstance(layout, Layout):
            raise ConfigError(f"{where}: {name} must be a heave_gym.layout.Layout")
    head = [(f.name, f.size) for f in c.state.fields[: len(REPORT)]]
    want = [(f.name, f.size) for f in REPORT]
    if head != want:
        raise ConfigError(f"{where}: its state layout {c.state.name!r} must begin with "
                          f"heave_gym.controllers.REPORT {want}, got {head}")  # fmt: skip
    if c.alarms is not None:
        at = c.state.index._fields.index("ALARMS")
        found = [(f.name, f.size) for f in c.state.fields[at : at + len(ALARM_REPORT)]]
        if found != [(f.name, f.size) for f in ALARM_REPORT]:
            raise ConfigError(f"{where}: its state has ALARMS but not the fields of "
                              f"heave_gym.controllers.ALARM_REPORT in order, got {found}")
    known = ("valve", "joint_velocity", "task_velocity")
    bad = [m for m in c.residual_modes if m not in known]
    if bad or not c.residual_modes:
        raise ConfigError(f"{where}: residual_modes {c.residual_modes!r}: each one of {known}")


@intrinsic
def as_controller(typingctx: Any, rows: Any, e: Any) -> Any:
    """The controller step of environment ``e`` from its row of :func:`handles` (a numba
    first-class function built from the two addresses; no Python object involved)."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])

        def column(j: int) -> Any:
            index = [args[1], context.get_constant(types.intp, j)]
            slot = cgutils.get_item_pointer(context, builder, array_type, array, index)
            return builder.inttoptr(builder.load(slot), cgutils.voidptr_t)

        fn = cgutils.create_struct_proxy(STEP_TYPE)(context, builder)
        fn.c_addr = column(0)
        fn.py_addr = cgutils.get_null_value(cgutils.voidptr_t)
        fn.jit_addr = column(1)
        return fn._getvalue()

    return STEP_TYPE(rows, e), codegen


def handles(controller: Controller, n: int) -> np.ndarray:
    """(n, 2) uint64: the controller's addresses, one row per environment."""
    return np.repeat(controller.handle()[None], n, axis=0)


# --- selection by name ---------------------------------------------------------------------


class Selection(NamedTuple):
    """A controller and the parameter overrides it runs with (an ablation's)."""

    name: str
    controller: Controller
    overrides: Mapping[str, Any]

    def config(self, config: Config) -> Config:
        """``config`` with the selection's overrides."""
        return config.replace(dict(self.overrides)) if self.overrides else config

    def pack(self, config: Config) -> np.ndarray:
        """The parameter row for ``config`` with the overrides."""
        return self.controller.pack(self.config(config))


_REGISTERED: dict[str, tuple[Controller, Mapping[str, Any]]] = {}


def register(controller: Controller, name: str | None = None,
             overrides: Mapping[str, Any] | None = None) -> Controller:  # fmt: skip
    """Make ``controller`` selectable as ``name`` (default its own name), optionally with
    parameter overrides (a variant); returns it. A name already taken by another controller
    or variant is a ConfigError: a registered name always means the same controller (the
    benchmark's ``classical`` row is the paper's, whatever else was loaded)."""
    name = name or controller.name
    entry = (controller, dict(overrides or {}))
    taken = _REGISTERED.get(name)
    if taken is not None and (taken[0] is not controller or taken[1] != entry[1]) and not (
            _source(taken[0]) == _source(controller) and taken[1] == entry[1]):  # fmt: skip
        raise ConfigError(f"controller {name!r}: the name is taken ({taken[0].name}"
                          f"{', a variant' if taken[1] else ''}); register yours under "
                          "another name")  # fmt: skip
    _REGISTERED[name] = entry
    return controller


def _source(controller: Controller) -> str:
    """The file that defines a controller's step (one file imported twice, under two module
    names, registers the same controller)."""
    py = getattr(controller.step, "py_func", None)
    return str(Path(py.__code__.co_filename).resolve()) if py is not None else repr(controller)


def _builtin() -> None:
    import heave_gym.controller
    import heave_gym.enhanced
    import heave_gym.supervisor  # noqa: F401  (the stronger baseline, the fault-aware option)


def own_sections() -> frozenset[str]:
    """The parameter-file sections that a registered controller reads alone
    (:attr:`Controller.section`)."""
    _builtin()
    return frozenset(c.section for c, _ in _REGISTERED.values() if c.section)


def names() -> list[str]:
    """The registered names: the paper's controller, its ablations, and any registered."""
    _builtin()
    return list(_REGISTERED)


def resolve(spec: str | Controller | Selection) -> Selection:
    """The :class:`Selection` for a registered name or an import path ``module:attribute`` or
    ``path/to/file.py:attribute`` (a :class:`Controller`), or a ConfigError naming ``spec``."""
    if isinstance(spec, Selection):
        return spec
    _builtin()
    if isinstance(spec, Controller):  # registered under its name if free (copies find it)
        if _REGISTERED.setdefault(spec.name, (spec, {}))[0] is not spec:
            raise ConfigError(f"controller {spec.name!r}: another controller has that name")
        return Selection(spec.name, spec, {})
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"controller: expected a name or 'module:attribute', got {spec!r}")
    if spec in _REGISTERED:
        c, overrides = _REGISTERED[spec]
        return Selection(spec, c, overrides)
    if ":" not in spec:
        raise ConfigError(f"controller: {spec!r} is not one of {', '.join(_REGISTERED)}, "
                          "nor an import path 'module:attribute'")  # fmt: skip
    module_name, _, attribute = spec.rpartition(":")
    module = _import(spec, module_name)
    obj = getattr(module, attribute, None)
    if not isinstance(obj, Controller):
        raise ConfigError(f"controller {spec!r}: {module_name}:{attribute} is "
                          f"{'missing' if obj is None else type(obj).__name__}, "
                          "not a heave_gym.controllers.Controller")  # fmt: skip
    compile_step(obj.step, spec)  # a user's step that does not compile: an error here
    return Selection(spec, obj, {})


def _import(spec: str, module_name: str) -> Any:
    """The module of an import path: a file (``path/to/file.py``), or a module importable
    as it is or from the current folder (as ``python -m`` would find it)."""
    if module_name.endswith(".py"):
        path = Path(module_name).resolve()
        if not path.is_file():
            raise ConfigError(f"controller {spec!r}: no file {module_name}")
        name = "heave_gym_user_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        if name not in sys.modules:
            loader = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules[name] = module
            try:
                loader.loader.exec_module(module)
            except BaseException as exc:
                del sys.modules[name]
                _import_failed(spec, module_name, exc)
        return sys.modules[name]
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name != module_name.partition(".")[0] or os.getcwd() in sys.path:
            raise ConfigError(
                f"controller {spec!r}: cannot import {module_name!r} ({err})"
            ) from None
    except Exception as exc:
        _import_failed(spec, module_name, exc)
    sys.path.append(os.getcwd())
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        raise ConfigError(f"controller {spec!r}: cannot import {module_name!r} ({err})") from None
    except Exception as exc:
        _import_failed(spec, module_name, exc)


def _import_failed(spec: str, module_name: str, exc: BaseException) -> NoReturn:
    """One ConfigError line for a controller module that fails to import (a syntax error, an
    exception it raises, a step numba cannot compile for :data:`SIGNATURE`)."""
    if isinstance(exc, KeyboardInterrupt | SystemExit):
        raise exc
    if isinstance(exc, ConfigError):
        raise ConfigError(f"controller {spec!r}: {exc}") from None
    raise ConfigError(f"controller {spec!r}: importing {module_name} failed "
                      f"({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    """The exception's type and the first line of its message, at most 300 characters."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    why = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    return f"{why:.300}"


def source_digest(spec: str | Controller | Selection) -> str:
    """ "" for a controller of this package (its runs are keyed on the parameters and version),
    else "+" and a digest of the file that defines its step: a sweep redoes the runs of a
    user's controller after an edit to it instead of mixing old results in."""
    step = resolve(spec).controller.step
    path = Path(step.py_func.__code__.co_filename).resolve()
    if _jit.PACKAGE in path.parents:
        return ""
    return "+" + hashlib.sha256(path.read_bytes()).hexdigest()[:16]
