"""The declared packed rows: offsets, honest sources, parameter-file coverage, current docs."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import heave_gym
from heave_gym.config import ConfigError, load_config
from heave_gym.layout import READ_IN_PYTHON, Layout, field, layouts, markdown

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(heave_gym.__file__).resolve().parent
CONFIG = load_config()
LAYOUTS = layouts()


def _leaves() -> dict[str, object]:
    return CONFIG.flat()


def _python_owner(key: str) -> str | None:
    """The module :data:`READ_IN_PYTHON` names for ``key`` (its longest matching prefix)."""
    owners = [(p, m) for p, m in READ_IN_PYTHON.items() if key == p or key.startswith(p + ".")]
    return max(owners, key=lambda pm: len(pm[0]))[1] if owners else None


def test_offsets_are_contiguous_and_the_size_is_their_sum() -> None:
    for layout in LAYOUTS.values():
        sizes = [f.size for f in layout.fields]
        assert list(layout.index) == [sum(sizes[:i]) for i in range(len(sizes))], layout.name
        assert layout.size == sum(sizes) == len(layout.labels())
        assert len(set(layout.labels())) == layout.size, f"{layout.name}: repeated labels"


def test_a_bad_declaration_is_refused() -> None:
    with pytest.raises(ValueError, match="duplicate"):
        Layout("t1", "T1", "t", [field("A", "m", "a"), field("A", "m", "b")])
    with pytest.raises(ValueError, match="several keys"):
        field("A", "m", "a", "sim.dt_ctrl", "sim.dt_agent")
    with pytest.raises(ValueError, match="labels"):
        field("A", "m", "a", size=2, label=("x",))


def test_every_declared_key_is_a_leaf_of_the_parameter_file() -> None:
    leaves = _leaves()
    for layout in LAYOUTS.values():
        for key in layout.keys():
            assert key in leaves, f"{layout.name}: {key} is not in the parameter file"


def test_every_leaf_reaches_a_field_or_is_read_in_the_python_module_named() -> None:
    in_rows = set().union(*(layout.keys() for layout in LAYOUTS.values()))
    for key in _leaves():
        owner = _python_owner(key)
        if key in in_rows:
            continue
        assert owner is not None, f"{key} reaches no packed row and no module reads it"
        files = (
            [PACKAGE / f"{owner}.py"]
            if (PACKAGE / f"{owner}.py").exists()
            else sorted((PACKAGE / owner).glob("*.py"))
        )
        source = "".join(f.read_text(encoding="utf-8") for f in files)
        name = key.rsplit(".", 1)[-1]
        assert name in source, f"{key}: {owner}.py never names {name!r}"
    for prefix in READ_IN_PYTHON:
        assert any(k == prefix or k.startswith(prefix + ".") for k in _leaves()), prefix


def _perturbed(value: object) -> list[object]:
    """Other values of a leaf: flipped, one more or less, or scaled (some may be refused)."""
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value - 1]
    if isinstance(value, float):
        return [value * f if value else f - 1.0 for f in (1.01, 0.99, 2.0, 0.5)]
    if isinstance(value, tuple):
        columns = [_perturbed(x) for x in value]  # the entries' alternatives, all of one kind
        return [tuple(c[j] for c in columns) for j in range(min(map(len, columns)))]
    return []


def _changed(layout: Layout, before: np.ndarray, after: np.ndarray) -> set[str]:
    row_a, row_b = np.atleast_2d(before), np.atleast_2d(after)
    names = set()
    for f, start in zip(layout.fields, layout.index, strict=True):
        if not np.array_equal(row_a[:, start : start + f.size], row_b[:, start : start + f.size]):
            names.add(f.name)
    return names


@pytest.mark.parametrize("name", [n for n, layout in LAYOUTS.items() if layout.keys()])
def test_each_field_changes_exactly_when_a_leaf_it_names_changes(name: str) -> None:
    """Perturb each leaf the row reads, from the defaults and with the row's switches flipped:
    the fields that change are those that name it, and each of those changes (the declared
    sources are honest)."""
    layout = LAYOUTS[name]
    switches = {k: not CONFIG[k] for k in layout.keys()
                if isinstance(CONFIG[k], bool)}  # fmt: skip
    for key in sorted(layout.keys()):
        naming = {f.name for f in layout.fields if key in f.keys}
        seen: set[str] = set()
        for start in ({}, {k: v for k, v in switches.items() if k != key}):
            config = CONFIG.replace(start)
            base = layout.pack(config)
            for value in _perturbed(config[key]):
                try:
                    packed = layout.pack(CONFIG.replace({**start, key: value}))
                except ConfigError:  # out of its bounds, the rates no longer divide, a rod
                    continue  # thicker than its bore: refused
                changed = _changed(layout, base, packed)
                assert changed <= naming, f"{name}: {key} changed {sorted(changed - naming)}"
                seen |= changed
        assert seen == naming, f"{name}: {key} never changed {sorted(naming - seen)}"


def test_packing_follows_the_declaration() -> None:
    """The packed rows the env uses are the declared values: a few spelled out by hand."""
    from heave_gym.controller import CP, pack_controller
    from heave_gym.hydraulics import HYD, pack_hydraulics
    from heave_gym.kinematics import MECH, pack_mechanics

    mech = pack_mechanics(CONFIG)
    assert mech[MECH.CYL1_COS] == math.cos(CONFIG.manipulator.cyl1_bracket)
    assert tuple(mech[MECH.QD_MAX : MECH.QD_MAX + 3]) == CONFIG.manipulator.qd_max
    hyd = pack_hydraulics(CONFIG, CONFIG.manipulator.cyl_stroke)
    bore = np.asarray(CONFIG.hydraulics.cylinder.bore_diameter)
    np.testing.assert_array_equal(hyd[:, HYD.AREA_A], 0.25 * math.pi * bore**2)
    assert np.all(hyd[:, HYD.BETA] == CONFIG.hydraulics.bulk_modulus)
    cp = pack_controller(CONFIG)
    assert cp[CP.KP] == CONFIG.controller.kp and cp[CP.TASK_ON] == 1.0


def test_the_design_doc_tables_are_generated_from_the_layouts() -> None:
    script = ROOT / "scripts" / "layout_tables.py"
    spec = importlib.util.spec_from_file_location("layout_tables", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    doc = (ROOT / "docs/design.md").read_text(encoding="utf-8")
    assert module.replace_tables(doc, markdown()) == doc, (
        "docs/design.md is stale: run python scripts/layout_tables.py --out docs/design.md"
    )
