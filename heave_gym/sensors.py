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

Measurement vector ``y`` (length N_Y):

| index          | quantity                              | unit  |
|----------------|---------------------------------------|-------|
| Y_Q + 0, 1, 2  | q1, q2 (encoders), q3 (potentiometer) | rad, rad, m |
| Y_QD + 0, 1, 2 | velocity estimates of q1, q2, q3      | rad/s, rad/s, m/s |
| Y_PA + 0, 1, 2 | piston-side pressures p_A of cyl. 1-3 | Pa    |
| Y_PB + 0, 1, 2 | rod-side pressures p_B of cyl. 1-3    | Pa    |
| Y_H, Y_HD      | MRU heave h, heave rate ḣ             | m, m/s |
| Y_PHI, Y_PHID  | MRU pitch φ, pitch rate φ̇            | rad, rad/s |

Noise draws ``z`` (length N_NOISE): Z_POT potentiometer; Z_PA + i, Z_PB + i pressures;
Z_MRU + 0..3 for h, ḣ, φ, φ̇.

Sensor state ``ss`` (from :func:`init_sensor_state`, updated in place):

| index              | content                                                  |
|--------------------|----------------------------------------------------------|
| SS_PREV + 0, 1, 2  | previous measured q (for the difference)                 |
| SS_VEL + 0, 1, 2   | filtered velocity estimates                              |
| SS_HEAD            | ring-buffer slot written next (stored as a float)        |
| SS_RING + 4 k + j  | ring slot k = 0..latency, j: h, ḣ, φ, φ̇ as sampled       |

Packed parameters ``sp`` (from :func:`pack_sensors`): S_CLEAN (1.0 or 0.0), S_ENC + 0, 1 encoder
resolutions (rad), S_POT (m), S_PRESSURE (Pa), S_MRU + 0..3 noise std of h, ḣ, φ, φ̇, S_LATENCY
(ticks), S_ALPHA + 0..2 filter poles a, S_INV_DT (1/dt_ctrl).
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

__all__ = [
    "N_NOISE",
    "N_SP",
    "N_Y",
    "SS_HEAD",
    "SS_PREV",
    "SS_RING",
    "SS_VEL",
    "S_ALPHA",
    "S_CLEAN",
    "S_ENC",
    "S_INV_DT",
    "S_LATENCY",
    "S_MRU",
    "S_POT",
    "S_PRESSURE",
    "Y_H",
    "Y_HD",
    "Y_PA",
    "Y_PB",
    "Y_PHI",
    "Y_PHID",
    "Y_Q",
    "Y_QD",
    "Z_MRU",
    "Z_PA",
    "Z_PB",
    "Z_POT",
    "BitGenerator",
    "bit_generator",
    "draw_noise",
    "init_sensor_state",
    "measure",
    "pack_sensors",
    "rng_pointers",
]

Y_Q, Y_QD, Y_PA, Y_PB = 0, 3, 6, 9
Y_H, Y_HD, Y_PHI, Y_PHID = 12, 13, 14, 15
N_Y = 16

Z_POT, Z_PA, Z_PB, Z_MRU = 0, 1, 4, 7
N_NOISE = 11

S_CLEAN, S_ENC, S_POT, S_PRESSURE, S_MRU, S_LATENCY, S_ALPHA, S_INV_DT = 0, 1, 3, 4, 5, 9, 10, 13
N_SP = 14

SS_PREV, SS_VEL, SS_HEAD, SS_RING = 0, 3, 6, 7


def pack_sensors(config: Config) -> np.ndarray:
    """Packed sensor parameters (N_SP,) from ``config.sensors`` and ``config.sim.dt_ctrl``."""
    sens, dt = config.sensors, config.sim.dt_ctrl
    cutoff = np.asarray(sens.velocity_cutoff, dtype=np.float64)
    if np.any(cutoff >= 0.5 / dt):
        raise ConfigError(
            f"sensors.velocity_cutoff: {list(cutoff)} Hz must stay below the controller's "
            f"Nyquist frequency {0.5 / dt!r} Hz (sim.dt_ctrl = {dt!r} s)"
        )
    sp = np.zeros(N_SP)
    sp[S_CLEAN] = 1.0 if sens.clean else 0.0
    sp[S_ENC : S_ENC + 2] = sens.encoder_resolution
    sp[S_POT] = sens.potentiometer_noise
    sp[S_PRESSURE] = sens.pressure_noise
    sp[S_MRU : S_MRU + 4] = (
        sens.mru_heave_noise,
        sens.mru_heave_rate_noise,
        sens.mru_pitch_noise,
        sens.mru_pitch_rate_noise,
    )
    sp[S_LATENCY] = sens.mru_latency
    sp[S_ALPHA : S_ALPHA + 3] = np.exp(-2.0 * math.pi * cutoff * dt)
    sp[S_INV_DT] = 1.0 / dt
    return sp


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
    slots = int(sp[S_LATENCY]) + 1
    ss = np.zeros(SS_RING + 4 * slots)
    ss[SS_PREV] = _quantise(q0[0], sp[S_ENC])
    ss[SS_PREV + 1] = _quantise(q0[1], sp[S_ENC + 1])
    ss[SS_PREV + 2] = q0[2]
    ss[SS_VEL : SS_VEL + 3] = qd0
    ss[SS_RING:] = np.tile([base0[0], base0[1], base0[3], base0[4]], slots)
    return ss


@kernel
def _measure_clean(
    q: np.ndarray, qd: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, base: np.ndarray, y: np.ndarray
) -> None:
    """Exact values, true velocities, no latency."""
    for i in range(3):
        y[Y_Q + i] = q[i]
        y[Y_QD + i] = qd[i]
        y[Y_PA + i] = p_a[i]
        y[Y_PB + i] = p_b[i]
    y[Y_H], y[Y_HD], y[Y_PHI], y[Y_PHID] = base[0], base[1], base[3], base[4]


@kernel
def _mru(base: np.ndarray, z: np.ndarray, sp: np.ndarray, ss: np.ndarray, y: np.ndarray) -> None:
    """Write the noisy MRU sample into the ring and read the one ``latency`` ticks old."""
    head = int(ss[SS_HEAD])
    w = SS_RING + 4 * head
    ss[w] = base[0] + sp[S_MRU] * z[Z_MRU]
    ss[w + 1] = base[1] + sp[S_MRU + 1] * z[Z_MRU + 1]
    ss[w + 2] = base[3] + sp[S_MRU + 2] * z[Z_MRU + 2]
    ss[w + 3] = base[4] + sp[S_MRU + 3] * z[Z_MRU + 3]
    head += 1
    if head > int(sp[S_LATENCY]):
        head = 0
    r = SS_RING + 4 * head  # the oldest slot, overwritten next tick
    y[Y_H], y[Y_HD], y[Y_PHI], y[Y_PHID] = ss[r], ss[r + 1], ss[r + 2], ss[r + 3]
    ss[SS_HEAD] = head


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
    if sp[S_CLEAN] != 0.0:
        _measure_clean(q, qd, p_a, p_b, base, y)
        return
    y[Y_Q] = _quantise(q[0], sp[S_ENC])
    y[Y_Q + 1] = _quantise(q[1], sp[S_ENC + 1])
    y[Y_Q + 2] = q[2] + sp[S_POT] * z[Z_POT]
    for i in range(3):
        a = sp[S_ALPHA + i]
        raw = (y[Y_Q + i] - ss[SS_PREV + i]) * sp[S_INV_DT]
        ss[SS_VEL + i] = a * ss[SS_VEL + i] + (1.0 - a) * raw
        ss[SS_PREV + i] = y[Y_Q + i]
        y[Y_QD + i] = ss[SS_VEL + i]
        y[Y_PA + i] = p_a[i] + sp[S_PRESSURE] * z[Z_PA + i]
        y[Y_PB + i] = p_b[i] + sp[S_PRESSURE] * z[Z_PB + i]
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
