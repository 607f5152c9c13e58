"""Base-motion sources as cosine series (:class:`CosineSeries`, sinusoids) and the
:class:`BaseMotion` protocol every source follows."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heave_gym.waves.kernels import ComplexArray, FloatArray, series_at

if TYPE_CHECKING:
    from heave_gym.waves.stream import BaseMotionStream, TableStream


class BaseMotion(Protocol):
    """What every base-motion source provides."""

    def __call__(self, t: ArrayLike) -> FloatArray: ...
    def table(self, t0: float, dt: float, n: int) -> FloatArray: ...
    def scaled(self, heave: float, pitch: float) -> BaseMotion: ...
    def stream(self, dt: float, t0: float = 0.0) -> BaseMotionStream | TableStream: ...


#: any base-motion source (what a function returns as it was given)
MotionT = TypeVar("MotionT", bound=BaseMotion)


class SeriesArrays(NamedTuple):
    """A cosine series as plain arrays (copies) for the compiled core."""

    omega: FloatArray  # (K,) rad/s
    c_heave: ComplexArray  # (K,) m
    c_pitch: ComplexArray  # (K,) rad
    ramp_time: float  # s, the window starts at t = 0


def _frozen(a: ArrayLike, dtype: type) -> NDArray:
    out = np.array(a, dtype=dtype, ndmin=1)
    out.flags.writeable = False
    return out


class CosineSeries:
    """h(t) = w(t) Re Σ c_h,k e^{iω_k t}, φ(t) = w(t) Re Σ c_φ,k e^{iω_k t}, w the ramp window.

    Derivatives are exact: (iω)^d on each coefficient, the product rule for the window.
    """

    __slots__ = ("c_heave", "c_pitch", "omega", "ramp_time")

    def __init__(
        self, omega: ArrayLike, c_heave: ArrayLike, c_pitch: ArrayLike, ramp_time: float = 0.0
    ) -> None:
        self.omega = _frozen(omega, np.float64)
        self.c_heave = _frozen(c_heave, np.complex128)
        self.c_pitch = _frozen(c_pitch, np.complex128)
        self.ramp_time = float(ramp_time)
        if not self.omega.ndim == 1 or not (
            self.omega.shape == self.c_heave.shape == self.c_pitch.shape
        ):
            raise ValueError("CosineSeries: omega, c_heave and c_pitch must be 1-D, same length")

    def __call__(self, t: ArrayLike) -> FloatArray:
        """base at ``t`` (scalar or array), shape ``t.shape + (6,)``, by direct summation."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, 6))
        series_at(t.ravel(), self.omega, self.c_heave, self.c_pitch, self.ramp_time, out)
        return out.reshape((*t.shape, 6))

    def table(self, t0: float, dt: float, n: int) -> FloatArray:
        """base at t0 + k dt, k = 0..n, shape (n+1, 6), by the compiled phasor kernel."""
        return self.stream(dt, t0).next(n)[0]

    def scaled(self, heave: float, pitch: float) -> CosineSeries:
        """The same motion with heave and pitch multiplied by the given factors."""
        c_h, c_p = heave * self.c_heave, pitch * self.c_pitch
        return CosineSeries(self.omega, c_h, c_p, self.ramp_time)

    def stream(self, dt: float, t0: float = 0.0) -> BaseMotionStream:
        """A batch-1 stream of tables from ``t0`` at ticks of ``dt``."""
        from heave_gym.waves.stream import BaseMotionStream  # the stream is built of series

        return BaseMotionStream([self], dt, t0)

    def to_arrays(self) -> SeriesArrays:
        """The series as plain arrays for the compiled core (see :func:`base_table`)."""
        return SeriesArrays(
            self.omega.copy(), self.c_heave.copy(), self.c_pitch.copy(), self.ramp_time
        )


def sinusoid_motion(
    heave_amplitude: float,
    heave_frequency: float,
    heave_phase: float,
    pitch_amplitude: float,
    pitch_frequency: float,
    pitch_phase: float,
    ramp_time: float = 0.0,
) -> CosineSeries:
    """h = A_h cos(2π f_h t + ϕ_h), φ = A_φ cos(2π f_φ t + ϕ_φ) (m, rad; Hz; rad), windowed."""
    omega = 2.0 * math.pi * np.array([heave_frequency, pitch_frequency])
    c_heave = np.array([heave_amplitude * np.exp(1j * heave_phase), 0.0])
    c_pitch = np.array([0.0, pitch_amplitude * np.exp(1j * pitch_phase)])
    return CosineSeries(omega, c_heave, c_pitch, ramp_time)
