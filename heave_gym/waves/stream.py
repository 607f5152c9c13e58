"""Streams: the base motion an environment batch holds per episode, advanced per tick
(compiled, :class:`BaseMotionStream`) or from a table (:class:`TableStream`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from heave_gym.waves.kernels import FloatArray, StreamArrays, base_table
from heave_gym.waves.series import BaseMotion, CosineSeries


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
