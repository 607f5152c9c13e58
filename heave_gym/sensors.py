"""Sensors the controller sees, sampled once per controller tick (dt_ctrl).

Joint encoders on joints 1 and 2 (quantised to their resolution), a potentiometer on the
telescope (Gaussian noise), six pressure transducers (absolute pressures, Gaussian noise), and a
motion reference unit (MRU) giving heave h, ḣ and pitch φ, φ̇ with Gaussian noise and a latency of
whole controller ticks (a ring buffer). Joint velocities are estimated from the measured positions
by a filtered difference: v̂_k = a v̂_{k−1} + (1 − a)(q̃_k − q̃_{k−1})/dt_ctrl, a = exp(−2π f_c dt_ctrl)
(a first-order low-pass with cutoff f_c on the backward difference). With ``sensors.clean`` the
kernel returns the exact values and the true velocities, without latency.

Noise is deterministic: :func:`measure` adds ``std * z`` where ``z`` holds N_NOISE
standard-normal draws per tick from the environment's own seeded ``numpy.random.Generator``
(never numba's global RNG): the compiled closed loop draws them each tick with
:func:`draw_noise` from the generator's :func:`rng_pointers`, which gives exactly
``rng.standard_normal((n_ticks, N_NOISE))``; clean mode ignores them, so the stream stays
aligned when the option changes.

Packed rows (tables in docs/design.md, "Packed rows"): the measurement ``y``
(:data:`MEASUREMENT`), the noise draws ``z`` (:data:`NOISE`), the sensor state ``ss``
(:data:`SENSOR_STATE`, from :func:`init_sensor_state`, updated in place; the MRU's ring buffer
follows the declared fields) and the parameters ``sp`` (:data:`SENSORS`, from
:func:`pack_sensors`).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.random.distributions import random_standard_normal

from heave_gym._jit import kernel, tick
from heave_gym.config import Config, ConfigError
from heave_gym.layout import Layout, field

__all__ = [
    "MEASUREMENT",
    "NOISE",
    "N_NOISE",
    "N_SP",
    "N_Y",
    "SENSORS",
    "SENSOR_STATE",
    "SS",
    "BitGenerator",
    "S",
    "Y",
    "Z",
    "bit_generator",
    "draw_noise",
    "init_sensor_state",
    "measure",
    "pack_sensors",
    "rng_pointers",
]

MEASUREMENT = Layout("y", "Y", "Measurement (what the controller sees)", [
    field("Q", "rad, rad, m", "q1, q2 (encoders), q3 (potentiometer)", size=3, label="q"),
    field("QD", "rad/s, rad/s, m/s", "velocity estimates of q1, q2, q3", size=3, label="qd"),
    field("PA", "Pa", "piston-side pressures p_A of cylinders 1-3", size=3, label="pA"),
    field("PB", "Pa", "rod-side pressures p_B of cylinders 1-3", size=3, label="pB"),
    field("H", "m", "MRU heave h", label="h"),
    field("HD", "m/s", "MRU heave rate ḣ", label="hd"),
    field("PHI", "rad", "MRU pitch φ", label="phi"),
    field("PHID", "rad/s", "MRU pitch rate φ̇", label="phid"),
])  # fmt: skip
Y = MEASUREMENT.index
N_Y = MEASUREMENT.size

NOISE = Layout("z", "Z", "Standard-normal noise draws of one tick", [
    field("POT", "1", "potentiometer"),
    field("PA", "1", "piston-side pressure transducers", size=3),
    field("PB", "1", "rod-side pressure transducers", size=3),
    field("MRU", "1", "MRU h, ḣ, φ, φ̇", size=4),
])  # fmt: skip
Z = NOISE.index
N_NOISE = NOISE.size

SENSOR_STATE = Layout("ss", "SS", "Sensor state", [
    field("PREV", "rad, rad, m", "previous measured q (for the difference)", size=3),
    field("VEL", "rad/s, rad/s, m/s", "filtered velocity estimates", size=3),
    field("HEAD", "1", "ring-buffer slot written next (stored as a float)"),
    field("RING", "m, m/s, rad, rad/s", "ring slot 0: h, ḣ, φ, φ̇ as sampled", size=4),
], tail="Slots k = 1..latency follow at RING + 4 k.")  # fmt: skip
SS = SENSOR_STATE.index

_S = "sensors."


def _mru_noise(c: Config) -> tuple[float, float, float, float]:
    s = c.sensors
    return s.mru_heave_noise, s.mru_heave_rate_noise, s.mru_pitch_noise, s.mru_pitch_rate_noise


SENSORS = Layout("sp", "S", "Sensor parameters", [
    field("CLEAN", "1", "1: exact values, true velocities, no latency", _S + "clean",
          value=lambda c: 1.0 if c.sensors.clean else 0.0),
    field("ENC", "rad", "encoder resolutions of joints 1, 2", _S + "encoder_resolution", size=2),
    field("POT", "m", "potentiometer noise std", _S + "potentiometer_noise"),
    field("PRESSURE", "Pa", "pressure transducer noise std", _S + "pressure_noise"),
    field("MRU", "m, m/s, rad, rad/s", "MRU noise std of h, ḣ, φ, φ̇", _S + "mru_heave_noise",
          _S + "mru_heave_rate_noise", _S + "mru_pitch_noise", _S + "mru_pitch_rate_noise",
          size=4, value=_mru_noise),
    field("LATENCY", "ticks", "MRU latency", _S + "mru_latency"),
    field("ALPHA", "1", "velocity filter poles a = exp(−2π f_c dt_ctrl)", _S + "velocity_cutoff",
          "sim.dt_ctrl", size=3, value=lambda c: np.exp(
              -2.0 * math.pi * np.asarray(c.sensors.velocity_cutoff, dtype=np.float64)
              * c.sim.dt_ctrl)),
    field("INV_DT", "1/s", "1/dt_ctrl", "sim.dt_ctrl", value=lambda c: 1.0 / c.sim.dt_ctrl),
])  # fmt: skip
S = SENSORS.index
N_SP = SENSORS.size


def pack_sensors(config: Config) -> np.ndarray:
    """Packed sensor parameters (N_SP,), :data:`SENSORS`, from a root Config."""
    sens, dt = config.sensors, config.sim.dt_ctrl
    cutoff = np.asarray(sens.velocity_cutoff, dtype=np.float64)
    if np.any(cutoff >= 0.5 / dt):
        raise ConfigError(
            f"sensors.velocity_cutoff: {list(cutoff)} Hz must stay below the controller's "
            f"Nyquist frequency {0.5 / dt!r} Hz (sim.dt_ctrl = {dt!r} s)"
        )
    return SENSORS.pack(config)


@kernel
def _quantise(value: float, resolution: float) -> float:
    """Nearest multiple of the resolution: error at most half a step."""
    return resolution * math.floor(value / resolution + 0.5)


def init_sensor_state(
    sp: np.ndarray, q0: Sequence[float], qd0: Sequence[float], base0: Sequence[float]
) -> np.ndarray:
    """Sensor state before the first tick: noiseless previous positions, the velocity filter
    at ``qd0``, the MRU ring filled with the exact (h, ḣ, φ, φ̇) of ``base0``.

    ``base0`` = (h, ḣ, ḧ, φ, φ̇, φ̈) as everywhere in the project.
    """
    slots = int(sp[S.LATENCY]) + 1
    ss = np.zeros(SS.RING + 4 * slots)  # PREV, VEL, HEAD, then the ring's slots
    ss[SS.PREV] = _quantise(q0[0], sp[S.ENC])
    ss[SS.PREV + 1] = _quantise(q0[1], sp[S.ENC + 1])
    ss[SS.PREV + 2] = q0[2]
    ss[SS.VEL : SS.VEL + 3] = qd0
    ss[SS.RING :] = np.tile([base0[0], base0[1], base0[3], base0[4]], slots)
    return ss


@kernel
def _measure_clean(
    q: np.ndarray, qd: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, base: np.ndarray, y: np.ndarray
) -> None:
    """Exact values, true velocities, no latency."""
    for i in range(3):
        y[Y.Q + i] = q[i]
        y[Y.QD + i] = qd[i]
        y[Y.PA + i] = p_a[i]
        y[Y.PB + i] = p_b[i]
    y[Y.H], y[Y.HD], y[Y.PHI], y[Y.PHID] = base[0], base[1], base[3], base[4]


@kernel
def _mru(base: np.ndarray, z: np.ndarray, sp: np.ndarray, ss: np.ndarray, y: np.ndarray) -> None:
    """Write the noisy MRU sample into the ring and read the one ``latency`` ticks old."""
    head = int(ss[SS.HEAD])
    w = SS.RING + 4 * head
    ss[w] = base[0] + sp[S.MRU] * z[Z.MRU]
    ss[w + 1] = base[1] + sp[S.MRU + 1] * z[Z.MRU + 1]
    ss[w + 2] = base[3] + sp[S.MRU + 2] * z[Z.MRU + 2]
    ss[w + 3] = base[4] + sp[S.MRU + 3] * z[Z.MRU + 3]
    head += 1
    if head > int(sp[S.LATENCY]):
        head = 0
    r = SS.RING + 4 * head  # the oldest slot, overwritten next tick
    y[Y.H], y[Y.HD], y[Y.PHI], y[Y.PHID] = ss[r], ss[r + 1], ss[r + 2], ss[r + 3]
    ss[SS.HEAD] = head


@tick
def measure(
    q: np.ndarray,
    qd: np.ndarray,
    p_a: np.ndarray,
    p_b: np.ndarray,
    base: np.ndarray,
    z: np.ndarray,
    sp: np.ndarray,
    ss: np.ndarray,
    y: np.ndarray,
) -> None:
    """One controller tick of every sensor: writes ``y`` (table above), updates ``ss``.

    q, qd: true joint positions and velocities (3,); p_a, p_b: true chamber pressures (3,);
    base: true (h, ḣ, ḧ, φ, φ̇, φ̈); z: N_NOISE standard-normal draws for this tick.
    """
    if sp[S.CLEAN] != 0.0:
        _measure_clean(q, qd, p_a, p_b, base, y)
        return
    y[Y.Q] = _quantise(q[0], sp[S.ENC])
    y[Y.Q + 1] = _quantise(q[1], sp[S.ENC + 1])
    y[Y.Q + 2] = q[2] + sp[S.POT] * z[Z.POT]
    for i in range(3):
        a = sp[S.ALPHA + i]
        raw = (y[Y.Q + i] - ss[SS.PREV + i]) * sp[S.INV_DT]
        ss[SS.VEL + i] = a * ss[SS.VEL + i] + (1.0 - a) * raw
        ss[SS.PREV + i] = y[Y.Q + i]
        y[Y.QD + i] = ss[SS.VEL + i]
        y[Y.PA + i] = p_a[i] + sp[S.PRESSURE] * z[Z.PA + i]
        y[Y.PB + i] = p_b[i] + sp[S.PRESSURE] * z[Z.PB + i]
    _mru(base, z, sp, ss, y)


def rng_pointers(rng: np.random.Generator) -> np.ndarray:
    """The raw pointers of ``rng``'s bit generator (state, next_uint64, next_uint32,
    next_double) as uint64 (4,), for :func:`bit_generator` inside compiled code. They stay
    valid while ``rng`` lives: the caller keeps it."""
    c = rng.bit_generator.ctypes

    def address(function: object) -> int:
        return ctypes.cast(function, ctypes.c_void_p).value

    return np.array(
        [c.state_address, address(c.next_uint64), address(c.next_uint32),
         address(c.next_double)], dtype=np.uint64,
    )  # fmt: skip


BitGenerator = types.NumPyRandomBitGeneratorType  # numba's type of a bit generator
_BIT_GENERATOR = BitGenerator("bit_generator")


@intrinsic
def bit_generator(typingctx, pointers, row):
    """``bit_generator(pointers, row)``: numba's view of the numpy bit generator whose
    :func:`rng_pointers` are ``pointers[row]`` (an (N, 4) uint64 array): what numba builds
    when a ``numpy.random.Generator`` is passed in, without the ~7 µs of unboxing one (read
    through ctypes) at every call. It fills numba's own struct model of a bit generator
    (``numba.np.random.generator_core``, the same members from numba 0.56 to 0.68);
    ``tests/test_sensors.py`` checks the draws against numpy's."""

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])

        def column(j: int):
            index = [args[1], context.get_constant(types.intp, j)]
            slot = cgutils.get_item_pointer(context, builder, array_type, array, index)
            return builder.load(slot)

        bits = cgutils.create_struct_proxy(_BIT_GENERATOR)(context, builder)
        bits.parent = context.get_constant_null(types.pyobject)
        bits.state_address = bits.state = column(0)
        bits.fnptr_next_uint64 = column(1)
        bits.fnptr_next_uint32 = column(2)
        bits.fnptr_next_double = column(3)
        bits.bit_generator = context.get_constant(types.uintp, 0)
        return bits._getvalue()

    return _BIT_GENERATOR(pointers, row), codegen


@kernel
def draw_noise(bits: BitGenerator, z: np.ndarray) -> None:
    """Fill ``z`` (N_NOISE,) with standard-normal draws from ``bits`` (a :func:`bit_generator`):
    numba's port of numpy's ziggurat on the generator's own state, so numpy's numbers, and the
    Python generator advances as if numpy had drawn them."""
    for j in range(z.size):
        z[j] = random_standard_normal(bits)
