"""Synthesis of a random sea (27)-(28): one cosine per frequency bin with the corrected
amplitude sqrt(2 S(ω*) Δω) and a uniform phase."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from heave_gym.waves.kernels import ComplexArray, FloatArray
from heave_gym.waves.spectra import SeaState


class WaveComponents(NamedTuple):
    """ζ(t) = Σ a_n cos(ω*_n t + ε_n) (27): frequencies [rad/s], amplitudes [m], phases [rad]."""

    omega: FloatArray
    amplitude: FloatArray
    phase: FloatArray

    def elevation(self, t: ArrayLike) -> FloatArray:
        """Sea-surface elevation ζ(t) in m, by direct summation."""
        t = np.asarray(t, dtype=float)
        return np.cos(np.multiply.outer(t, self.omega) + self.phase) @ self.amplitude

    def coefficients(self) -> ComplexArray:
        """Complex coefficients c_n = a_n e^{iε_n}, ζ(t) = Re Σ c_n e^{iω_n t}."""
        return self.amplitude * np.exp(1j * self.phase)


def synthesize(
    sea: SeaState, rng: np.random.Generator, n_components: int, band_energy: float
) -> WaveComponents:
    """Random sea (27)-(28): N bins of width Δω tiling the band holding ``band_energy`` of m0,
    one uniform frequency ω*_n inside each bin, amplitude sqrt(2 S(ω*_n) Δω) (the corrected
    (27)), uniform phase in [0, 2π). Since ω*_n is uniform in its bin, E[S(ω*_n) Δω] is the
    bin's energy: the expected variance of ζ is exactly the band's m0 (and of its k-th
    derivative the band's m_2k). Draws frequencies, then phases, from ``rng``.
    """
    lo, hi = sea.energy_band(band_energy)
    dw = (hi - lo) / n_components
    omega = lo + dw * (np.arange(n_components) + rng.random(n_components))
    amplitude = np.sqrt(2.0 * sea.density(omega) * dw)
    phase = rng.uniform(0.0, 2.0 * math.pi, n_components)
    return WaveComponents(omega, amplitude, phase)
