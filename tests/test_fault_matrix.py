"""The fault matrix: its window metrics on signals with known answers, every kind's levels in
the loop (finite observations and rewards, or the documented failure), and ``heave-gym
faults`` as a user runs it (progress bar on), resumed without redoing a run."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import heave_gym
from heave_gym.batch import EnvBatch
from heave_gym.fault_matrix import LEVELS, cells
from heave_gym.faults import KINDS
from heave_gym.metrics import FAULT_METRICS, RECOVERY_FACTOR, RECOVERY_WINDOW, fault_metrics

DT = 1e-3
T = np.arange(1, 20_001) * DT  # 20 s of ticks


def errors(level_mm: np.ndarray) -> np.ndarray:
    """Errors of norm ``level_mm`` along x."""
    return np.stack([1e-3 * level_mm, np.zeros_like(level_mm)], axis=1)


def flags(on: float | None = None) -> np.ndarray:
    return np.zeros(T.size, bool) if on is None else T >= on


def test_a_fault_step_and_its_clean_recovery() -> None:
    e = np.where((T >= 10.0) & (T < 12.0), 20.0, 1.0)
    m = fault_metrics(T, errors(e), flags(), flags(11.0), 10.0, 12.0, 5.0)
    assert m["fault_rms_e"] == pytest.approx(20.0) and m["fault_max_e"] == pytest.approx(20.0)
    assert m["above_10mm"] == pytest.approx(2.0, abs=DT)
    assert m["recovery"] == 0.0 and m["recovered"] == 1.0
    assert m["joint_violation"] == 0.0 and m["pressure_violation"] == pytest.approx(9.0, abs=DT)


def test_recovery_ends_with_the_last_window_above_the_factor() -> None:
    """5 mm for 3 s after the fault, then 1 mm: a window of width W holding x s of 5 mm has
    RMS² = (25 x + (W − x))/W, above (1.5 mm)² while x > (1.5² − 1) W / 24; the last such
    window ends 3 − x + W s after the fault."""
    e = np.where(T < 10.0, 1.0, np.where(T < 12.0, 20.0, np.where(T < 15.0, 5.0, 1.0)))
    m = fault_metrics(T, errors(e), flags(), flags(), 10.0, 12.0, 5.0)
    x = (RECOVERY_FACTOR**2 - 1.0) * RECOVERY_WINDOW / 24.0
    assert m["recovery"] == pytest.approx(3.0 - x + RECOVERY_WINDOW, abs=2 * DT)
    assert m["recovered"] == 1.0


def test_no_recovery_and_a_permanent_fault() -> None:
    e = np.where(T < 10.0, 1.0, 5.0)
    m = fault_metrics(T, errors(e), flags(), flags(), 10.0, 12.0, 5.0)
    assert m["recovered"] == 0.0 and m["recovery"] == pytest.approx(8.0, abs=DT)
    m = fault_metrics(T, errors(e), flags(), flags(), 10.0, math.inf, 5.0)
    assert math.isnan(m["recovery"]) and m["fault_rms_e"] == pytest.approx(5.0)
    assert set(m) == set(FAULT_METRICS)
    with pytest.raises(ValueError, match="holds no tick"):
        fault_metrics(T, errors(e), flags(), flags(), 3.0, 4.0, 5.0)


def test_every_kind_has_two_valid_levels() -> None:
    assert set(LEVELS) == set(KINDS)
    made = cells(list(LEVELS), 20.0, 10.0)
    assert len(made) == 2 * len(KINDS)


@pytest.mark.slow(seconds=10)
def test_every_level_keeps_observations_and_rewards_finite() -> None:
    """All levels side by side in one batch, random residuals, the faults from 0.5 s: every
    step's observation and reward is finite, or its episode ends with the failure info."""
    config = heave_gym.load_config()
    specs = [c["faults.schedule"][0] for c in cells(list(LEVELS), 0.5, 1.0).values()]
    batch = EnvBatch(config, len(specs), sea_state="rough", randomize=True)
    rng = np.random.default_rng(0)
    for i, spec in enumerate(specs):
        batch.reset_env(i, rng, {"wave_seed": i, "faults": [spec]})
    for _ in range(100):  # 2 s
        obs, reward, terminated, _, info = batch.step(rng.uniform(-1, 1, (len(specs), 3)))
        ok = ~terminated
        assert np.isfinite(obs[ok]).all() and np.isfinite(reward).all()
        assert ("failure" not in info) or all(info["failure"][terminated])
        for i in np.flatnonzero(terminated):
            batch.discard(i)
            batch.reset_env(i, rng, {"wave_seed": i, "faults": [specs[i]]})


@pytest.mark.slow(seconds=25)
def test_the_faults_command_writes_its_matrix_and_resumes(tmp_path) -> None:
    out = tmp_path / "faults"
    command = [sys.executable, "-c", "from heave_gym.cli import main; raise SystemExit(main())",
               "faults", "--kinds", "mru_zero,valve_null_bias", "--seeds", "2", "--duration",
               "9", "--onset", "6", "--fault-duration", "1", "--workers", "1", "--out",
               str(out)]  # fmt: skip
    env = {**os.environ, "COLUMNS": "100"}
    first = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    assert "faults: 100%" in first.stderr  # the progress bar, on by default
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["results"]) == ["mru_zero_1s", "mru_zero_10s", "valve_null_bias_2%",
                                        "valve_null_bias_10%"]  # fmt: skip
    table = summary["results"]["mru_zero_10s"]["moderate"]
    # the MRU dropped: the paper's controller sees a still base, and the tool rides the waves
    # as with the valves closed
    rms = {c: table[c]["fault_rms_e"]["mean"]
           for c in ("classical", "supervised", "enhanced", "passive")}  # fmt: skip
    assert rms["classical"] == pytest.approx(rms["passive"], rel=0.15)
    assert rms["enhanced"] == pytest.approx(rms["passive"], rel=0.15)
    # the fault-aware option sees the zeros as a frozen MRU at once and holds the pose
    assert table["supervised"]["detected"]["mean"] == 1.0
    assert table["supervised"]["detection_delay"]["mean"] < 0.05
    assert summary["controllers"] == ["classical", "supervised", "enhanced", "passive"]
    healthy = summary["healthy"]["moderate"]
    assert healthy["supervised"]["false_alarms"]["mean"] == 0.0
    assert healthy["supervised"]["rms_e"] == healthy["classical"]["rms_e"]  # bit for bit
    assert "### Detection: supervised" in (out / "summary.md").read_text()
    assert (out / "faults.png").stat().st_size > 10_000
    runs = sorted((out / "runs").rglob("*.json"))
    assert len(runs) == 5 * 4 * 2  # the healthy cell and four fault cells
    stamps = [p.stat().st_mtime_ns for p in runs]
    again = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # resumed: nothing redone
    assert json.loads((out / "summary.json").read_text())["results"] == summary["results"]
