"""Domain randomisation: per-episode plant and sensor parameters around the nominal ones.

The plant a controller meets differs from its nominal model as a real one would
(``env.randomize`` in the parameter file): payload mass, seal friction, effective bulk
modulus, valve flow gain and sensor noise, each drawn uniformly from its range with the
episode's own generator. The controller keeps the nominal model (:class:`Simulation` packs it
from the configuration), so randomisation is model mismatch, not a different nominal plant.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from heave_gym.config import Config, ConfigError
from heave_gym.hydraulics import HYD
from heave_gym.kinematics import MECH
from heave_gym.sensors import S

__all__ = ["Draw", "apply_draw", "check_ranges", "draw"]

_RANGES = ("payload", "friction_scale", "bulk_modulus_scale", "valve_gain_scale",
           "sensor_noise_scale")  # fmt: skip


class Draw(NamedTuple):
    """One episode's draw: payload in kg, the other entries factors on nominal values."""

    payload: float
    friction_scale: float
    bulk_modulus_scale: float
    valve_gain_scale: float
    sensor_noise_scale: float


def check_ranges(config: Config) -> None:
    """Each ``env.randomize`` range is [low, high] with 0 ≤ low ≤ high, or ConfigError."""
    for name in _RANGES:
        low, high = config.env.randomize[name]
        if not 0.0 <= low <= high:
            raise ConfigError(
                f"env.randomize.{name}: expected [low, high] with 0 <= low <= high, "
                f"got [{low}, {high}]"
            )


def draw(config: Config, rng: np.random.Generator) -> Draw:
    """A uniform draw from every range (the same number of draws whatever the ranges)."""
    u = rng.random(len(_RANGES))
    values = []
    for name, x in zip(_RANGES, u, strict=True):
        low, high = config.env.randomize[name]
        values.append(float(low + x * (high - low)))
    return Draw(*values)


def apply_draw(
    d: Draw, mech: np.ndarray, hyd: np.ndarray, sp: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Copies of one environment's nominal rows — mech (MECH_SIZE,), hyd (3, N_HYD),
    sp (N_SP,) — with the draw applied."""
    mech, hyd, sp = mech.copy(), hyd.copy(), sp.copy()
    mech[MECH.M_PAYLOAD] = d.payload
    hyd[:, [HYD.F_COULOMB, HYD.F_STRIBECK, HYD.VISCOUS]] *= d.friction_scale
    hyd[:, HYD.BETA] *= d.bulk_modulus_scale
    hyd[:, HYD.K_VALVE] *= d.valve_gain_scale
    sp[[S.POT, S.PRESSURE, S.MRU, S.MRU + 1, S.MRU + 2, S.MRU + 3]] *= d.sensor_noise_scale
    return mech, hyd, sp
