"""Sea spectra: the Modified Pierson-Moskowitz spectrum (24)-(26) and JONSWAP, and the
sea state (full-scale Hs, T1, Froude scale) with its band moments."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from heave_gym.waves.kernels import FloatArray

STANDARD_GRAVITY = 9.80665
"""m/s², for the deep-water phase speed c_p = g/ω_p that turns ζ̇ into a wave slope."""

_MPM_A = 172.53  # (25): A = 172.53 H² / T1⁴
_MPM_B = 689.97  # (26): B = 689.97 / T1⁴
_JONSWAP_SIGMA = (0.07, 0.09)  # peak width below / above ω_p (DNV-RP-C205)


def _pm_form(omega: ArrayLike, a: float, b: float) -> FloatArray:
    """a ω⁻⁵ exp(-b ω⁻⁴) for ω > 0, zero elsewhere, without overflow near ω = 0."""
    w = np.asarray(omega, dtype=float)
    positive = w > 0.0
    safe = np.where(positive, w, 1.0)
    with np.errstate(divide="ignore", over="ignore"):  # tiny ω: exp(-inf) = 0
        return np.where(positive, a * np.exp(-b / safe**4 - 5.0 * np.log(safe)), 0.0)


def mpm_spectrum(omega: ArrayLike, hs: float, t1: float) -> FloatArray:
    """Modified Pierson-Moskowitz spectrum S(ω) = A ω⁻⁵ exp(-B ω⁻⁴), (24)-(26).

    ``omega`` in rad/s, significant wave height ``hs`` in m, mean period ``t1`` in s;
    returns m² s/rad. Its peak is at ω_p = (4B/5)^(1/4) and m0 = A/(4B) ≈ H²/16.
    """
    return _pm_form(omega, _MPM_A * hs**2 / t1**4, _MPM_B / t1**4)


def _jonswap_shape(x: FloatArray, gamma: float) -> FloatArray:
    """Unnormalised JONSWAP shape in x = ω/ω_p: PM form times the peak enhancement γ^r."""
    sigma = np.where(x <= 1.0, *_JONSWAP_SIGMA)
    return _pm_form(x, 1.0, 1.25) * gamma ** np.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))


@functools.lru_cache(maxsize=16)
def _jonswap_integrals(gamma: float) -> tuple[float, float]:
    """I0 = ∫ shape dx and I1 = ∫ x shape dx by quadrature (with the analytic x⁻⁵ tail)."""
    x_hi = 30.0
    x = np.geomspace(0.3, x_hi, 20001)
    f = _jonswap_shape(x, gamma)
    i0 = np.trapezoid(f, x) + (1.0 - math.exp(-1.25 / x_hi**4)) / 5.0
    i1 = np.trapezoid(f * x, x) + x_hi**-3 / 3.0
    return float(i0), float(i1)


def _jonswap_peak(gamma: float, t1: float | None, tp: float | None) -> float:
    if (t1 is None) == (tp is None):
        raise ValueError("jonswap_spectrum: give exactly one of t1 (mean period) or tp (peak)")
    if tp is not None:
        return 2.0 * math.pi / tp
    i0, i1 = _jonswap_integrals(gamma)
    return 2.0 * math.pi * i0 / (t1 * i1)  # T1 = 2π m0/m1 = 2π I0 / (ω_p I1)


def jonswap_spectrum(
    omega: ArrayLike,
    hs: float,
    t1: float | None = None,
    *,
    tp: float | None = None,
    gamma: float = 3.3,
) -> FloatArray:
    """JONSWAP spectrum, peak enhancement ``gamma``, in mean period ``t1`` or peak period ``tp``.

    S(ω) = H²/(16 ω_p I0) · x⁻⁵ exp(-1.25 x⁻⁴) γ^exp(-(x-1)²/(2σ²)), x = ω/ω_p, σ = 0.07 below
    the peak and 0.09 above. I0 (the shape's integral) is computed by quadrature, so
    16·m0 = H² holds for every γ (the usual 1 - 0.287 ln γ is an approximation of it), and
    with ``t1`` the peak is placed so that 2π m0/m1 = T1. γ = 1 is the Pierson-Moskowitz form.
    """
    wp = _jonswap_peak(gamma, t1, tp)
    x = np.asarray(omega, dtype=float) / wp
    i0, _ = _jonswap_integrals(gamma)
    return hs**2 / (16.0 * wp * i0) * _jonswap_shape(x, gamma)


@dataclass(frozen=True)
class SeaState:
    """A sea state: significant wave height ``hs`` [m], mean period ``t1`` [s], spectrum kind."""

    hs: float
    t1: float
    spectrum: str = "mpm"
    gamma: float = 3.3

    def density(self, omega: ArrayLike) -> FloatArray:
        """Spectral density S(ω) in m² s/rad."""
        if self.spectrum == "mpm":
            return mpm_spectrum(omega, self.hs, self.t1)
        if self.spectrum == "jonswap":
            return jonswap_spectrum(omega, self.hs, self.t1, gamma=self.gamma)
        raise ValueError(f"SeaState.spectrum: {self.spectrum!r} is not 'mpm' or 'jonswap'")

    def peak_frequency(self) -> float:
        """ω_p in rad/s: (4B/5)^(1/4) for MPM, from T1 and γ for JONSWAP."""
        if self.spectrum == "mpm":
            return (0.8 * _MPM_B) ** 0.25 / self.t1
        return _jonswap_peak(self.gamma, self.t1, None)

    def froude(self, scale: float) -> SeaState:
        """The same sea at model scale 1:``scale`` (lengths / λ, times / √λ)."""
        return replace(self, hs=self.hs / scale, t1=self.t1 / math.sqrt(scale))

    def energy_band(self, fraction: float) -> tuple[float, float]:
        """[ω_lo, ω_hi] holding ``fraction`` of m0, the two tails holding equal shares."""
        return _energy_band(self, fraction)

    def moments(self, band: tuple[float, float], orders: Sequence[int]) -> FloatArray:
        """m_n = ∫ ω^n S(ω) dω over ``band`` (composite Gauss-Legendre)."""
        nodes, weights = np.polynomial.legendre.leggauss(8)
        edges = np.linspace(band[0], band[1], 129)
        half = 0.5 * np.diff(edges)[:, None]
        w = (0.5 * (edges[1:] + edges[:-1]))[:, None] + half * nodes
        ws = (half * weights * self.density(w)).ravel()
        return np.array([np.dot(ws, w.ravel() ** n) for n in orders])


@functools.lru_cache(maxsize=64)
def _energy_band(sea: SeaState, fraction: float) -> tuple[float, float]:
    w = sea.peak_frequency() * np.geomspace(0.2, 200.0, 40001)
    s = sea.density(w)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(w))))
    tail = 0.5 * (1.0 - fraction)
    lo, hi = np.interp([tail, 1.0 - tail], cum / cum[-1], w)
    return float(lo), float(hi)
