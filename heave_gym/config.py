"""The parameter file: one YAML file, every value in SI units with its unit and source.

The default file is ``heave_gym/params.yaml``. Each leaf is a mapping::

    L1: {value: 0.93, unit: m, source: "paper, Table (link length)", gt: 0.0}

with ``value``, ``unit`` and ``source`` required, and optional bounds ``min``/``max``
(inclusive), ``gt``/``lt`` (exclusive) and ``choices`` (for strings). A leaf with
``entries: <what>`` holds a list of any length of mappings (``faults.schedule``), each checked
by the module that reads it. ``plausible`` says how well the value is known (the
uncertainty study, :mod:`heave_gym.sensitivity`): ``{range: [low, high], why: ...}`` for a
number, ``{scale: [low, high], why: ...}`` a factor on every entry of the value, or
``{fixed: why}`` for a value that is not uncertain (a choice, a numerical setting); a range
contains the value and respects the leaf's bounds. The default file is
also the schema: a user file or an override may only name keys it has, and each value must
have the default's type (a float field takes ints; a list keeps its length) and respect its
bounds. Anything else raises :class:`ConfigError` naming the key path.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterator, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "PLANT_SECTIONS",
    "Config",
    "ConfigError",
    "check_rates",
    "default_config_path",
    "load_config",
    "steps_per",
]

_LEAF_KEYS = {"value", "unit", "source", "min", "max", "gt", "lt", "choices", "entries",
              "plausible"}
_BOUND_KEYS = ("min", "max", "gt", "lt")
#: the sections that describe the plant (what a plausible range may be given for)
PLANT_SECTIONS = ("manipulator", "hydraulics", "sensors")


class ConfigError(ValueError):
    """A parameter file or override is malformed; the message names the key path."""


class UnexpectedArgument(ConfigError, TypeError):
    """A keyword argument a constructor does not take: a ``TypeError``, as Python raises for
    one (what libraries that probe a constructor's arguments catch), and a
    :class:`ConfigError`."""


def check_arguments(owner: str, arguments: Sequence[str], overrides: Mapping[str, Any]) -> None:
    """Refuse a keyword argument of ``owner`` (a constructor taking ``arguments`` and
    parameter overrides ``section__leaf=value``) that is neither: an
    :class:`UnexpectedArgument` naming it, the nearest argument or parameter, the arguments
    and the parameter file's sections."""
    if not overrides:
        return
    tree = _defaults()[1]
    for name in overrides:
        if name.replace("__", ".").split(".")[0] in tree:
            continue
        leaves = [key.replace(".", "__") for key in _leaf_keys(tree)]
        near = difflib.get_close_matches(name, [*arguments, *leaves], n=1, cutoff=0.6)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise UnexpectedArgument(
            f"{owner}() got an unexpected keyword argument {name!r}{hint} It takes "
            f"{', '.join(arguments)}, and parameter overrides section__leaf=value (sections: "
            f"{', '.join(tree)})"
        )


def _leaf_keys(tree: dict, prefix: str = "") -> list[str]:
    """The dotted keys of the leaves of a nested values tree."""
    keys = []
    for key, value in tree.items():
        dotted = f"{prefix}{key}"
        keys += _leaf_keys(value, f"{dotted}.") if isinstance(value, dict) else [dotted]
    return keys


def default_config_path() -> Path:
    """Path of the packaged default parameter file."""
    return Path(str(resources.files("heave_gym").joinpath("params.yaml")))


def _is_leaf(node: Any) -> bool:
    return isinstance(node, Mapping) and "value" in node


def _type_name(value: Any) -> str:
    return type(value).__name__


def _coerce(path: str, value: Any, default: Any) -> Any:
    """Return ``value`` converted to the type of ``default`` or raise ConfigError."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true/false, got {_type_name(value)} {value!r}")
        return value
    if isinstance(default, float | int):
        return _coerce_number(path, value, want_int=isinstance(default, int))
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {_type_name(value)} {value!r}")
        return value
    if isinstance(default, list | tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path}: expected a list of {len(default)}, got {value!r}")
        if len(value) != len(default):
            raise ConfigError(f"{path}: expected a list of {len(default)} values, got {len(value)}")
        return tuple(
            _coerce(f"{path}[{i}]", v, d)
            for i, (v, d) in enumerate(zip(value, default, strict=True))
        )
    raise ConfigError(f"{path}: unsupported default type {_type_name(default)}")


def _coerce_number(path: str, value: Any, want_int: bool) -> float | int:
    if isinstance(value, str):  # YAML 1.1 reads 4.0e8 and 1e-4 as strings: take what float() does
        try:
            value = float(value)
        except ValueError:
            raise ConfigError(f"{path}: expected a number, got str {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{path}: expected a number, got {_type_name(value)} {value!r}")
    if want_int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        return int(value)
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        digits = len(str(abs(value)))
        raise ConfigError(f"{path}: a {digits}-digit integer, too large for a float") from None
    if not math.isfinite(number):
        raise ConfigError(f"{path}: value must be finite, got {value!r}")
    return number


def _coerce_entries(path: str, value: Any) -> tuple[dict, ...]:
    """A list of any length of mappings (copied), or ConfigError."""
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{path}: expected a list of mappings, got {_type_name(value)}")
    for i, entry in enumerate(value):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{path}[{i}]: expected a mapping, got {_type_name(entry)}")
    return tuple(dict(entry) for entry in value)


def _check_bounds(path: str, value: Any, spec: Mapping[str, Any]) -> None:
    if isinstance(value, tuple):
        for i, v in enumerate(value):
            _check_bounds(f"{path}[{i}]", v, spec)
        return
    if "choices" in spec and value not in spec["choices"]:
        raise ConfigError(f"{path}: {value!r} is not one of {list(spec['choices'])}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return
    tests = {
        "min": (lambda v, b: v >= b, ">="),
        "max": (lambda v, b: v <= b, "<="),
        "gt": (lambda v, b: v > b, ">"),
        "lt": (lambda v, b: v < b, "<"),
    }
    for key in _BOUND_KEYS:
        if key in spec:
            ok, symbol = tests[key]
            if not ok(value, spec[key]):
                raise ConfigError(f"{path}: {value!r} out of range (must be {symbol} {spec[key]})")


def _check_plausible(path: str, spec: Any, leaf: Mapping[str, Any], value: Any) -> None:
    """ConfigError unless ``spec`` is a valid ``plausible`` entry of the leaf at ``path``:
    ``{fixed: why}``, or ``{range: [low, high], why}`` (a number's range) or ``{scale: [low,
    high], why}`` (a factor on every entry) that contains ``value`` and keeps to the leaf's
    bounds at both ends."""
    where = f"{path}.plausible"
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {_type_name(spec)}")
    kinds = [k for k in ("fixed", "range", "scale") if k in spec]
    allowed = {"fixed"} if kinds == ["fixed"] else {kinds[0], "why"} if kinds else set()
    if len(kinds) != 1 or set(spec) != allowed:
        raise ConfigError(f"{where}: expected {{fixed: why}}, {{range: [low, high], why: ...}} "
                          f"or {{scale: [low, high], why: ...}}, got keys {sorted(spec)}")
    why = spec.get("fixed", spec.get("why"))
    if not isinstance(why, str) or not why.strip():
        raise ConfigError(f"{where}: the reason must be a non-empty string, got {why!r}")
    if kinds == ["fixed"]:
        return
    kind = kinds[0]
    if path.partition(".")[0] not in PLANT_SECTIONS:
        raise ConfigError(f"{where}: a range is for the plant's parameters "
                          f"({', '.join(PLANT_SECTIONS)}); here only {{fixed: why}}")  # fmt: skip
    _check_range(path, leaf, value, kind, _pair(f"{where}.{kind}", spec[kind]))


def _pair(where: str, pair: Any) -> tuple[float, float]:
    """``pair`` as finite (low, high) with low <= high, or ConfigError naming ``where``."""
    if not (isinstance(pair, list | tuple) and len(pair) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair)):
        raise ConfigError(f"{where}: expected [low, high], got {pair!r}")  # fmt: skip
    low, high = (float(v) for v in pair)
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ConfigError(f"{where}: expected finite low <= high, got {list(pair)}")
    return low, high


def _check_range(
    path: str, leaf: Mapping[str, Any], value: Any, kind: str, pair: tuple[float, float]
) -> None:
    """The range ``pair`` of ``kind`` (range or scale) contains ``value``, and its ends keep
    to the leaf's bounds."""
    where, (low, high) = f"{path}.plausible", pair
    values = value if isinstance(value, tuple) else (value,)
    if isinstance(value, bool) or not all(isinstance(v, int | float) for v in values):
        raise ConfigError(f"{where}: a range needs a number or a list of numbers")
    if kind == "range":
        if isinstance(value, tuple):
            raise ConfigError(f"{where}.range: a list's range is a scale (a factor on each entry)")
        ends = [(low,), (high,)]
        inside = low <= value <= high
    else:
        ends = [tuple(v * low for v in values), tuple(v * high for v in values)]
        inside = low <= 1.0 <= high and low >= 0.0
    if not inside:
        raise ConfigError(f"{where}.{kind}: {list(pair)} does not contain the value {value!r}"
                          + (" (a scale contains 1 and is >= 0)" if kind == "scale" else ""))
    for end in ends:
        _check_bounds(where, end if isinstance(value, tuple) else end[0], leaf)


def _parse_schema(node: Any, path: str, meta: dict[str, dict], values: dict) -> None:
    """Walk the default file, filling ``meta`` (path -> leaf spec) and nested ``values``."""
    if not isinstance(node, Mapping):
        raise ConfigError(f"{path or '<root>'}: expected a mapping of sections")
    for key, child in node.items():
        sub = f"{path}.{key}" if path else str(key)
        if _is_leaf(child):
            extra = set(child) - _LEAF_KEYS
            missing = {"unit", "source"} - set(child)
            if extra or missing:
                raise ConfigError(
                    f"{sub}: leaf keys {sorted(extra)} unknown, {sorted(missing)} missing"
                )
            value = child["value"]
            if "entries" in child:
                meta[sub] = dict(child, value=_coerce_entries(sub, value))
                values[key] = meta[sub]["value"]
                continue
            if isinstance(value, list):
                value = tuple(value)
            meta[sub] = dict(child, value=value)
            _check_bounds(sub, _coerce(sub, value, value), child)
            values[key] = _coerce(sub, value, value)
            if "plausible" in child:
                _check_plausible(sub, child["plausible"], child, values[key])
        else:
            values[key] = {}
            _parse_schema(child, sub, meta, values[key])


def _apply(node: Any, path: str, meta: dict[str, dict], values: dict) -> None:
    """Merge a user tree (plain values or leaf mappings, dotted keys allowed) into ``values``."""
    if not isinstance(node, Mapping):
        raise ConfigError(f"{path or '<root>'}: expected a mapping, got {_type_name(node)}")
    for raw_key, child in node.items():
        if not isinstance(raw_key, str):
            raise ConfigError(f"{path or '<root>'}: key {raw_key!r} is not a string")
        head, _, rest = raw_key.partition(".")
        if rest:
            child, raw_key = {rest: child}, head
        sub = f"{path}.{raw_key}" if path else raw_key
        if raw_key not in values:
            known = ", ".join(sorted(values))
            raise ConfigError(f"{sub}: unknown key (known here: {known})")
        if sub in meta:
            given = child["value"] if _is_leaf(child) else child
            if _is_leaf(child) and set(child) - _LEAF_KEYS:
                raise ConfigError(f"{sub}: unknown leaf keys {sorted(set(child) - _LEAF_KEYS)}")
            if "entries" in meta[sub]:
                values[raw_key] = _coerce_entries(sub, given)
                continue
            value = _coerce(sub, given, meta[sub]["value"])
            _check_bounds(sub, value, meta[sub])
            values[raw_key] = value
            if _is_leaf(child) and "plausible" in child:  # the user's own range for the leaf
                _check_plausible(sub, child["plausible"], meta[sub], value)
                meta[sub] = dict(meta[sub], plausible=child["plausible"])
        else:
            _apply(child, sub, meta, values[raw_key])


class _UniqueKeys:
    """A YAML safe loader's mapping constructor that refuses a key given twice in one mapping
    (PyYAML keeps the last one silently: a section written twice would lose the first)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)  # type: ignore[attr-defined]
            try:
                hash(key)
            except TypeError:
                line = key_node.start_mark.line + 1
                raise ConfigError(f"line {line}: a key must be a plain value, not a "
                                  f"{key_node.id}") from None  # fmt: skip
            if key in seen:
                line = key_node.start_mark.line + 1
                raise ConfigError(f"line {line}: key {key!r} given twice in one mapping")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)  # type: ignore[misc]


class _UniqueKeyLoader(_UniqueKeys, yaml.SafeLoader):
    """PyYAML's pure-Python safe loader, unique keys: its messages name what it found."""


#: libyaml's parser where PyYAML has it (about 9 times faster on the parameter file); a file
#: it refuses is parsed again by :class:`_UniqueKeyLoader` for the message, so that the
#: message does not depend on whether libyaml is there
_FastLoader = type("_FastLoader", (_UniqueKeys, getattr(yaml, "CSafeLoader", yaml.SafeLoader)),
                   {})  # fmt: skip


def parse_yaml(text: str, where: str) -> Any:
    """``text`` as YAML (safe, unique keys), or ConfigError naming ``where``."""
    try:
        return yaml.load(text, Loader=_FastLoader)
    except (ConfigError, yaml.YAMLError, RecursionError):
        pass
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        why = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ConfigError(f"{where}: not valid YAML ({at}{why})") from None
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply to be a parameter file") from None


def read_text(path: Path, what: str) -> str:
    """A UTF-8 text file's contents, or ConfigError naming the file and what it is for."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None


def _read_yaml(path: Path) -> Any:
    return parse_yaml(read_text(path, "the parameter file"), str(path))


class Config(Mapping[str, Any]):
    """Immutable view of a validated parameter tree.

    ``cfg["waves.hs"]`` and ``cfg.waves.hs`` both give a value; a section gives a ``Config``.
    ``cfg.unit("waves.hs")`` and ``cfg.source("waves.hs")`` give the leaf's metadata.
    """

    __slots__ = ("_meta", "_prefix", "_values")

    def __init__(self, values: dict, meta: dict[str, dict], prefix: str = "") -> None:
        self._values = values
        self._meta = meta
        self._prefix = prefix

    def _wrap(self, key: str, node: Any) -> Any:
        if isinstance(node, dict):
            return Config(node, self._meta, f"{self._prefix}{key}.")
        return node

    def __getitem__(self, key: str) -> Any:
        node: Any = self._values
        walked = ""
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise KeyError(f"{self._prefix}{walked}{part}")
            node = node[part]
            walked += part + "."
        return self._wrap(key, node)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):  # not a parameter: copy and pickle probe for these
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(str(exc)) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"Config({self.to_dict()!r})"

    def bound(self, key: str, name: str) -> float | None:
        """The leaf ``key``'s bound ``name`` (min, max, gt or lt), None where it has none."""
        return self._meta[self._prefix + key].get(name)

    def plausible(self, key: str) -> Mapping[str, Any] | None:
        """The leaf ``key``'s ``plausible`` entry (``{range|scale: [low, high], why}`` or
        ``{fixed: why}``), None where the file gives none."""
        return self._meta[self._prefix + key].get("plausible")

    def unit(self, key: str) -> str:
        """Unit string of the leaf ``key`` (relative to this section)."""
        return str(self._meta[self._prefix + key]["unit"])

    def source(self, key: str) -> str:
        """Source of the leaf ``key``: the paper's table or "assumed: <reason>"."""
        return str(self._meta[self._prefix + key]["source"])

    def to_dict(self) -> dict:
        """Plain nested dict of values (tuples as lists), e.g. to save with results."""

        def plain(node: Any) -> Any:
            if isinstance(node, dict):
                return {k: plain(v) for k, v in node.items()}
            return list(node) if isinstance(node, tuple) else node

        return plain(self._values)

    def flat(self) -> dict[str, Any]:
        """Mapping of full dotted key path to value for every leaf under this section."""
        out: dict[str, Any] = {}

        def walk(node: dict, path: str) -> None:
            for k, v in node.items():
                if isinstance(v, dict):
                    walk(v, f"{path}{k}.")
                else:
                    out[path + k] = v

        walk(self._values, self._prefix)
        return out

    def replace(self, overrides: Mapping[str, Any]) -> Config:
        """A new Config with ``overrides`` applied (only for a root Config)."""
        if self._prefix:
            raise ConfigError(f"{self._prefix[:-1]}: overrides apply to the root Config")
        values, meta = _deep_copy(self._values), dict(self._meta)  # a leaf's range may change
        _apply(overrides, "", meta, values)
        return Config(values, meta)


def _deep_copy(node: dict) -> dict:
    return {k: _deep_copy(v) if isinstance(v, dict) else v for k, v in node.items()}


#: the default parameter file's text → its leaves' specs and values (parsed once per text)
_parsed: dict[str, tuple[dict[str, dict], dict]] = {}


def _defaults() -> tuple[dict[str, dict], dict]:
    """The default parameter file's leaf specs and nested values, copies of what its text
    parses to (read on every call: an edited file is parsed again)."""
    path = default_config_path()
    text = read_text(path, "the parameter file")
    if text not in _parsed:
        meta: dict[str, dict] = {}
        values: dict = {}
        _parse_schema(parse_yaml(text, str(path)), "", meta, values)
        _parsed.clear()
        _parsed[text] = meta, values
    meta, values = _parsed[text]
    return dict(meta), _deep_copy(values)  # a leaf's spec is replaced, never changed in place


def load_config(
    path: str | Path | None = None, overrides: Mapping[str, Any] | None = None
) -> Config:
    """Load the default parameters, then a user file at ``path``, then ``overrides``.

    A user file may be complete or partial and may give leaves as plain values or as
    ``{value: ..., unit: ..., source: ...}`` mappings. ``overrides`` is a nested dict or
    uses dotted keys (``{"waves.hs": 0.1}``).
    """
    meta, values = _defaults()
    if path is not None:
        user = _read_yaml(Path(path))
        if user is not None:
            try:
                _apply(user, "", meta, values)
            except ConfigError as exc:
                raise ConfigError(f"{path}: {exc}") from None
    if overrides is not None:
        _apply(overrides, "", meta, values)
    config = Config(values, meta)
    check_rates(config)
    return config


def steps_per(outer: float, inner: float, outer_key: str, inner_key: str) -> int:
    """Integer ratio ``outer / inner`` of two periods, or ConfigError quoting both."""
    ratio = outer / inner
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(
            f"{outer_key} = {outer!r} s must be an integer multiple of {inner_key} = {inner!r} s"
        )
    return n


def check_rates(config: Config) -> None:
    """The controller period is a multiple of the physics step, the agent period of the
    controller period (dm_control's explicit rates), and the smallest adaptive step no longer
    than the largest."""
    sim = config.sim
    steps_per(sim.dt_ctrl, sim.dt_phys, "sim.dt_ctrl", "sim.dt_phys")
    steps_per(sim.dt_agent, sim.dt_ctrl, "sim.dt_agent", "sim.dt_ctrl")
    if sim.dt_min > sim.dt_phys:
        raise ConfigError(f"sim.dt_min = {sim.dt_min!r} s must not exceed sim.dt_phys = "
                          f"{sim.dt_phys!r} s (the adaptive steps lie between them)")  # fmt: skip
