"""Benchmark figures: each writes a PNG atomically from synthetic data, NaNs are drawn, bad
input is refused with the offending shape named."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from heave_gym import plots
from heave_gym.evaluation import TRACE_NAMES

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
Q_MIN, Q_MAX = (1.1, 0.98, 0.0), (2.7, 2.2, 0.2)
SUPPLY = 1.0e7
NAN = math.nan


def _trace(n: int = 120, amplitude: float = 1.0, seed: int = 0) -> np.ndarray:
    """A synthetic trace (n, len(TRACE_NAMES)) in SI units: waves, small errors, mid joints."""
    rng = np.random.default_rng(seed)
    t = 0.02 * (np.arange(n) + 1)
    wave = np.sin(2 * np.pi * 0.5 * t)
    columns = {
        "t": t,
        "e_x": amplitude * 2e-3 * wave + 1e-4 * rng.standard_normal(n),
        "e_y": amplitude * 3e-3 * np.cos(2 * np.pi * 0.5 * t),
        "u1": 0.2 * wave,
        "u2": -0.1 * wave,
        "u3": 0.05 * wave,
        "q1": 1.9 + 0.03 * wave,
        "q2": 1.6 - 0.05 * wave,
        "q3": 0.1 + 0.01 * wave,
        "pA1": 4e6 + 1e6 * wave,
        "pA2": 5e6 + 1e6 * wave,
        "pA3": 4.4e6 + 5e5 * wave,
        "pB1": 5.5e6 - 1e6 * wave,
        "pB2": 4.9e6 - 1e6 * wave,
        "pB3": 5.6e6 - 5e5 * wave,
        "h": 0.05 * wave,
        "phi": 0.03 * np.cos(2 * np.pi * 0.5 * t),
    }
    return np.column_stack([columns[name] for name in TRACE_NAMES])


def _stat(values: list[float], ci: float) -> dict:
    return {"mean": float(np.mean(values)) if values else NAN, "ci": ci, "values": values}


def _assert_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 1000
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    leftovers = [p.name for p in path.parent.iterdir() if p.name.startswith(".")]
    assert leftovers == [], f"temporary files left behind: {leftovers}"


def test_base_motion_and_pressures_write_pngs(tmp_path):
    trace = _trace()
    out = plots.plot_base_motion(trace, tmp_path / "base.png")
    assert out == tmp_path / "base.png"
    _assert_png(out)
    _assert_png(plots.plot_pressures(trace, tmp_path / "pressures.png", SUPPLY))


def test_joints_draw_every_controller_given(tmp_path):
    traces = {"classical": _trace(), "no_nullspace": _trace(seed=1), "custom": _trace(seed=2)}
    _assert_png(plots.plot_joints(traces, tmp_path / "joints.png", Q_MIN, Q_MAX))


@pytest.mark.parametrize("names", [("classical", "passive"), ("passive",)])
def test_errors_with_and_without_passive(tmp_path, names):
    traces = {name: _trace(amplitude=30.0 if name == "passive" else 1.0) for name in names}
    _assert_png(plots.plot_errors(traces, tmp_path / "errors.png"))


def test_errors_accept_nan_samples(tmp_path):
    trace = _trace()
    trace[40:50, 1:] = NAN  # a diverged stretch
    _assert_png(plots.plot_errors({"classical": trace}, tmp_path / "errors.png"))


@pytest.mark.parametrize(
    "call",
    [
        lambda trace, path: plots.plot_base_motion(trace, path),
        lambda trace, path: plots.plot_pressures(trace, path, SUPPLY),
        lambda trace, path: plots.plot_joints({"classical": trace}, path, Q_MIN, Q_MAX),
        lambda trace, path: plots.plot_errors({"classical": trace}, path),
    ],
    ids=["base_motion", "pressures", "joints", "errors"],
)
def test_trace_with_wrong_columns_is_refused_naming_the_shape(tmp_path, call):
    bad = _trace(n=100)[:, :-1]
    with pytest.raises(ValueError, match=r"\(100, 16\)"):
        call(bad, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_joints_and_errors_refuse_empty_traces_and_bad_limits(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        plots.plot_errors({}, tmp_path / "e.png")
    with pytest.raises(ValueError, match="3 limits"):
        plots.plot_joints({"classical": _trace()}, tmp_path / "j.png", Q_MIN[:2], Q_MAX)


def _summary() -> dict:
    return {
        "results": {
            "moderate": {
                "classical": {"rms_e": _stat([1.4, 1.5, 1.6], 0.25), "ratio": _stat([0.95], NAN)},
                "no_nullspace": {"rms_e": _stat([1.5], NAN), "ratio": _stat([0.94], NAN)},
                "failed": {"rms_e": _stat([], NAN), "ratio": _stat([], NAN)},
                "passive": {"rms_e": _stat([33.0, 35.0, 34.0], 2.5), "ratio": _stat([], NAN)},
            },
            "calm": {"classical": {"rms_e": _stat([0.9, 1.0], 0.6)}},
        }
    }


@pytest.mark.parametrize("preset", ["moderate", "calm"])
def test_controllers_bar_chart_handles_nan_ci_and_missing_ratio(tmp_path, preset):
    _assert_png(plots.plot_controllers(_summary(), tmp_path / f"{preset}.png", preset))


def test_controllers_refuses_an_unknown_preset(tmp_path):
    with pytest.raises(ValueError, match="rough"):
        plots.plot_controllers(_summary(), tmp_path / "c.png", "rough")


def _grid() -> dict:
    hs, t1 = [1.0, 2.0, 3.0], [5.5, 7.5]
    return {
        "hs": hs,
        "t1": t1,
        "ratio": [[0.97, 0.96], [0.92, NAN], [0.85, -0.2]],
        "min_margin": [[0.4, 0.38], [0.2, NAN], [0.05, -0.1]],
        "saturation": [[0.0, 0.0], [0.07, NAN], [0.02, 0.3]],
        "rms_e": [[0.5, 0.6], [2.0, NAN], [NAN, 9.0]],
    }


def test_operability_heat_maps_with_nan_cells(tmp_path):
    _assert_png(plots.plot_operability(_grid(), tmp_path / "operability.png"))


def test_operability_all_nan_grid(tmp_path):
    grid = _grid()
    for key in ("ratio", "min_margin", "saturation", "rms_e"):
        grid[key] = [[NAN, NAN]] * 3
    _assert_png(plots.plot_operability(grid, tmp_path / "operability.png"))


def test_operability_refuses_a_grid_of_the_wrong_shape(tmp_path):
    grid = _grid()
    grid["min_margin"] = grid["min_margin"][:2]
    with pytest.raises(ValueError, match=r"min_margin.*\(3, 2\).*\(2, 2\)"):
        plots.plot_operability(grid, tmp_path / "operability.png")


def _budget() -> dict:
    row = {"rms_e": 1.3, "rms_e_ci": 0.04, "values": [1.2, 1.4]}
    return {"default": row, "exact sensors": {**row, "rms_e": 1.0},
            "stiffer oil": {**row, "rms_e": 1.8}}  # fmt: skip


def test_error_budget_bars(tmp_path):
    _assert_png(plots.plot_error_budget(_budget(), tmp_path / "budget.png", "moderate"))


def test_error_budget_needs_its_default_row(tmp_path):
    budget = _budget()
    del budget["default"]
    with pytest.raises(ValueError, match="default"):
        plots.plot_error_budget(budget, tmp_path / "budget.png", "moderate")
