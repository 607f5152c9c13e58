"""Metrics on synthetic error signals whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from heave_gym.metrics import (
    compensation_ratio,
    error_metrics,
    heave_response,
    joint_margin,
    mean_ci,
)


def test_circle_has_constant_norm() -> None:
    """e = A (cos ωt, sin ωt) over whole periods: ‖e‖ = A, RMS e_x = RMS e_y = A/√2."""
    a = 3e-3
    t = np.linspace(0.0, 10.0, 100_000, endpoint=False)  # ten whole periods
    e = a * np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)], axis=1)
    m = error_metrics(e)
    assert m["rms_e"] == pytest.approx(3.0, rel=1e-12)
    assert m["p95_e"] == pytest.approx(3.0, rel=1e-12)
    assert m["max_e"] == pytest.approx(3.0, rel=1e-12)
    assert m["rms_ex"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert m["rms_ey"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)


def test_ramp_percentile_and_rms() -> None:
    """‖e‖ = s on s ∈ [0, L] uniformly: p95 = 0.95 L, max = L, RMS = L/√3."""
    n, length = 200_001, 0.01
    s = np.linspace(0.0, length, n)
    e = np.stack([0.6 * s, 0.8 * s], axis=1)
    m = error_metrics(e)
    assert m["p95_e"] == pytest.approx(9.5, rel=1e-9)
    assert m["max_e"] == pytest.approx(10.0, rel=1e-12)
    assert m["rms_e"] == pytest.approx(10.0 / math.sqrt(3), rel=1e-4)


def test_ratio_and_validation() -> None:
    assert compensation_ratio(2.0, 40.0) == pytest.approx(0.95)
    assert compensation_ratio(40.0, 40.0) == 0.0
    with pytest.raises(ValueError, match="passive RMS"):
        compensation_ratio(1.0, 0.0)
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        error_metrics(np.zeros((10, 3)))


@pytest.mark.parametrize("n", [2, 5, 20, 31, 64, 500])
def test_confidence_interval_matches_student_t(n: int) -> None:
    x = np.random.default_rng(n).normal(1.0, 0.3, n)
    mean, half = mean_ci(x)
    want = stats.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n)
    assert mean == pytest.approx(np.mean(x), rel=1e-12)
    assert half == pytest.approx(want, rel=2e-3)


def test_ci_edge_cases() -> None:
    assert math.isnan(mean_ci([1.0])[1])
    with pytest.raises(ValueError, match="no values"):
        mean_ci([])


def test_joint_margin() -> None:
    q = np.array([[0.5, 0.5, 0.5], [0.0, 0.5, 0.5], [0.5, 1.2, 0.5]])
    np.testing.assert_allclose(joint_margin(q, [0, 0, 0], [1, 1, 1]), [0.5, 0.0, -0.2])


@pytest.mark.parametrize("gain, delay, latency", [(1.0, 0.004, 0.0), (1.03, 0.0, 0.005),
                                                  (0.95, 0.012, 0.01)])  # fmt: skip
def test_heave_response_identifies_a_simulated_loop(
    gain: float, delay: float, latency: float
) -> None:
    """The loop heave_response inverts, stepped in time (Euler, delay lines) from rest:
    c' = g v(t − d), v = ĥ' + K_p (ĥ − c), ĥ(t) = h(t − L), e = c − h. The fit recovers g and
    d once the start has died out, and a pure gain g with K_p = 0 shows as the in-phase part
    (g − 1) A."""
    amplitude, omega, phase, kp, dt = 0.05, 2.0 * np.pi * 0.5, 0.3, 3.0, 1.0e-4
    t = np.arange(0.0, 30.0, dt)
    h = amplitude * np.cos(omega * (t - latency) + phase)  # ĥ
    hd = -amplitude * omega * np.sin(omega * (t - latency) + phase)
    lag = round(delay / dt)
    c, v = np.zeros_like(t), np.zeros_like(t)
    for k in range(t.size - 1):
        v[k] = hd[k] + kp * (h[k] - c[k])
        c[k + 1] = c[k] + dt * gain * (v[k - lag] if k >= lag else 0.0)
    keep = t > 10.0
    e = c - amplitude * np.cos(omega * t + phase)
    fit = heave_response(t[keep], e[keep], amplitude, omega, phase, kp, latency)
    assert fit.gain == pytest.approx(gain, abs=2e-3)
    assert fit.delay == pytest.approx(delay + dt / 2, abs=2e-4)  # Euler adds half a step
    pure = heave_response(t, (gain - 1.0) * np.cos(omega * t + phase) * amplitude, amplitude,
                          omega, phase, 0.0, 0.0)  # fmt: skip
    assert pure.in_phase == pytest.approx(1e3 * (gain - 1.0) * amplitude, abs=1e-9)
    assert pure.gain == pytest.approx(gain, abs=1e-9) and abs(pure.delay) < 1e-9
