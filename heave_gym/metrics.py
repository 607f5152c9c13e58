"""Evaluation metrics of the tool-point compensation error (docs/design.md "Evaluation protocol").

One implementation for the benchmark (baselines/), the agents (agents/) and the tests. The
error e(t) is the true global tool-point error X_T − X(t) (the paper's laser tracker), taken
after the ramp-in. Lengths are reported in mm.

| metric          | definition                                                        | unit |
|-----------------|-------------------------------------------------------------------|------|
| rms_e           | sqrt(mean ‖e‖²)                                                   | mm   |
| rms_ex, rms_ey  | sqrt(mean e_x²), sqrt(mean e_y²)                                  | mm   |
| p95_e, max_e    | 95th percentile (linear interpolation) and maximum of ‖e‖         | mm   |
| ratio           | compensation ratio 1 − rms_e / rms_e(passive, same waves)         | 1    |
| min_margin      | smallest distance of any joint to a limit, over the joint's range | 1    |
| saturation      | fraction of controller ticks with some |u_i| ≥ 1 before the clip  | 1    |
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

__all__ = [
    "ALARM_METRICS",
    "DETECTION_METRICS",
    "FAULT_METRICS",
    "METRICS",
    "HeaveResponse",
    "alarm_metrics",
    "compensation_ratio",
    "error_metrics",
    "fault_metrics",
    "heave_response",
    "joint_margin",
    "mean_ci",
]

METRICS = ("rms_e", "rms_ex", "rms_ey", "p95_e", "max_e", "ratio", "min_margin", "saturation")

# Two-sided 95% Student-t quantiles t_{0.975, df}, df = 1..30 (standard tables).
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip


def _t975(df: int) -> float:
    """t_{0.975, df}: the table up to 30, then the Cornish-Fisher expansion about z = 1.96."""
    if df <= len(_T975):
        return _T975[df - 1]
    z = 1.959963984540054
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t, over seeds).

    One value gives a half-width of NaN (no spread can be estimated).
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("mean_ci: no values")
    if x.size == 1:
        return float(x[0]), math.nan
    half = _t975(x.size - 1) * float(np.std(x, ddof=1)) / math.sqrt(x.size)
    return float(np.mean(x)), half


def error_metrics(e: np.ndarray) -> dict[str, float]:
    """RMS of ‖e‖, e_x, e_y, 95th percentile and maximum of ‖e‖, in mm, of errors e (n, 2) m."""
    e = np.asarray(e, dtype=np.float64)
    if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] == 0:
        raise ValueError(f"error_metrics: expected errors of shape (n, 2), got {e.shape}")
    norm = np.hypot(e[:, 0], e[:, 1])
    return {
        "rms_e": 1e3 * float(np.sqrt(np.mean(norm**2))),
        "rms_ex": 1e3 * float(np.sqrt(np.mean(e[:, 0] ** 2))),
        "rms_ey": 1e3 * float(np.sqrt(np.mean(e[:, 1] ** 2))),
        "p95_e": 1e3 * float(np.percentile(norm, 95.0)),
        "max_e": 1e3 * float(norm.max()),
    }


#: recovery: the error's RMS over windows of this length (s) back within this factor of its
#: largest healthy one (a window of a wave period or two: single wave peaks do not count)
RECOVERY_WINDOW, RECOVERY_FACTOR = 2.0, 1.5

#: metrics of a fault's window (:func:`fault_metrics`), beside :data:`METRICS`
FAULT_METRICS = ("fault_rms_e", "fault_max_e", "above_10mm", "recovery", "recovered",
                 "joint_violation", "pressure_violation")  # fmt: skip


def fault_metrics(
    t: np.ndarray,
    e: np.ndarray,
    joint_out: np.ndarray,
    pressure_out: np.ndarray,
    onset: float,
    end: float,
    healthy_from: float,
) -> dict[str, float]:
    """A fault's effect on one episode, from its per-tick errors ``e`` (n, 2) m at times
    ``t`` (n,) s and flags per tick: a joint beyond its limits (``joint_out``), a chamber
    pressure beyond the relief pressure or below the anti-cavitation floor
    (``pressure_out``). The fault acts on [onset, end) (end = inf: permanent):

    - fault_rms_e, fault_max_e: RMS and maximum of ‖e‖ over [onset, end), mm;
    - above_10mm: time from the onset on with ‖e‖ above 10 mm, s;
    - recovery: time after the end until the error's RMS over every later window of
      :data:`RECOVERY_WINDOW` stays within :data:`RECOVERY_FACTOR` times the largest such RMS
      of the healthy interval [healthy_from, onset) (the run's own healthy envelope: the
      waves' groups vary it), s; the time left when the last window is still above (then
      recovered = 0, else 1); NaN for a permanent fault;
    - joint_violation, pressure_violation: time from the onset on with the flag set, s.
    """
    t = np.asarray(t, dtype=np.float64)
    norm = np.hypot(e[:, 0], e[:, 1]).astype(np.float64)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    healthy = norm[(t >= healthy_from) & (t < onset)]
    window = (t >= onset) & (t < end)
    after = t >= onset
    if not healthy.size or not window.any():
        raise ValueError(f"fault_metrics: the fault window [{onset}, {end}) s or the healthy "
                         f"interval [{healthy_from}, {onset}) s holds no tick")  # fmt: skip
    out = {
        "fault_rms_e": 1e3 * float(np.sqrt(np.mean(norm[window] ** 2))),
        "fault_max_e": 1e3 * float(norm[window].max()),
        "above_10mm": dt * float(np.count_nonzero(norm[after] > 0.01)),
        "joint_violation": dt * float(np.count_nonzero(joint_out[after])),
        "pressure_violation": dt * float(np.count_nonzero(pressure_out[after])),
    }
    if not math.isfinite(end):
        out["recovery"], out["recovered"] = math.nan, math.nan
        return out
    width = max(1, round(RECOVERY_WINDOW / dt)) if dt > 0 else 1
    first = int(np.searchsorted(t, end))  # the first tick after the fault
    if norm.size - first < width:
        out["recovery"], out["recovered"] = float(t[-1] - end), 0.0
        return out
    rms = _window_rms(norm[first:], width)  # window j: ticks j .. j + width - 1
    bad = np.flatnonzero(rms > RECOVERY_FACTOR * _window_rms(healthy, width).max())
    if bad.size == 0:
        out["recovery"], out["recovered"] = 0.0, 1.0
    else:  # recovered at the end of the last window still above
        last = bad[-1] == rms.size - 1
        out["recovery"] = float(t[first + bad[-1] + width - 1] - end)  # t: the ticks' ends
        out["recovered"] = 0.0 if last else 1.0
    return out


#: metrics of a fault-detecting controller's alarms (:func:`alarm_metrics`); the detection
#: metrics with a fault
ALARM_METRICS = ("alarms", "false_alarms")
DETECTION_METRICS = ("detected", "detection_delay")


def alarm_metrics(
    times: Sequence[float], onset: float | None, end: float | None, duration: float
) -> dict[str, float]:
    """The alarms of one episode, raised at ``times`` (s), against its fault window
    [onset, end) (None: a healthy episode; end = inf: permanent) in an episode of
    ``duration`` s:

    - alarms: how many were raised;
    - false_alarms: how many were raised before the onset (all of them without a fault);
    - detected: 1 if one was raised inside the window, else 0 (with a fault);
    - detection_delay: from the onset to the first alarm inside the window, s; the window's
      length (to the episode's end at most) when none was (with a fault).
    """
    t = np.asarray(times, dtype=np.float64)
    out = {"alarms": float(t.size)}
    if onset is None:
        out["false_alarms"] = float(t.size)
        return out
    close = min(float(end), duration) if end is not None else duration
    inside = t[(t >= onset) & (t < close)]
    out["false_alarms"] = float(np.count_nonzero(t < onset))
    out["detected"] = float(inside.size > 0)
    out["detection_delay"] = float(inside.min() - onset) if inside.size else close - onset
    return out


def _window_rms(norm: np.ndarray, width: int) -> np.ndarray:
    """RMS of ``norm`` over every window of ``width`` samples (all of it when shorter)."""
    width = min(width, norm.size)
    sums = np.cumsum(np.concatenate([[0.0], norm**2]))
    return np.sqrt((sums[width:] - sums[:-width]) / width)


def compensation_ratio(rms_e: float, rms_passive: float) -> float:
    """1 − RMS‖e‖ / RMS‖e_passive‖: 1 is perfect, 0 no better than valves closed."""
    if not rms_passive > 0.0:
        raise ValueError(f"compensation_ratio: passive RMS must be positive, got {rms_passive}")
    return 1.0 - rms_e / rms_passive


def joint_margin(q: np.ndarray, q_min: Sequence[float], q_max: Sequence[float]) -> np.ndarray:
    """Per sample, the smallest distance of any joint to its limits over the joint's range
    (1/2 at the centre, 0 at a limit, negative beyond); q (n, 3) → (n,)."""
    lo, hi = np.asarray(q_min), np.asarray(q_max)
    q = np.asarray(q, dtype=np.float64)
    return np.min(np.minimum(q - lo, hi - q) / (hi - lo), axis=-1)


class HeaveResponse(NamedTuple):
    """The vertical error's response to a sinusoidal heave h = A cos(ωt + φ), and the actuator
    chain it implies.

    ``in_phase`` and ``quadrature`` (mm) are a and b of the least-squares fit
    e_y ≈ c + a cos(ωt + φ)
    + b sin(ωt + φ); ``lead`` (s) is −b / (Aω), the τ of e_y ≈ τ ḣ (positive: the tool runs
    ahead of the base motion); ``residual`` (mm) the RMS of what the fit leaves. ``gain`` and
    ``delay`` (s) identify the loop of the task-space controller on one axis: the arm's
    compensation c follows the command v = dĥ/dt + K_p (ĥ − c) on the base heave ĥ(t) = h(t − L)
    that the motion reference unit reports L late, through an actuator of gain g and delay d,
    ċ(t) = g v(t − d). Then e_y = c − h and, with z = g e^{−jωd} and R = 1 + E/H,
    R (jω + K_p z) = z e^{−jωL} (jω + K_p), which gives z, g = |z| and d = −arg(z) / ω from
    the fitted ratio E/H = (a − jb) / A. g > 1 is an over-driving actuator (the source of a
    lead); d is its delay (negative: the actuator runs ahead of its command)."""

    in_phase: float
    quadrature: float
    lead: float
    residual: float
    gain: float
    delay: float


def heave_response(
    t: np.ndarray,
    e_y: np.ndarray,
    amplitude: float,
    omega: float,
    phase: float,
    kp: float,
    latency: float,
) -> HeaveResponse:
    """:class:`HeaveResponse` of the error e_y (m) at times t (s), best over whole periods of the
    heave of ``amplitude`` (m), ``omega`` (rad/s) and ``phase`` (rad), for the task-space gain
    ``kp`` (1/s) and the motion reference unit's ``latency`` (s)."""
    t, e_y = np.asarray(t, dtype=np.float64), np.asarray(e_y, dtype=np.float64)
    if t.shape != e_y.shape or t.ndim != 1 or t.size < 3:
        raise ValueError(f"heave_response: t and e_y must be equal 1-D arrays, got {t.shape}, "
                         f"{e_y.shape}")  # fmt: skip
    arg = omega * t + phase
    basis = np.stack([np.ones_like(t), np.cos(arg), np.sin(arg)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, e_y, rcond=None)
    a, b = float(coef[1]), float(coef[2])
    s = 1j * omega
    ratio = 1.0 + (a - 1j * b) / amplitude  # R = C / H
    z = ratio * s / (np.exp(-s * latency) * (s + kp) - ratio * kp)
    return HeaveResponse(
        in_phase=1e3 * a, quadrature=1e3 * b, lead=-b / (amplitude * omega),
        residual=1e3 * float(np.sqrt(np.mean((e_y - basis @ coef) ** 2))),
        gain=float(abs(z)), delay=-float(np.angle(z)) / omega,
    )  # fmt: skip
