"""Down-scaling a motion to the platform envelope: the seed-independent factor from the
expected standard deviations of a sea, and the per-realisation guard."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from heave_gym.config import Config
from heave_gym.waves.kernels import FloatArray
from heave_gym.waves.series import CosineSeries, MotionT
from heave_gym.waves.spectra import STANDARD_GRAVITY, SeaState
from heave_gym.waves.synthesis import synthesize


@dataclass(frozen=True)
class Envelope:
    """Platform capability: max |h|, |ḣ|, |ḧ| (m, m/s, m/s²) and |φ|, |φ̇|, |φ̈| (rad, rad/s,
    rad/s²); ``sigmas`` is the multiple k of the standard deviation that must fit inside."""

    heave: tuple[float, float, float]
    pitch: tuple[float, float, float]
    sigmas: float

    @classmethod
    def from_config(cls, config: Config) -> Envelope:
        """From the ``platform:`` section and ``waves.envelope_sigmas``."""
        p = config.platform
        return cls(
            (p.heave_max, p.heave_rate_max, p.heave_accel_max),
            (p.pitch_max, p.pitch_rate_max, p.pitch_accel_max),
            config.waves.envelope_sigmas,
        )


def envelope_factor(sizes: ArrayLike, limits: ArrayLike, multiple: float = 1.0) -> float:
    """Largest factor s <= 1 with s · multiple · size_i <= limit_i for every i.

    With ``sizes`` the standard deviations of (x, ẋ, ẍ) predicted from the spectral moments
    and ``multiple`` = k, this is the seed-independent down-scaling rule: every seed of a sea
    state gets the same factor, so all have the same statistics. With realised peaks and
    ``multiple`` = 1 it is the per-realisation guard of :func:`fit_envelope`.
    """
    sizes = multiple * np.asarray(sizes, dtype=float)
    limits = np.asarray(limits, dtype=float)
    ratios = np.divide(limits, sizes, out=np.full(sizes.shape, np.inf), where=sizes > 0.0)
    return float(min(1.0, ratios.min()))


def sea_sigmas(
    sea: SeaState, band_energy: float, pitch_scale: float
) -> tuple[FloatArray, FloatArray]:
    """Standard deviations of (h, ḣ, ḧ) and (φ, φ̇, φ̈) before down-scaling, from the band
    moments: h = ζ, φ = pitch_scale · ζ̇ / c_p with c_p = g/ω_p (a wave-slope estimate)."""
    m = sea.moments(sea.energy_band(band_energy), (0, 2, 4, 6))
    slope = pitch_scale * sea.peak_frequency() / STANDARD_GRAVITY
    return np.sqrt(m[:3]), slope * np.sqrt(m[1:])


def sea_motion(
    sea: SeaState,
    rng: np.random.Generator,
    envelope: Envelope,
    *,
    n_components: int,
    band_energy: float,
    pitch_scale: float,
    ramp_time: float,
) -> CosineSeries:
    """Platform motion for ``sea`` (already at lab scale): h = s_h ζ, φ = s_φ pitch_scale ζ̇/c_p.

    Pitch is the scaled time derivative of the elevation (the paper's "tangent of the wave"):
    ζ̇/c_p is the slope of a wave travelling at the peak's deep-water phase speed c_p = g/ω_p.
    s_h and s_φ come from :func:`envelope_factor` on :func:`sea_sigmas`: seed-independent.
    """
    waves = synthesize(sea, rng, n_components, band_energy)
    sig_h, sig_p = sea_sigmas(sea, band_energy, pitch_scale)
    s_h = envelope_factor(sig_h, envelope.heave, envelope.sigmas)
    s_p = envelope_factor(sig_p, envelope.pitch, envelope.sigmas)
    c = waves.coefficients()
    slope = pitch_scale * sea.peak_frequency() / STANDARD_GRAVITY
    return CosineSeries(waves.omega, s_h * c, s_p * slope * 1j * waves.omega * c, ramp_time)


def fit_envelope(motion: MotionT, envelope: Envelope, duration: float, dt: float) -> MotionT:
    """Guard: scale heave and pitch down where this realisation's peaks over the ticks
    0, dt, .., duration exceed the envelope (rare for sea motion, whose k-sigma rule already
    fits; exact for sinusoids and recordings). Returns ``motion`` itself when it fits."""
    peaks = np.abs(motion.table(0.0, dt, round(duration / dt))).max(axis=0)
    s_h = envelope_factor(peaks[:3], envelope.heave)
    s_p = envelope_factor(peaks[3:], envelope.pitch)
    return motion if s_h == s_p == 1.0 else motion.scaled(s_h, s_p)
