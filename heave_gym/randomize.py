"""Domain randomisation: per-episode plant and sensor parameters around the nominal ones.

The plant a controller meets differs from its nominal model as a real one would. Two boxes:

- the randomisation box ``env.randomize`` (``randomize=True``): payload mass, seal friction,
  effective bulk modulus, valve flow gain and sensor noise, the mismatch left after
  calibrating the model on the rig;
- the plausible box (``randomize="plausible"``): every leaf of the plant's sections
  (``manipulator``, ``hydraulics``, ``sensors``) whose ``plausible`` entry gives a range
  (:func:`plausible_box`), each drawn uniformly from it: what nobody can rule out for the rig.

Each is drawn with the episode's own generator. The controller keeps the nominal model
(:class:`~heave_gym.simulation.Simulation` packs it from the configuration), so
randomisation is model mismatch, not a different nominal plant.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from heave_gym.config import PLANT_SECTIONS, Config, ConfigError
from heave_gym.hydraulics import HYD
from heave_gym.kinematics import MECH
from heave_gym.plant import Plant
from heave_gym.sensors import S, pack_sensors

__all__ = ["BOXES", "Draw", "Factor", "apply_draw", "box_overrides", "check_plant_overrides",
           "check_ranges", "draw", "extreme_plants", "plant_rows", "plausible_box",
           "randomize_mode"]

#: the ``randomize`` argument's boxes: False none, True ``env.randomize``, "plausible" the
#: parameter file's plausible ranges
BOXES = (False, True, "plausible")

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


def randomize_mode(value: Any, where: str = "randomize") -> bool | str:
    """``value`` as one of :data:`BOXES` (``"on"``/``"off"`` too), or a ValueError naming
    ``where``."""
    words = {"on": True, "off": False, "plausible": "plausible"}
    if isinstance(value, str) and value in words:
        return words[value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise ValueError(f"{where}: expected True, False or 'plausible', got {value!r}")


@dataclass(frozen=True)
class Factor:
    """One uncertain leaf of the plausible box: ``key`` ranges from ``low`` to ``high``
    (each a number, or a tuple for a list leaf scaled as a whole); ``integer`` leaves round."""

    key: str
    low: float | tuple[float, ...]
    high: float | tuple[float, ...]
    integer: bool
    why: str

    def at(self, u: float) -> float | int | list[float]:
        """The leaf's value at ``u`` ∈ [0, 1] of its range (one ``u`` for every entry)."""
        if isinstance(self.low, tuple):
            return [lo + u * (hi - lo) for lo, hi in zip(self.low, self.high, strict=True)]
        value = self.low + u * (self.high - self.low)  # type: ignore[operator]
        return round(value) if self.integer else value


def plausible_box(config: Config) -> tuple[Factor, ...]:
    """The leaves of the plant's sections whose ``plausible`` entry gives a range or a scale,
    in the parameter file's order."""
    out = []
    for key, value in config.flat().items():
        spec = config.plausible(key) if key.partition(".")[0] in PLANT_SECTIONS else None
        if spec is None or "fixed" in spec:
            continue
        if "range" in spec:
            low, high = (float(v) for v in spec["range"])
        else:
            lo, hi = (float(v) for v in spec["scale"])
            low, high = ((tuple(v * f for v in value) if isinstance(value, tuple)
                          else value * f) for f in (lo, hi))  # fmt: skip
        integer = isinstance(value, int) and not isinstance(value, bool)
        out.append(Factor(key, low, high, integer, str(spec["why"])))
    return tuple(out)


def box_overrides(factors: Sequence[Factor], u: Sequence[float]) -> dict[str, Any]:
    """The plant overrides of the point ``u`` (one number in [0, 1] per factor)."""
    if len(u) != len(factors):
        raise ValueError(f"u: expected {len(factors)} numbers, one per factor, got {len(u)}")
    return {f.key: f.at(float(x)) for f, x in zip(factors, u, strict=True)}


def check_plant_overrides(overrides: Mapping[str, Any]) -> None:
    """ConfigError unless every key of ``overrides`` (dotted) names a plant section."""
    foreign = sorted(k for k in overrides if str(k).partition(".")[0] not in PLANT_SECTIONS)
    if foreign:
        raise ConfigError(f"{foreign[0]}: not a plant parameter (a plant override names a key "
                          f"of {', '.join(PLANT_SECTIONS)})")  # fmt: skip


def plant_rows(
    config: Config, overrides: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant rows — mech (MECH_SIZE,), hyd (3, N_HYD), sp (N_SP,) — of ``config`` with
    the plant ``overrides`` (keys of :data:`~heave_gym.config.PLANT_SECTIONS`)."""
    check_plant_overrides(overrides)
    plant = config.replace(overrides) if overrides else config
    rows = Plant(plant, 1)
    return rows.mech[0], rows.hyd[0], pack_sensors(plant)


def extreme_plants(
    config: Config, mode: bool | str, mech: np.ndarray, hyd: np.ndarray, sp: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The plant rows (mech, hyd) at the extremes a randomisation ``mode`` can draw, for the
    checks that must hold on every drawn plant (:func:`heave_gym.faults.check_plants`):
    the nominal rows ``mech``, ``hyd`` (``sp`` the sensors'); with True every corner of the
    ``env.randomize`` box; with "plausible" each factor alone at either end, and all of
    them at their lower ends and at their upper ends together."""
    plants = [(mech, hyd)]
    if mode == "plausible":
        box = plausible_box(config)
        for ends in ([0.0], [1.0]):
            plants.append(plant_rows(config, box_overrides(box, ends * len(box)))[:2])
            for f in box:
                plants.append(plant_rows(config, {f.key: f.at(ends[0])})[:2])
    elif mode:
        r = config.env.randomize
        for corner in np.ndindex(*(2,) * len(_RANGES)):
            d = Draw(*(r[name][k] for name, k in zip(_RANGES, corner, strict=True)))
            plants.append(apply_draw(d, mech, hyd, sp)[:2])
    return plants
