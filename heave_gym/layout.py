"""Declared packed rows: each field of each float64 row the compiled kernels take, once.

The kernels read their parameters and states from flat float64 rows (gymnax's plain data):
the plant state, the mechanics, the hydraulics (one row per cylinder), the controller's
parameters, state and residual, the sensors' parameters, state, measurement and noise draws,
the base motion, the tick log, the observation and the reward. Each row is a :class:`Layout`,
declared in the module that owns it as a list of :class:`Field` s: name, size, unit, meaning,
and where the value comes from in the parameter file. The declaration generates

- the index constants: ``layout.index``, a named tuple of each field's first entry
  (``MECH.L1``, ``HYD.BETA``, ``CP.KP``); compiled code reads them as constants;
- the size, ``layout.size``;
- the packing, :meth:`Layout.pack`, from a root :class:`heave_gym.config.Config`;
- the tables of ``docs/design.md`` ("Packed rows"), :func:`markdown`.

So adding a parameter to a kernel is one field in one list: its index, its packing and its
documentation follow. ``tests/test_layout.py`` checks that every leaf of the parameter file
reaches a field or is named in :data:`READ_IN_PYTHON`, and that the docs are current.

A kernel reads the index constants by value: its cache key (:func:`heave_gym._jit.function_stamp`)
holds the offsets it reads, so moving a field recompiles the kernels that read that row.
"""

from __future__ import annotations

import collections
import sys
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from heave_gym.config import Config

__all__ = ["READ_IN_PYTHON", "Field", "Layout", "field", "layouts", "markdown"]

#: parameter-file leaves (or sections) that reach no packed row, and the module that reads them
#: (the longest matching prefix names it; ``tests/test_layout.py`` checks that it does)
READ_IN_PYTHON: dict[str, str] = {
    "sim.dt_phys": "plant",  # the stepping (:class:`heave_gym.core.StepParams`), arguments
    "sim.stepping": "plant",  # of the loop
    "sim.dt_min": "plant",
    "sim.tolerance": "plant",
    "sim.pressure_tolerance": "plant",
    "sim.dt_ctrl": "simulation",  # the controller tick (also packed into filter poles)
    "sim.dt_agent": "simulation",  # the ticks per agent step
    "sim.episode_duration": "env",
    "sim.start_pose": "simulation",
    "waves": "waves",  # the base-motion source: tick tables in, not parameters
    "platform": "waves",  # the platform's envelope the motion is scaled to
    "env.residual_mode": "batch",
    "env.classical": "batch",
    "env.residual_scale": "task",
    "env.pure_scale": "task",
    "env.render_trace": "env",
    "env.randomize.enabled": "batch",
    "env.randomize": "randomize",
    "hydraulics.check": "hydraulics",  # the explicit-stability check of the parameters
    "faults": "faults",  # an episode's fault specifications, packed per episode
}

_REGISTRY: dict[str, Layout] = {}


class Field(NamedTuple):
    """One field of a packed row.

    ``keys`` are the parameter-file leaves its value is computed from; ``value(config)``
    computes it (by default: the one key's value). A field with neither is written by code
    (a state, a flag, an output) and packs as zero unless ``value`` gives a constant.
    ``label`` names the entries in traces and tables (``label1``, ``label2``, ... for size > 1,
    or one name per entry when it is a tuple).
    """

    name: str
    size: int
    unit: str
    meaning: str
    keys: tuple[str, ...]
    value: Callable[[Config], Any] | None
    label: str | tuple[str, ...]


def field(
    name: str,
    unit: str,
    meaning: str,
    *keys: str,
    size: int = 1,
    value: Callable[[Config], Any] | None = None,
    label: str | tuple[str, ...] | None = None,
) -> Field:
    """A :class:`Field`; ``label`` defaults to the lower-case name."""
    if value is None and len(keys) > 1:
        raise ValueError(f"field {name}: several keys need a value function")
    if isinstance(label, tuple) and len(label) != size:
        raise ValueError(f"field {name}: {len(label)} labels for {size} entries")
    return Field(name, size, unit, meaning, keys, value, name.lower() if label is None else label)


class Layout:
    """A packed row: its fields in order, their offsets (``index``) and the row's ``size``.

    ``rows`` > 0 declares a block of that many rows (the hydraulics: one per cylinder), each
    field's value then being one value per row or one for all. ``tail`` describes entries
    appended after the declared fields at run time (a ring buffer, the previous action).
    """

    def __init__(
        self,
        name: str,
        index_name: str,
        title: str,
        fields: Sequence[Field],
        rows: int = 0,
        tail: str = "",
    ) -> None:
        names = [f.name for f in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: duplicate field names")
        offsets, start = [], 0
        for f in fields:
            offsets.append(start)
            start += f.size
        self.name, self.index_name, self.title = name, index_name, title
        self.fields, self.rows, self.tail = tuple(fields), rows, tail
        self.size = start
        self.index = collections.namedtuple(f"{index_name}Index", names)(*offsets)
        module = sys._getframe(1).f_globals.get("__name__", "")
        if module.startswith("heave_gym."):
            if name in _REGISTRY:  # the package's rows (documented); a user's are not kept
                raise ValueError(f"layout {name}: declared twice")
            _REGISTRY[name] = self
            self.module = module

    def field(self, name: str) -> Field:
        """The field called ``name``."""
        return self.fields[self.index._fields.index(name)]

    def labels(self) -> tuple[str, ...]:
        """A name per entry: the field's label, numbered from 1 when the field has several."""
        out: list[str] = []
        for f in self.fields:
            if isinstance(f.label, tuple):
                out += f.label
            else:
                out += [f.label] if f.size == 1 else [f"{f.label}{i + 1}" for i in range(f.size)]
        return tuple(out)

    def keys(self) -> set[str]:
        """The parameter-file leaves the row is packed from."""
        return {k for f in self.fields for k in f.keys}

    def pack(self, config: Config) -> np.ndarray:
        """The row (size,), or block (rows, size), from a root Config; fields written by code
        are zero."""
        out = np.zeros((self.rows, self.size) if self.rows else self.size)
        for f, start in zip(self.fields, self.index, strict=True):
            if f.value is None and not f.keys:
                continue
            value = f.value(config) if f.value is not None else config[f.keys[0]]
            if self.rows and f.size == 1:
                out[:, start] = value
            else:
                out[..., start : start + f.size] = value
        return out

    def table(self) -> str:
        """The row as a Markdown table: index, size, meaning, unit, source."""
        head = "| index | size | meaning | unit | from the parameter file |\n|---|---|---|---|---|"
        lines = [head]
        for f, start in zip(self.fields, self.index, strict=True):
            if f.keys:
                source = ", ".join(f"`{k}`" for k in f.keys)
            else:
                source = "constant" if f.value is not None else "written by the code"
            lines.append(f"| `{self.index_name}.{f.name}` = {start} | {f.size} | {f.meaning} "
                         f"| {f.unit} | {source} |")  # fmt: skip
        shape = f"({self.rows}, {self.size})" if self.rows else f"({self.size},)"
        tail = f" {self.tail}" if self.tail else ""
        return f"**{self.title}**: `{self.name}`, {shape}.{tail}\n\n" + "\n".join(lines)


#: the modules that declare the package's layouts, in the order the design doc lists them
_MODULES = ("kinematics", "dynamics", "controllers", "hydraulics", "sensors", "controller",
            "faults", "core", "enhanced", "supervisor", "task")  # fmt: skip


def layouts() -> dict[str, Layout]:
    """Every declared layout, by name (importing the modules that declare them), in the
    order of :data:`_MODULES` and, within a module, of declaration: the same whatever was
    imported first."""
    import heave_gym.controller
    import heave_gym.core
    import heave_gym.enhanced
    import heave_gym.supervisor
    import heave_gym.task  # noqa: F401

    order = {f"heave_gym.{m}": i for i, m in enumerate(_MODULES)}
    ranked = sorted(enumerate(_REGISTRY.values()),
                    key=lambda item: (order.get(item[1].module, len(order)), item[0]))  # fmt: skip
    return {layout.name: layout for _, layout in ranked}


def markdown() -> str:
    """The tables of every layout, for ``docs/design.md``."""
    return "\n\n".join(layout.table() for layout in layouts().values()) + "\n"
