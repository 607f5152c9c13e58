"""Base motion: waves and the moving platform (paper section 3.1, Fig. 7).

Every source gives ``base = (h, ḣ, ḧ, φ, φ̇, φ̈)`` (heave in m, pitch in rad, and their first
and second time derivatives) at any time ``t`` as an array of shape ``t.shape + (6,)``, in the
order of docs/design.md's ``base`` tuple, and ``table(t0, dt, n)``: the (n+1, 6) rows at t0 + k dt.
Sources:

- :func:`sea_motion`: a random sea from the Modified Pierson-Moskowitz spectrum (24)-(26) or
  JONSWAP, synthesised by (27)-(28) at lab scale (Froude scaling of a full-scale sea state),
  pitch from the scaled time derivative of the elevation ("the tangent of the wave").
- :func:`sinusoid_motion`: heave and pitch sinusoids (tests, frequency sweeps).
- :class:`RecordedMotion`: a recorded CSV of t, h, φ, interpolated by a C2 cubic spline.

The first two are a :class:`CosineSeries` (a sum of cosines with complex coefficients, so
derivatives are exact). All start with a C2 ramp-in window (:func:`ramp_window`).

Down-scaling to the platform envelope (``platform:`` in the parameter file), in two stages:

1. Seed-independent (sea sources): heave and pitch are each multiplied by the largest factor
   s <= 1 for which k standard deviations of the quantity and of its first two derivatives
   fit inside the envelope, k = ``waves.envelope_sigmas``. The standard deviations are the
   expected ones of the synthesis, √m0, √m2, √m4 of the synthesis band (m_n = ∫ω^n S dω),
   so every seed of a sea state gets the same factor and the same statistics.
2. Guard (every source, :func:`fit_envelope`): if one realisation still exceeds the envelope
   at a controller tick of the episode (a > k σ peak, or the ramp's product-rule terms), that
   realisation is scaled down to touch it. At the defaults this hits 1-2 % of sea seeds.

The compiled core reads the motion at controller ticks with no Python per tick through
:func:`base_table` (phasors from a table of powers, advanced once per block of ticks), whose
state a :class:`BaseMotionStream` holds per episode and batch member.

Correction to the paper: (27) prints the amplitude as ``sqrt(2 S(ω*) ω* Δω)``; the amplitude
whose variance sums to m0 = ∫S dω (so that 16·m0 = H²) is ``sqrt(2 S(ω*) Δω)`` (Perez 2005),
which is what :func:`synthesize` uses (tested: ensemble variance = H²/16).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple, Protocol, TypeVar

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from heave_gym.config import Config, ConfigError, read_text

__all__ = [
    "STANDARD_GRAVITY",
    "BaseMotion",
    "BaseMotionStream",
    "CosineSeries",
    "Envelope",
    "RecordedMotion",
    "SeaState",
    "SeriesArrays",
    "TableStream",
    "WaveComponents",
    "base_table",
    "envelope_factor",
    "fit_envelope",
    "jonswap_spectrum",
    "make_base_motion",
    "make_stream",
    "mpm_spectrum",
    "preset_sea",
    "ramp_window",
    "sea_motion",
    "sea_sigmas",
    "seastate_summary",
    "sinusoid_motion",
    "synthesize",
]

STANDARD_GRAVITY = 9.80665
"""m/s², for the deep-water phase speed c_p = g/ω_p that turns ζ̇ into a wave slope."""

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

# ---------------------------------------------------------------------------------------------
# Spectra
# ---------------------------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------------------------
# Synthesis (27)-(28)
# ---------------------------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------------------------
# Compiled kernels: ramp window, cosine sums, phasor table
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def ramp_window(t: float, ramp_time: float) -> tuple[float, float, float]:
    """Quintic smoothstep w(t) = 10x³ - 15x⁴ + 6x⁵, x = t/ramp_time, and ẇ, ẅ.

    Zero for t <= 0, one for t >= ramp_time, C2 at both ends (w', w'' vanish there);
    ``ramp_time`` <= 0 means no ramp (w ≡ 1).
    """
    if ramp_time <= 0.0 or t >= ramp_time:
        return 1.0, 0.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    x = t / ramp_time
    w = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    wd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / ramp_time
    wdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (ramp_time * ramp_time)
    return w, wd, wdd


@njit(cache=True)
def _windowed(raw: tuple, window: tuple) -> tuple[float, float, float, float, float, float]:
    """The windowed (h, ḣ, ḧ, φ, φ̇, φ̈) by the product rule."""
    w, wd, wdd = window
    h, hd, hdd, p, pd, pdd = raw
    return (w * h, w * hd + wd * h, w * hdd + 2.0 * wd * hd + wdd * h,
            w * p, w * pd + wd * p, w * pdd + 2.0 * wd * pd + wdd * p)  # fmt: skip


@njit(cache=True)
def _store(out: FloatArray, b: int, j: int, raw: tuple, window: tuple) -> None:
    """out[b, j, :] = the windowed (h, ḣ, ḧ, φ, φ̇, φ̈) (indexed, not a view: no reference
    count, so parallel members do not contend for the array's)."""
    v = _windowed(raw, window)
    out[b, j, 0], out[b, j, 1], out[b, j, 2] = v[0], v[1], v[2]
    out[b, j, 3], out[b, j, 4], out[b, j, 5] = v[3], v[4], v[5]


@njit(cache=True)
def _forms(w: float, c: complex) -> tuple[float, float, float, float, float, float]:
    """(a0, b0, a1, b1, a2, b2) with Re((iω)^d c (x + iy)) = a_d x + b_d y, d = 0, 1, 2."""
    return c.real, -c.imag, -w * c.imag, -w * c.real, -w * w * c.real, w * w * c.imag


@njit(cache=True)
def _series_at(
    t: FloatArray,
    omega: FloatArray,
    c_heave: ComplexArray,
    c_pitch: ComplexArray,
    ramp_time: float,
    out: FloatArray,
) -> None:
    """out[m] = base at t[m] by direct cos/sin (the analytic reference of base_table)."""
    for m in range(t.size):
        h = hd = hdd = p = pd = pdd = 0.0
        for k in range(omega.size):
            x, y = math.cos(omega[k] * t[m]), math.sin(omega[k] * t[m])
            fh, fp = _forms(omega[k], c_heave[k]), _forms(omega[k], c_pitch[k])
            h += fh[0] * x + fh[1] * y
            hd += fh[2] * x + fh[3] * y
            hdd += fh[4] * x + fh[5] * y
            p += fp[0] * x + fp[1] * y
            pd += fp[2] * x + fp[3] * y
            pdd += fp[4] * x + fp[5] * y
        v = _windowed((h, hd, hdd, p, pd, pdd), ramp_window(t[m], ramp_time))
        for c in range(6):
            out[m, c] = v[c]


@njit(cache=True)
def _window_rows(t: FloatArray, raw: FloatArray, ramp_time: float, out: FloatArray) -> None:
    """out[m] = raw[m] (unwindowed h..φ̈ at t[m]) times the ramp window, product rule."""
    for m in range(t.size):
        r = raw[m]
        v = _windowed((r[0], r[1], r[2], r[3], r[4], r[5]), ramp_window(t[m], ramp_time))
        for c in range(6):
            out[m, c] = v[c]


@njit(cache=True, inline="always")  # numba-level inlining lets LLVM vectorise the rows
def _add_block(
    work: FloatArray,
    b: int,
    k: int,
    phasor: complex,
    pow_re: FloatArray,
    pow_im: FloatArray,
    fh: tuple,
    fp: tuple,
    m: int,
) -> None:
    """work[b, :, j] += component k's six linear forms of phasor · e^{iω j dt}, j < m."""
    x0, y0 = phasor.real, phasor.imag
    for j in range(m):  # independent rows: vectorises, no reduction across components
        x = x0 * pow_re[b, k, j] - y0 * pow_im[b, k, j]
        y = x0 * pow_im[b, k, j] + y0 * pow_re[b, k, j]
        work[b, 0, j] += fh[0] * x + fh[1] * y
        work[b, 1, j] += fh[2] * x + fh[3] * y
        work[b, 2, j] += fh[4] * x + fh[5] * y
        work[b, 3, j] += fp[0] * x + fp[1] * y
        work[b, 4, j] += fp[2] * x + fp[3] * y
        work[b, 5, j] += fp[4] * x + fp[5] * y


@njit(cache=True)
def base_table(
    phasor: ComplexArray,
    pow_re: FloatArray,
    pow_im: FloatArray,
    c_heave: ComplexArray,
    c_pitch: ComplexArray,
    omega: FloatArray,
    ramp_time: FloatArray,
    t_start: FloatArray,
    tick: NDArray[np.int64],
    dt: float,
    n: int,
    out: FloatArray,
    work: FloatArray,
) -> None:
    """Fill ``out[b, j]`` with base = (h, ḣ, ḧ, φ, φ̇, φ̈) at the ticks j = 0..n of batch b.

    Batch-first, allocation-free, no cos() per sample: within a block of J ticks the phasors
    are e^{iωt0} e^{iω j dt} from a table of powers, and e^{iωt0} advances once per block.
    Arguments (N batch, K components, zero-padded where a series has fewer; J block length):

    - ``phasor`` (N, K) complex128, in/out: e^{iω t} at the current tick; advanced by n ticks,
      so the next call's row 0 repeats this call's row n.
    - ``pow_re``, ``pow_im`` (N, K, J+1) float64: cos(ω j dt), sin(ω j dt), j = 0..J.
    - ``c_heave``, ``c_pitch`` (N, K) complex128; ``omega`` (N, K) float64 rad/s:
      h = Re Σ c_heave e^{iωt}, φ = Re Σ c_pitch e^{iωt} before the ramp window.
    - ``ramp_time`` (N,) float64 s (<= 0: no ramp); ``t_start`` (N,) float64 s, time of tick 0.
    - ``tick`` (N,) int64, in/out: current tick index, increased by n; row j is at
      t = t_start + (tick + j) dt.
    - ``dt`` float s (the dt of the powers), ``n`` int >= 0; ``out`` (N, >= n+1, 6) float64;
      ``work`` (N, 6, >= J) float64 scratch, one per member so members may run in parallel.

    No fast-math: the sums run over components in index order, so the same calls give the
    same bits in any process (chunking the same ticks differently changes the last bits only).
    Accuracy: one complex rounding per block, ~1e-13 relative after an hour at 1 kHz.
    """
    arrays = (phasor, pow_re, pow_im, c_heave, c_pitch, omega, ramp_time, t_start, tick, dt, work)
    for b in range(phasor.shape[0]):
        member_table(arrays, b, n, out)


StreamArrays = tuple  # BaseMotionStream.arrays: base_table's arguments but n, out


@njit(cache=True)
def member_table(arrays: StreamArrays, b: int, n: int, out: FloatArray) -> None:
    """:func:`base_table` for member ``b`` alone into ``out[b]`` (out: N, >= n+1, 6);
    ``arrays`` is :attr:`BaseMotionStream.arrays`. Touches only member b's rows, by index
    (no array views): members may run in parallel, and the numbers are the batched call's."""
    phasor, pow_re, pow_im, c_heave, c_pitch, omega, ramp_time, t_start, tick, dt, work = arrays
    n_comp = phasor.shape[1]
    block = pow_re.shape[2] - 1
    for j0 in range(0, n + 1, block):
        m = min(block, n + 1 - j0)
        step = block if j0 + block <= n else m - 1  # the last block ends on tick n
        for r in range(6):
            for j in range(m):
                work[b, r, j] = 0.0
        for k in range(n_comp):
            w = omega[b, k]
            fh, fp = _forms(w, c_heave[b, k]), _forms(w, c_pitch[b, k])
            _add_block(work, b, k, phasor[b, k], pow_re, pow_im, fh, fp, m)
            phasor[b, k] *= complex(pow_re[b, k, step], pow_im[b, k, step])
        for j in range(m):
            t = t_start[b] + (tick[b] + j0 + j) * dt
            raw = (work[b, 0, j], work[b, 1, j], work[b, 2, j], work[b, 3, j], work[b, 4, j],
                   work[b, 5, j])  # fmt: skip
            _store(out, b, j0 + j, raw, ramp_window(t, ramp_time[b]))
    tick[b] += n


# ---------------------------------------------------------------------------------------------
# Sources
# ---------------------------------------------------------------------------------------------


class BaseMotion(Protocol):
    """What every base-motion source provides."""

    def __call__(self, t: ArrayLike) -> FloatArray: ...
    def table(self, t0: float, dt: float, n: int) -> FloatArray: ...
    def scaled(self, heave: float, pitch: float) -> BaseMotion: ...
    def stream(self, dt: float, t0: float = 0.0) -> BaseMotionStream | TableStream: ...


_Motion = TypeVar("_Motion", bound=BaseMotion)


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
        _series_at(t.ravel(), self.omega, self.c_heave, self.c_pitch, self.ramp_time, out)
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


# --- down-scaling to the platform envelope ---------------------------------------------------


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


def fit_envelope(motion: _Motion, envelope: Envelope, duration: float, dt: float) -> _Motion:
    """Guard: scale heave and pitch down where this realisation's peaks over the ticks
    0, dt, .., duration exceed the envelope (rare for sea motion, whose k-sigma rule already
    fits; exact for sinusoids and recordings). Returns ``motion`` itself when it fits."""
    peaks = np.abs(motion.table(0.0, dt, round(duration / dt))).max(axis=0)
    s_h = envelope_factor(peaks[:3], envelope.heave)
    s_p = envelope_factor(peaks[3:], envelope.pitch)
    return motion if s_h == s_p == 1.0 else motion.scaled(s_h, s_p)


# --- recorded motion (CSV) -------------------------------------------------------------------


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
        _window_rows(flat, raw, self.ramp_time, out)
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


# ---------------------------------------------------------------------------------------------
# Streams: what an env holds per episode (batch N; the single env uses N = 1)
# ---------------------------------------------------------------------------------------------


class BaseMotionStream:
    """Phasor state of N cosine series; ``next(n)`` gives the (N, n+1, 6) table of the next n
    ticks (row 0 repeats the previous call's row n) and advances by n ticks.

    Its arrays are :func:`base_table`'s arguments, so a compiled step advances it itself
    (:attr:`arrays`, :func:`member_table`). Series with fewer components than the largest are
    zero-padded; ``block`` is the kernel's J.
    """

    def __init__(
        self, series: Sequence[CosineSeries], dt: float, t0: float = 0.0, block: int = 32
    ) -> None:
        n_batch, n_comp = len(series), max(s.omega.size for s in series)
        self.dt = float(dt)
        self.omega = np.zeros((n_batch, n_comp))
        self.c_heave = np.zeros((n_batch, n_comp), np.complex128)
        self.c_pitch = np.zeros((n_batch, n_comp), np.complex128)
        self.phasor = np.ones((n_batch, n_comp), np.complex128)
        self.pow_re = np.ones((n_batch, n_comp, block + 1))
        self.pow_im = np.zeros((n_batch, n_comp, block + 1))
        self.ramp_time = np.zeros(n_batch)
        self.t_start = np.zeros(n_batch)
        self.tick = np.zeros(n_batch, np.int64)
        self.work = np.zeros((n_batch, 6, block))
        for i, s in enumerate(series):
            self.reset(i, s, t0)

    def reset(self, i: int, series: CosineSeries, t0: float = 0.0) -> None:
        """Start member ``i`` on ``series`` at time ``t0`` (e.g. a new episode)."""
        k = series.omega.size
        if k > self.omega.shape[1]:
            raise ValueError(f"reset: {k} components, the stream holds {self.omega.shape[1]}")
        for name in ("omega", "c_heave", "c_pitch"):
            getattr(self, name)[i] = 0.0
            getattr(self, name)[i, :k] = getattr(series, name)
        self.phasor[i] = np.exp(1j * self.omega[i] * t0)
        angle = np.multiply.outer(self.omega[i] * self.dt, np.arange(self.pow_re.shape[2]))
        self.pow_re[i], self.pow_im[i] = np.cos(angle), np.sin(angle)
        self.ramp_time[i], self.t_start[i], self.tick[i] = series.ramp_time, t0, 0

    @property
    def t(self) -> FloatArray:
        """Time of the current tick (row 0 of the next table), shape (N,)."""
        return self.t_start + self.tick * self.dt

    @property
    def arrays(self) -> StreamArrays:
        """(phasor, pow_re, pow_im, c_heave, c_pitch, omega, ramp_time, t_start, tick, dt,
        work): the state a compiled step advances itself with :func:`member_table`."""
        return (self.phasor, self.pow_re, self.pow_im, self.c_heave, self.c_pitch, self.omega,
                self.ramp_time, self.t_start, self.tick, self.dt, self.work)  # fmt: skip

    def next(self, n: int, out: FloatArray | None = None) -> FloatArray:
        """Table of the ticks 0..n from the current one, shape (N, n+1, 6); advances n ticks."""
        if out is None:
            out = np.empty((self.omega.shape[0], n + 1, 6))
        base_table(
            self.phasor, self.pow_re, self.pow_im, self.c_heave, self.c_pitch, self.omega,
            self.ramp_time, self.t_start, self.tick, self.dt, n, out, self.work,
        )  # fmt: skip
        return out


class TableStream:
    """The same interface as :class:`BaseMotionStream` for any source, in numpy (recordings)."""

    def __init__(self, sources: Sequence[BaseMotion], dt: float, t0: float = 0.0) -> None:
        self.dt = float(dt)
        self.sources = list(sources)
        self.t_start = np.full(len(self.sources), float(t0))
        self.tick = np.zeros(len(self.sources), np.int64)

    def reset(self, i: int, source: BaseMotion, t0: float = 0.0) -> None:
        """Start member ``i`` on ``source`` at time ``t0``."""
        self.sources[i], self.t_start[i], self.tick[i] = source, t0, 0

    @property
    def t(self) -> FloatArray:
        """Time of the current tick, shape (N,)."""
        return self.t_start + self.tick * self.dt

    def next(self, n: int, out: FloatArray | None = None) -> FloatArray:
        """Table of the ticks 0..n from the current one, shape (N, n+1, 6); advances n ticks."""
        if out is None:
            out = np.empty((len(self.sources), n + 1, 6))
        for i, source in enumerate(self.sources):
            out[i, : n + 1] = source(self.t_start[i] + (self.tick[i] + np.arange(n + 1)) * self.dt)
        self.tick += n
        return out


def make_stream(
    sources: Sequence[BaseMotion], dt: float, t0: float = 0.0
) -> BaseMotionStream | TableStream:
    """A batch stream: compiled phasors when every source is a cosine series, else numpy."""
    if all(isinstance(s, CosineSeries) for s in sources):
        return BaseMotionStream(sources, dt, t0)  # type: ignore[arg-type]
    return TableStream(sources, dt, t0)


# ---------------------------------------------------------------------------------------------
# From the parameter file
# ---------------------------------------------------------------------------------------------


def _spectrum_kind(config: Config) -> str:
    kind = config.waves.kind
    return kind if kind in ("mpm", "jonswap") else "mpm"


def preset_sea(config: Config, preset: str | None = None) -> SeaState:
    """The lab-scale sea state of ``preset`` (default ``waves.preset``), Froude-scaled by 1:λ."""
    name = preset or config.waves.preset
    try:
        p = config.waves.presets[name]
    except KeyError:
        known = ", ".join(config.waves.presets)
        raise ConfigError(f"waves.preset: {name!r} is not one of {known}") from None
    full = SeaState(p.hs, p.t1, _spectrum_kind(config), config.waves.jonswap_gamma)
    return full.froude(p.scale)


def make_base_motion(
    config: Config, rng: np.random.Generator, preset: str | None = None
) -> BaseMotion:
    """The base-motion source of the ``waves:`` section (``waves.kind``: mpm, jonswap,
    sinusoid or csv), down-scaled to the ``platform:`` envelope and guarded by
    :func:`fit_envelope` over one episode (``sim.episode_duration``) at ``sim.dt_ctrl``."""
    w = config.waves
    envelope = Envelope.from_config(config)
    if w.kind in ("mpm", "jonswap"):
        motion: BaseMotion = sea_motion(
            preset_sea(config, preset), rng, envelope, n_components=w.n_components,
            band_energy=w.band_energy, pitch_scale=w.pitch_scale, ramp_time=w.ramp_time,
        )  # fmt: skip
    elif w.kind == "sinusoid":
        motion = sinusoid_motion(**w.sinusoid, ramp_time=w.ramp_time)
    else:
        motion = _csv_motion(config)
    return fit_envelope(motion, envelope, config.sim.episode_duration, config.sim.dt_ctrl)


def _csv_motion(config: Config) -> RecordedMotion:
    path = config.waves.csv_path
    if not path:
        raise ConfigError("waves.csv_path: empty; name a CSV of t,h,phi for waves.kind csv")
    motion = RecordedMotion.from_csv(path, config.waves.ramp_time)
    if motion.duration < config.sim.episode_duration:
        raise ConfigError(
            f"waves.csv_path: {path} lasts {motion.duration} s, shorter than "
            f"sim.episode_duration = {config.sim.episode_duration} s"
        )
    return motion


def seastate_summary(config: Config) -> list[dict[str, float | str]]:
    """Per preset: full-scale H, T1, λ; lab-scale H, T1, T_p; down-scaling factors; and the
    seed-independent standard deviations of the platform motion (h, ḣ, ḧ in m, m/s, m/s²;
    φ, φ̇, φ̈ in deg, deg/s, deg/s²)."""
    w = config.waves
    envelope = Envelope.from_config(config)
    rows: list[dict[str, float | str]] = []
    for name, p in w.presets.items():
        lab = preset_sea(config, name)
        sig_h, sig_p = sea_sigmas(lab, w.band_energy, w.pitch_scale)
        s_h = envelope_factor(sig_h, envelope.heave, envelope.sigmas)
        s_p = envelope_factor(sig_p, envelope.pitch, envelope.sigmas)
        row: dict[str, float | str] = {"preset": name, "hs": p.hs, "t1": p.t1, "scale": p.scale}
        row |= {"hs_lab": lab.hs, "t1_lab": lab.t1, "tp_lab": 2 * math.pi / lab.peak_frequency()}
        row |= {"heave_factor": s_h, "pitch_factor": s_p}
        row |= dict(zip(("std_h", "std_hd", "std_hdd"), map(float, s_h * sig_h), strict=True))
        deg = np.degrees(s_p * sig_p)
        row |= dict(zip(("std_phi", "std_phid", "std_phidd"), map(float, deg), strict=True))
        rows.append(row)
    return rows
