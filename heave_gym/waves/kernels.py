"""The compiled wave kernels: the C2 ramp-in window, cosine sums with exact derivatives and
the phasor table the closed loop advances per block of ticks (:func:`base_table`,
:func:`member_table`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from heave_gym._jit import stamped

FloatArray = NDArray[np.float64]  #: the package's array types
ComplexArray = NDArray[np.complex128]


@stamped()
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


@stamped()
def _windowed(raw: tuple, window: tuple) -> tuple[float, float, float, float, float, float]:
    """The windowed (h, ḣ, ḧ, φ, φ̇, φ̈) by the product rule."""
    w, wd, wdd = window
    h, hd, hdd, p, pd, pdd = raw
    return (w * h, w * hd + wd * h, w * hdd + 2.0 * wd * hd + wdd * h,
            w * p, w * pd + wd * p, w * pdd + 2.0 * wd * pd + wdd * p)  # fmt: skip


@stamped()
def _store(out: FloatArray, b: int, j: int, raw: tuple, window: tuple) -> None:
    """out[b, j, :] = the windowed (h, ḣ, ḧ, φ, φ̇, φ̈) (indexed, not a view: no reference
    count, so parallel members do not contend for the array's)."""
    v = _windowed(raw, window)
    out[b, j, 0], out[b, j, 1], out[b, j, 2] = v[0], v[1], v[2]
    out[b, j, 3], out[b, j, 4], out[b, j, 5] = v[3], v[4], v[5]


@stamped()
def _forms(w: float, c: complex) -> tuple[float, float, float, float, float, float]:
    """(a0, b0, a1, b1, a2, b2) with Re((iω)^d c (x + iy)) = a_d x + b_d y, d = 0, 1, 2."""
    return c.real, -c.imag, -w * c.imag, -w * c.real, -w * w * c.real, w * w * c.imag


@stamped()
def series_at(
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


@stamped()
def window_rows(t: FloatArray, raw: FloatArray, ramp_time: float, out: FloatArray) -> None:
    """out[m] = raw[m] (unwindowed h..φ̈ at t[m]) times the ramp window, product rule."""
    for m in range(t.size):
        r = raw[m]
        v = _windowed((r[0], r[1], r[2], r[3], r[4], r[5]), ramp_window(t[m], ramp_time))
        for c in range(6):
            out[m, c] = v[c]


@stamped(inline="always")  # numba-level inlining lets LLVM vectorise the rows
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


@stamped()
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


@stamped()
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
