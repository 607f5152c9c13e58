"""Recorded base motion: a CSV of t, h, φ interpolated by a natural C2 cubic spline."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from heave_gym.config import ConfigError, read_text
from heave_gym.waves.kernels import FloatArray, window_rows
from heave_gym.waves.stream import TableStream


def _natural_spline_m(x: FloatArray, y: FloatArray) -> FloatArray:
    """Second derivatives M of the natural cubic spline through (x, y) (Thomas algorithm)."""
    h = np.diff(x)
    n = x.size
    rhs = 6.0 * np.diff(np.diff(y) / h)
    diag = 2.0 * (h[:-1] + h[1:])
    for i in range(1, n - 2):  # forward elimination
        f = h[i] / diag[i - 1]
        diag[i] -= f * h[i]
        rhs[i] -= f * rhs[i - 1]
    m = np.zeros(n)
    for i in range(n - 3, -1, -1):  # back substitution
        m[i + 1] = (rhs[i] - h[i + 1] * m[i + 2]) / diag[i]
    return m


def _spline_eval(x: FloatArray, y: FloatArray, m: FloatArray, t: FloatArray) -> FloatArray:
    """Value, first and second derivative of the cubic spline (x, y, M) at t, shape (3, t.size)."""
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, x.size - 2)
    h = x[i + 1] - x[i]
    a = (x[i + 1] - t) / h
    b = 1.0 - a
    value = a * y[i] + b * y[i + 1] + ((a**3 - a) * m[i] + (b**3 - b) * m[i + 1]) * h * h / 6.0
    slope = (y[i + 1] - y[i]) / h + (
        (1.0 - 3.0 * a * a) * m[i] + (3.0 * b * b - 1.0) * m[i + 1]
    ) * (h / 6.0)
    return np.stack([value, slope, a * m[i] + b * m[i + 1]])


_CSV_PITCH_UNITS = {"phi": 1.0, "phi_deg": math.pi / 180.0}
_CSV_MIN_ROWS = 4


def _read_csv(path: Path) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Columns t [s], h [m], φ (header ``t,h,phi`` in rad or ``t,h,phi_deg`` in deg)."""
    lines = read_text(path, "the base-motion CSV").splitlines()
    rows = [(n, s.strip()) for n, s in enumerate(lines, 1) if s.strip() and s[0] != "#"]
    header = [c.strip().lower() for c in rows[0][1].split(",")] if rows else []
    if len(header) != 3 or header[:2] != ["t", "h"] or header[2] not in _CSV_PITCH_UNITS:
        raise ConfigError(f"{path}: first row must be the header 't,h,phi' or 't,h,phi_deg'")
    data = np.array([_parse_row(path, n, s) for n, s in rows[1:]]).reshape(-1, 3)
    if data.shape[0] < _CSV_MIN_ROWS:
        raise ConfigError(f"{path}: {data.shape[0]} data rows, need at least {_CSV_MIN_ROWS}")
    bad = np.flatnonzero(np.diff(data[:, 0]) <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1  # the first data row whose time does not increase
        now, before = float(data[i, 0]), float(data[i - 1, 0])
        raise ConfigError(
            f"{path}, line {rows[i + 1][0]}: time {now!r} does not increase (previous {before!r})"
        )
    return data[:, 0] - data[0, 0], data[:, 1], data[:, 2] * _CSV_PITCH_UNITS[header[2]]


def _parse_row(path: Path, line: int, text: str) -> list[float]:
    fields = text.split(",")
    try:
        values = [float(f) for f in fields]
    except ValueError:
        values = []
    if len(values) != 3 or not all(map(math.isfinite, values)):
        raise ConfigError(f"{path}, line {line}: expected 3 finite numbers, got {text!r}")
    return values


class RecordedMotion:
    """Recorded heave and pitch samples, interpolated by natural C2 cubic splines, windowed.

    Time is shifted so the first sample is t = 0; evaluation is allowed on [0, duration].
    """

    __slots__ = ("_h", "_mh", "_mp", "_p", "_t", "name", "ramp_time")

    def __init__(
        self, t: ArrayLike, h: ArrayLike, phi: ArrayLike, ramp_time: float = 0.0, name: str = ""
    ) -> None:
        self._t, self._h, self._p = (np.array(v, dtype=float) for v in (t, h, phi))
        self._mh = _natural_spline_m(self._t, self._h)
        self._mp = _natural_spline_m(self._t, self._p)
        self.ramp_time = float(ramp_time)
        self.name = name or "<arrays>"

    @classmethod
    def from_csv(cls, path: str | Path, ramp_time: float = 0.0) -> RecordedMotion:
        """Read a CSV with header ``t,h,phi`` (rad) or ``t,h,phi_deg``; ConfigError naming the
        file and line for a malformed, non-numeric, too short or non-increasing file."""
        t, h, phi = _read_csv(Path(path))
        return cls(t, h, phi, ramp_time, str(path))

    @property
    def duration(self) -> float:
        """Length of the recording in s."""
        return float(self._t[-1])

    def __call__(self, t: ArrayLike) -> FloatArray:
        """base at ``t`` in [0, duration], shape ``t.shape + (6,)``."""
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        if flat.size and (flat.min() < 0.0 or flat.max() > self.duration):
            raise ValueError(f"{self.name}: t outside the recording [0, {self.duration}] s")
        raw = np.concatenate(
            [
                _spline_eval(self._t, self._h, self._mh, flat),
                _spline_eval(self._t, self._p, self._mp, flat),
            ]
        ).T.copy()
        out = np.empty_like(raw)
        window_rows(flat, raw, self.ramp_time, out)
        return out.reshape((*t.shape, 6))

    def table(self, t0: float, dt: float, n: int) -> FloatArray:
        """base at t0 + k dt, k = 0..n, shape (n+1, 6)."""
        return self(t0 + np.arange(n + 1) * dt)

    def scaled(self, heave: float, pitch: float) -> RecordedMotion:
        """The same recording with heave and pitch multiplied by the given factors."""
        return RecordedMotion(self._t, heave * self._h, pitch * self._p, self.ramp_time, self.name)

    def stream(self, dt: float, t0: float = 0.0) -> TableStream:
        """A batch-1 stream of tables from ``t0`` at ticks of ``dt`` (numpy)."""
        return TableStream([self], dt, t0)
