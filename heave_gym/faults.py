"""Faults: sensors, valves, hydraulics and the load going wrong during an episode.

A fault is a kind (table below, :data:`KINDS`), a target (which channel, joint, transducer or
cylinder), an onset time t₀ and a duration d (or permanent) in seconds of episode time, and a
magnitude m in the kind's unit. It is active on the controller ticks that start in
[t₀, t₀ + d), applied inside the compiled closed loop (:func:`heave_gym.core.advance_closed_loop`)
with no Python per tick, in four places of each tick:

1. at the tick's start (:func:`update`): which faults are active; on a change the plant's
   working rows (mechanics, hydraulics) are rebuilt from the episode's rows with the active
   plant faults applied (:func:`apply_rows`), and a spool that sticks stops;
2. before the sensors sample (:func:`before_measure`): what the encoders and the
   potentiometer see;
3. after the sensors (:func:`after_measure`): the pressure transducers and the motion
   reference unit (MRU) as the controller reads them;
4. after the controller (:func:`command`): the commands the valves receive.

Kinds, magnitudes m and what they do (σ a sensor's noise standard deviation, z the tick's own
standard-normal draw of that sensor, so a fault draws nothing and the noise stream stays
aligned):

| kind | target | m, unit | effect while active |
|---|---|---|---|
| ``mru_frozen`` | (all channels) | unused | h, ḣ, φ, φ̇ hold their values of the first faulty tick |
| ``mru_zero`` | (all channels) | unused | h, ḣ, φ, φ̇ read 0 (the MRU drops out) |
| ``mru_bias`` | ``h``, ``hd``, ``phi``, ``phid`` | m, m/s, rad, rad/s | the channel reads m more |
| ``mru_drift`` | ``h``, ``hd``, ``phi``, ``phid`` | unit/s | the channel reads m (t − t₀) more |
| ``mru_latency`` | (all channels) | ticks | the readings m ticks older (on top of the MRU's own) |
| ``mru_noise`` | (all channels) | 1 | extra noise m σ z on each channel (std (1 + m) σ) |
| ``encoder_stuck`` | joint 1, 2 | unused | holds its count of the first faulty tick |
| ``encoder_jump`` | joint 1, 2 | counts | the encoder reads m counts (m · resolution) more |
| ``potentiometer_noise`` | (joint 3) | m | extra noise m z on the telescope (std σ + m) |
| ``pressure_stuck`` | ``pA1`` … ``pB3`` | unused | holds its reading of the first faulty tick |
| ``pressure_offset`` | ``pA1`` … ``pB3`` | Pa | the transducer reads m more |
| ``pressure_open`` | ``pA1`` … ``pB3`` | unused | open circuit: the transducer reads 0 Pa |
| ``spool_stuck`` | cylinder 1, 2, 3 | unused | the spool stops where it is (ω_v = 0) |
| ``valve_gain_loss`` | cylinder 1, 2, 3 | 1 | the orifice gain K falls to (1 − m) K |
| ``valve_null_bias`` | cylinder 1, 2, 3 | 1 | the spool sees the command plus m (a null shift) |
| ``spool_slow`` | cylinder 1, 2, 3 | 1 | spool natural frequency m ω_v (damping ratio kept) |
| ``supply_drop`` | all, or cylinder 1-3 | 1 | p_S − p_T falls to (1 − m)(p_S − p_T) |
| ``air_in_oil`` | all, or cylinder 1-3 | 1 | the bulk modulus falls to (1 − m) β |
| ``leakage`` | cylinder 1, 2, 3 | m³/(s·Pa) | the internal leakage coefficient C_L rises by m |
| ``friction`` | all, or cylinder 1-3 | 1 | Coulomb, Stribeck and viscous friction times m |
| ``payload`` | (the tool point) | kg | payload mass changes by m (> 0 picked up, < 0 released) |

Bounds (:data:`_CHECKS`, what the loop runs in reasonable time): payload ±100 kg, friction
×0-10, leakage 0-1e-10 m³/(s·Pa), ``mru_bias`` and ``mru_drift`` ±10 channel units,
``pressure_offset`` ±5e7 Pa, ``mru_noise`` 0-1000, ``encoder_jump`` ±65 536 counts,
``potentiometer_noise`` 0-0.1 m, ``mru_latency`` 1-1000 ticks, the fractions within [0, 1];
onsets and durations at most :data:`MAX_TIME` (1 h), at most :data:`MAX_FAULTS` (16) faults
an episode. The parameter file's faults are checked when an environment is made, against
every plant its randomisation can draw (:func:`check_plants`), not at the episode that draws
them.

Plant faults (the hydraulics and the load) change the plant, never the controller's nominal
model. With ``sensors.clean`` the sensor faults still apply, to the exact readings.

A fault specification is a mapping ``{kind, target, onset, duration, magnitude}``
(:func:`parse`; ``duration`` absent or null: permanent; ``target`` where the kind has one,
defaulting to all where it may; ``magnitude`` where the kind uses one). An episode's faults
are the parameter file's ``faults.schedule``, or ``reset(options={"faults": [...]})``'s list,
plus ``faults.random.count`` faults drawn from the episode's own fault generator
(:func:`draw`: kind, target, onset, duration and magnitude uniform in the ranges of
``faults.random``), so the same seed gives the same faults in any process.

Compiled rows: each fault packs into a :data:`FAULT` row (:func:`pack`; ``fp``, one block
(K, N_FP) per environment), its state into a :data:`FAULT_STATE` row (``fs``).
"""

from __future__ import annotations

import math
import numbers
from collections import namedtuple
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from heave_gym._jit import kernel, tick
from heave_gym.config import Config, ConfigError
from heave_gym.hydraulics import HYD, fastest_mode
from heave_gym.kinematics import MECH
from heave_gym.layout import Layout, field
from heave_gym.sensors import S, Y, Z

__all__ = [
    "FAULT",
    "FAULT_STATE",
    "FP",
    "FS",
    "KINDS",
    "N_FP",
    "Fault",
    "K",
    "Kind",
    "active",
    "after_measure",
    "apply_rows",
    "before_measure",
    "check_config",
    "check_plant",
    "check_plants",
    "command",
    "draw",
    "episode_faults",
    "init_state",
    "pack",
    "parse",
    "ring_slots",
    "update",
]


class Kind(NamedTuple):
    """A fault kind: its number in the compiled rows, its part, its targets (names, in the
    order of their index; empty: none; ``all`` first: may apply to all) and the unit of its
    magnitude (empty: it takes none)."""

    code: int
    part: str
    targets: tuple[str, ...]
    unit: str


_CHANNELS = ("h", "hd", "phi", "phid")
_TRANSDUCERS = ("pA1", "pA2", "pA3", "pB1", "pB2", "pB3")
_CYLINDERS = ("1", "2", "3")
_ALL = ("all", *_CYLINDERS)
_PER_CHANNEL = ("mru_bias", "mru_drift")  # random ranges: the largest |m| of each channel

KINDS: dict[str, Kind] = {
    name: Kind(code, part, targets, unit)
    for code, (name, part, targets, unit) in enumerate([
        ("mru_frozen", "sensor", (), ""),
        ("mru_zero", "sensor", (), ""),
        ("mru_bias", "sensor", _CHANNELS, "channel unit"),
        ("mru_drift", "sensor", _CHANNELS, "channel unit/s"),
        ("mru_latency", "sensor", (), "ticks"),
        ("mru_noise", "sensor", (), "1"),
        ("encoder_stuck", "sensor", ("1", "2"), ""),
        ("encoder_jump", "sensor", ("1", "2"), "counts"),
        ("potentiometer_noise", "sensor", (), "m"),
        ("pressure_stuck", "sensor", _TRANSDUCERS, ""),
        ("pressure_offset", "sensor", _TRANSDUCERS, "Pa"),
        ("pressure_open", "sensor", _TRANSDUCERS, ""),
        ("spool_stuck", "actuator", _CYLINDERS, ""),
        ("valve_gain_loss", "actuator", _CYLINDERS, "1"),
        ("valve_null_bias", "actuator", _CYLINDERS, "1"),
        ("spool_slow", "actuator", _CYLINDERS, "1"),
        ("supply_drop", "hydraulics", _ALL, "1"),
        ("air_in_oil", "hydraulics", _ALL, "1"),
        ("leakage", "hydraulics", _CYLINDERS, "m^3/(s Pa)"),
        ("friction", "hydraulics", _ALL, "1"),
        ("payload", "load", (), "kg"),
    ], start=1)
}  # fmt: skip
#: the kinds' codes as constants the compiled code reads: ``K.MRU_FROZEN``, ...
K = namedtuple("FaultCodes", [n.upper() for n in KINDS])(*(k.code for k in KINDS.values()))
#: magnitude bounds (low, high, high included): what the loop can run in reasonable time
#: (a 100 kg payload step or a 1e-10 m³/(s·Pa) leak takes a few physics steps a tick)
_CHECKS: dict[str, tuple[float, float, bool]] = {
    "mru_bias": (-10.0, 10.0, True),
    "mru_drift": (-10.0, 10.0, True),
    "mru_latency": (1.0, 1000.0, True),
    "mru_noise": (0.0, 1000.0, True),
    "encoder_jump": (-65536.0, 65536.0, True),
    "potentiometer_noise": (0.0, 0.1, True),
    "pressure_offset": (-5.0e7, 5.0e7, True),
    "valve_gain_loss": (0.0, 1.0, True),
    "valve_null_bias": (-1.0, 1.0, True),
    "spool_slow": (1e-3, 1.0, True),
    "supply_drop": (0.0, 1.0, False),
    "air_in_oil": (0.0, 1.0, False),
    "leakage": (0.0, 1.0e-10, True),
    "friction": (0.0, 10.0, True),
    "payload": (-100.0, 100.0, True),
}
_PLANT_KINDS = ("payload", "leakage", "friction")  # what check_plant checks
MAX_FAULTS = 16  #: the most faults an episode has (its schedule or list, and random draws)
MAX_TIME = 3600.0  #: s: the latest onset and the longest duration (the longest episode)

FAULT = Layout("fault", "FP", "A fault (one row per fault slot of an environment)", [
    field("KIND", "1", "the kind's code (heave_gym.faults.KINDS; 0: an empty slot)"),
    field("TARGET", "1", "the target's index (−1: all)"),
    field("ONSET", "s", "onset t₀, episode time"),
    field("END", "s", "t₀ + duration (inf: permanent)"),
    field("MAG", "kind's unit", "magnitude m"),
])  # fmt: skip
FP = FAULT.index
N_FP = FAULT.size

FAULT_STATE = Layout("fs", "FS", "A fault's state (one row per fault slot)", [
    field("ACTIVE", "1", "0 off, 1 on since this tick (the held values are taken), 2 on"),
    field("HELD", "sensor units", "the readings a stuck or frozen sensor holds", size=4),
    field("HEAD", "1", "mru_latency's ring slot written next (stored as a float)"),
], tail="mru_latency's ring of (h, ḣ, φ, φ̇) follows, m + 1 slots of 4.")  # fmt: skip
FS = FAULT_STATE.index


class Fault(NamedTuple):
    """A checked fault specification (times in s, the magnitude in the kind's unit)."""

    kind: str
    target: str | None
    onset: float
    duration: float | None  # None: permanent
    magnitude: float | None

    def as_dict(self) -> dict[str, Any]:
        """The specification as :func:`parse` takes it (info dicts, result files)."""
        return self._asdict()

    def row(self) -> np.ndarray:
        """The :data:`FAULT` row."""
        kind = KINDS[self.kind]
        target = -1 if self.target in (None, "all") else kind.targets.index(self.target)
        if kind.targets and kind.targets[0] == "all" and target > 0:
            target -= 1
        end = math.inf if self.duration is None else self.onset + self.duration
        return np.array([kind.code, target, self.onset, end, self.magnitude or 0.0])


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where}: expected a number, got {_short(value)}")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        number = math.inf
    if not math.isfinite(number):
        raise ConfigError(f"{where}: expected a finite number, got {_short(value)}")
    return number


def _short(value: Any) -> str:
    """``value``'s repr, cut to a readable length."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"


def _time(where: str, value: Any, positive: bool) -> float:
    """An onset (>= 0) or a duration (> 0), at most :data:`MAX_TIME`, or ConfigError."""
    t = _number(where, value)
    if not (t > 0.0 if positive else t >= 0.0) or t > MAX_TIME:
        what = "> 0 s (absent: permanent)" if positive else ">= 0 s"
        raise ConfigError(f"{where}: expected {what} and at most {MAX_TIME:g} s, got {t:g}")
    return t


def parse(spec: Mapping[str, Any] | Fault, where: str = "fault") -> Fault:
    """A :class:`Fault` from a mapping, or ConfigError naming ``where`` and the field."""
    if isinstance(spec, Fault):
        spec = spec.as_dict()
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: expected a mapping {{kind, target, onset, duration, "
                          f"magnitude}}, got {_short(spec)}")  # fmt: skip
    unknown = sorted(repr(k) for k in spec if not (isinstance(k, str) and k in Fault._fields))
    if unknown:
        raise ConfigError(f"{where}: unknown fields {', '.join(unknown)}; known: "
                          f"{', '.join(Fault._fields)}")  # fmt: skip
    name = spec.get("kind")
    if not isinstance(name, str) or name not in KINDS:
        raise ConfigError(f"{where}.kind: {_short(name)} is not one of {', '.join(KINDS)}")
    target = _target(where, name, spec.get("target"))
    onset = _time(f"{where}.onset", spec.get("onset", 0.0), positive=False)
    duration = spec.get("duration")
    if duration is not None:
        duration = _time(f"{where}.duration", duration, positive=True)
    magnitude = spec.get("magnitude")
    if not KINDS[name].unit:
        if magnitude is not None:
            raise ConfigError(f"{where}.magnitude: kind {name} takes none, got {magnitude!r}")
    else:
        if magnitude is None:
            raise ConfigError(f"{where}.magnitude: kind {name} needs one ({KINDS[name].unit})")
        magnitude = _check_magnitude(f"{where}.magnitude", name, magnitude)
    return Fault(name, target, onset, duration, magnitude)


def _target(where: str, name: str, given: Any) -> str | None:
    """The checked target of a fault of kind ``name`` (its default where it may have one)."""
    targets = KINDS[name].targets
    if not targets:
        if given is not None:
            raise ConfigError(f"{where}.target: kind {name} takes no target, got {given!r}")
        return None
    if (given is not None and not isinstance(given, str | int)) or isinstance(given, bool):
        raise ConfigError(f"{where}.target: {_short(given)} is not one of {', '.join(targets)} "
                          f"(kind {name})")  # fmt: skip
    target = ("all" if targets[0] == "all" else None) if given is None else str(given)
    if target not in targets:
        raise ConfigError(f"{where}.target: {_short(given)} is not one of {', '.join(targets)} "
                          f"(kind {name})")  # fmt: skip
    return target


def _check_magnitude(where: str, name: str, value: Any) -> float:
    m = _number(where, value)
    if name in ("mru_latency", "encoder_jump") and not m.is_integer():
        raise ConfigError(f"{where}: kind {name} takes a whole number, got {m}")
    if name in _CHECKS:
        low, high, closed = _CHECKS[name]
        if not (low <= m and (m <= high if closed else m < high)):
            bracket = "]" if closed else ")"
            raise ConfigError(f"{where}: {m} out of [{low}, {high}{bracket} for kind {name}")
    return m


def smallest_step(config: Config) -> float:
    """The smallest physics step of ``config``'s stepping, s: ``sim.dt_min`` (adaptive),
    ``sim.dt_phys`` (fixed)."""
    sim = config.sim
    return float(sim.dt_min if sim.stepping == "adaptive" else sim.dt_phys)


def check_plant(
    faults: Sequence[Fault], mech: np.ndarray, hyd: np.ndarray, config: Config,
    where: str = "faults",
) -> None:  # fmt: skip
    """Each plant fault keeps one environment's plant (rows ``mech``, ``hyd``) valid: a
    released payload no heavier than the payload, and more leakage or friction still
    explicit-stable at the smallest step the integrator may take (every |λ| dt of
    :func:`heave_gym.hydraulics.eigenvalue_bounds` below 2, dt = ``sim.dt_min`` with adaptive
    stepping, ``sim.dt_phys`` with fixed; the other kinds only slow the plant down). Else
    ConfigError naming the fault (``where[j]``)."""
    dt, masses = smallest_step(config), config.hydraulics.check.min_reflected_mass
    for j, f in enumerate(faults):
        if f.kind == "payload" and mech[MECH.M_PAYLOAD] + f.magnitude < 0.0:
            raise ConfigError(f"{where}[{j}].magnitude: releases {-f.magnitude} kg of a "
                              f"{mech[MECH.M_PAYLOAD]} kg payload")  # fmt: skip
        if f.kind not in ("leakage", "friction"):
            continue
        m2, h2 = mech.copy(), hyd.copy()
        _apply_one(f.row(), m2, h2)
        for i in range(3):
            mode, lam = fastest_mode(h2[i], masses[i])
            if lam * dt >= 2.0:
                raise ConfigError(
                    f"{where}[{j}].magnitude: {f.magnitude} ({f.kind}) makes cylinder {i + 1}'s "
                    f"{mode} mode explicit-unstable at {dt:.3g} s ({lam * dt:.2f} >= 2)"
                )


def check_plants(
    config: Config, plants: Callable[[], Sequence[tuple[np.ndarray, np.ndarray]]]
) -> None:
    """The parameter file's plant faults — its schedule's, and the random draws' extremes
    (the largest release of payload, the most leakage and friction) — keep every plant of
    ``plants()`` (rows (mech, hyd): the extremes the environment's randomisation can draw,
    asked for only when there are plant faults) valid (:func:`check_plant`), or ConfigError
    naming the parameter. Checked at ``make``, not at the episode that draws the fault."""
    schedule = check_config(config)
    r = config.faults.random
    extremes: list[tuple[str, Fault]] = []
    kinds = _kinds(r.kinds) if r.count else []
    if "payload" in kinds:
        extremes.append(("payload", Fault("payload", None, 0.0, None, r.magnitude.payload[0])))
    for name in ("leakage", "friction"):
        if name in kinds:
            for target in KINDS[name].targets:
                extremes.append((name, Fault(name, target, 0.0, None, r.magnitude[name][1])))
    if not (extremes or any(f.kind in _PLANT_KINDS for f in schedule)):
        return
    for mech, hyd in plants():
        check_plant(schedule, mech, hyd, config, "faults.schedule")
        for name, f in extremes:
            try:
                check_plant([f], mech, hyd, config)
            except ConfigError as exc:
                why = str(exc).partition(": ")[2]
                raise ConfigError(f"faults.random.magnitude.{name}: {why}, on a plant the "
                                  "randomisation can draw") from None  # fmt: skip


def draw(config: Config, rng: np.random.Generator) -> list[Fault]:
    """``faults.random.count`` faults drawn from ``rng``: each a kind of ``faults.random.kinds``
    (uniform), a target (uniform), an onset in ``faults.random.onset``, permanent with
    probability ``faults.random.permanent`` else a duration in ``faults.random.duration``, and
    a magnitude in the kind's range ``faults.random.magnitude.<kind>`` (for ``mru_bias`` and
    ``mru_drift`` a largest |m| per channel, the sign drawn). The same number of draws per
    fault whatever the kind."""
    r = config.faults.random
    names = _kinds(r.kinds)
    out = []
    for _ in range(r.count):
        u = rng.random(6)
        name = names[min(int(u[0] * len(names)), len(names) - 1)]
        kind = KINDS[name]
        targets = kind.targets
        target = targets[min(int(u[1] * len(targets)), len(targets) - 1)] if targets else None
        onset = r.onset[0] + u[2] * (r.onset[1] - r.onset[0])
        duration = None if u[3] < r.permanent else (
            r.duration[0] + u[4] * (r.duration[1] - r.duration[0]))  # fmt: skip
        magnitude = None
        if name in _PER_CHANNEL:  # a largest |m| per channel, the sign drawn
            magnitude = (2.0 * u[5] - 1.0) * r.magnitude[name][_CHANNELS.index(target)]
        elif kind.unit:
            low, high = r.magnitude[name]
            magnitude = low + u[5] * (high - low)
            if name in ("mru_latency", "encoder_jump"):
                magnitude = float(round(magnitude))
        out.append(parse(Fault(name, target, onset, duration, magnitude), "faults.random"))
    return out


def _kinds(text: str) -> list[str]:
    if text.strip() == "all":
        return list(KINDS)
    names = [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if n not in KINDS:
            raise ConfigError(f"faults.random.kinds: {n!r} is not one of all, {', '.join(KINDS)}")
    if not names:
        raise ConfigError("faults.random.kinds: expected 'all' or a comma-separated list")
    return names


def check_config(config: Config) -> list[Fault]:
    """The parameter file's ``faults.schedule``, checked, and its random draw's settings."""
    r = config.faults.random
    _kinds(r.kinds)
    if len(config.faults.schedule) + r.count > MAX_FAULTS:
        raise ConfigError(f"faults.schedule: {len(config.faults.schedule)} faults and "
                          f"faults.random.count {r.count}: at most {MAX_FAULTS} an episode")
    for key, positive in (("onset", False), ("duration", True)):
        for end in r[key]:
            _time(f"faults.random.{key}", end, positive)
    for key in ("onset", "duration"):
        low, high = r[key]
        if not 0.0 <= low <= high:
            raise ConfigError(f"faults.random.{key}: expected [low, high] with 0 <= low <= high,"
                              f" got [{low}, {high}]")  # fmt: skip
    for name in r.magnitude:
        values = r.magnitude[name]
        if name in _PER_CHANNEL:
            for c, value in zip(_CHANNELS, values, strict=True):
                if value < 0.0:
                    raise ConfigError(f"faults.random.magnitude.{name}: the largest |m| of "
                                      f"{c} must be >= 0, got {value}")  # fmt: skip
                _check_magnitude(f"faults.random.magnitude.{name} ({c})", name, value)
            continue
        if not values[0] <= values[1]:
            raise ConfigError(f"faults.random.magnitude.{name}: expected [low, high] with "
                              f"low <= high, got {list(values)}")  # fmt: skip
        for bound, value in zip(("low", "high"), values, strict=True):
            _check_magnitude(f"faults.random.magnitude.{name} ({bound})", name, value)
    return [parse(s, f"faults.schedule[{j}]") for j, s in enumerate(config.faults.schedule)]


def episode_faults(
    config: Config,
    rng: np.random.Generator,
    given: Sequence[Mapping[str, Any]] | None = None,
    where: str = "faults",
) -> list[Fault]:
    """An episode's faults: ``given`` (e.g. ``reset``'s ``options["faults"]``, checked, naming
    ``where``) or else the parameter file's schedule and ``faults.random.count`` draws from
    ``rng`` (the episode's fault generator)."""
    if given is not None:
        if isinstance(given, Mapping | str) or not isinstance(given, Sequence):
            raise ConfigError(f"{where}: expected a list of fault mappings, got {_short(given)}")
        if len(given) > MAX_FAULTS:
            raise ConfigError(f"{where}: {len(given)} faults, at most {MAX_FAULTS} an episode")
        return [parse(s, f"{where}[{j}]") for j, s in enumerate(given)]
    return check_config(config) + draw(config, rng)


def ring_slots(faults: Sequence[Fault]) -> int:
    """The ring slots the longest ``mru_latency`` needs (m + 1; 0 when there is none)."""
    return max((int(f.magnitude) + 1 for f in faults if f.kind == "mru_latency"), default=0)


def pack(faults: Sequence[Fault], slots: int) -> np.ndarray:
    """The :data:`FAULT` rows (slots, N_FP) of ``faults`` (empty slots after them)."""
    rows = np.zeros((slots, N_FP))
    for j, f in enumerate(faults):
        rows[j] = f.row()
    return rows


def init_state(fs: np.ndarray, base0: Sequence[float]) -> None:
    """Fault state rows (slots, ·) before the first tick: all off, each latency ring filled
    with the MRU's (h, ḣ, φ, φ̇) of ``base0`` = (h, ḣ, ḧ, φ, φ̇, φ̈)."""
    fs[:] = 0.0
    slots = (fs.shape[1] - FS.HEAD - 1) // 4
    fs[:, FS.HEAD + 1 :] = np.tile([base0[0], base0[1], base0[3], base0[4]], slots)


def active(fp: np.ndarray, fs: np.ndarray) -> np.ndarray:
    """Which slots hold an active fault (slots,) bool."""
    return (fp[:, FP.KIND] > 0) & (fs[:, FS.ACTIVE] > 0)


# --- compiled: applied by the closed loop every tick ------------------------------------------


@kernel
def _scale_spool(row: np.ndarray, factor: float) -> None:
    row[HYD.SPOOL_W2] *= factor * factor
    row[HYD.SPOOL_2ZW] *= factor


@kernel
def _apply_one(f: np.ndarray, mech: np.ndarray, hyd: np.ndarray) -> None:
    """One plant fault's change of the working rows mech (MECH_SIZE,) and hyd (3, N_HYD)."""
    kind, m = int(f[FP.KIND]), f[FP.MAG]
    if kind == K.PAYLOAD:
        mech[MECH.M_PAYLOAD] += m
        return
    first, last = int(f[FP.TARGET]), int(f[FP.TARGET]) + 1
    if first < 0:
        first, last = 0, 3
    for i in range(first, last):
        row = hyd[i]
        if kind == K.SPOOL_STUCK:
            row[HYD.SPOOL_W2] = 0.0
            row[HYD.SPOOL_2ZW] = 0.0
        elif kind == K.VALVE_GAIN_LOSS:
            row[HYD.K_VALVE] *= 1.0 - m
        elif kind == K.SPOOL_SLOW:
            _scale_spool(row, m)
        elif kind == K.SUPPLY_DROP:
            row[HYD.P_SUPPLY] = row[HYD.P_TANK] + (1.0 - m) * (row[HYD.P_SUPPLY] - row[HYD.P_TANK])
        elif kind == K.AIR_IN_OIL:
            row[HYD.BETA] *= 1.0 - m
        elif kind == K.LEAKAGE:
            row[HYD.LEAK] += m
        elif kind == K.FRICTION:
            row[HYD.F_COULOMB] *= m
            row[HYD.F_STRIBECK] *= m
            row[HYD.VISCOUS] *= m


@kernel
def _is_row_kind(kind: int) -> bool:
    """A fault of the plant's rows: the valves' spool and orifice, the hydraulics, the load."""
    return kind >= K.SPOOL_STUCK and kind != K.VALVE_NULL_BIAS


@tick
def update(
    fp: np.ndarray, fs: np.ndarray, t: float, half: float, x: np.ndarray, spool_rate: int
) -> bool:
    """Mark the faults active on the tick starting at ``t`` (s; a fault covers the ticks that
    start in [t₀, t₀ + d), ``half`` a half tick absorbing the rounding of t). True when a
    plant fault started or cleared (the working rows need :func:`apply_rows`). A spool that
    sticks stops: its velocity in the plant state ``x`` is zeroed (``spool_rate``: where
    those velocities start in ``x``, ``heave_gym.core.X.SD``; the core owns that layout)."""
    changed = False
    for j in range(fp.shape[0]):
        kind = int(fp[j, FP.KIND])
        if kind == 0:
            continue
        on = fp[j, FP.ONSET] - half < t < fp[j, FP.END] - half
        was = fs[j, FS.ACTIVE] > 0.0
        if on and not was:
            fs[j, FS.ACTIVE] = 1.0
            if kind == K.SPOOL_STUCK:
                x[spool_rate + int(fp[j, FP.TARGET])] = 0.0
        elif on:
            fs[j, FS.ACTIVE] = 2.0
        elif was:
            fs[j, FS.ACTIVE] = 0.0
        if on != was and _is_row_kind(kind):
            changed = True
    return changed


@tick
def apply_rows(
    fp: np.ndarray, fs: np.ndarray, mech: np.ndarray, hyd: np.ndarray,
    mech_w: np.ndarray, hyd_w: np.ndarray,
) -> None:  # fmt: skip
    """The working rows ``mech_w``, ``hyd_w``: the episode's ``mech``, ``hyd`` with every
    active plant fault applied, in slot order."""
    for i in range(mech.shape[0]):  # loops: a slice assignment compiles a shape check's message
        mech_w[i] = mech[i]
    for r in range(hyd.shape[0]):
        for i in range(hyd.shape[1]):
            hyd_w[r, i] = hyd[r, i]
    for j in range(fp.shape[0]):
        if fs[j, FS.ACTIVE] > 0.0 and _is_row_kind(int(fp[j, FP.KIND])):
            _apply_one(fp[j], mech_w, hyd_w)


@tick
def before_measure(
    fp: np.ndarray, fs: np.ndarray, q: np.ndarray, z: np.ndarray, sp: np.ndarray
) -> None:
    """The encoder and potentiometer faults on ``q`` (3,), the true joint positions the
    sensors are about to sample (a copy)."""
    for j in range(fp.shape[0]):
        state = fs[j, FS.ACTIVE]
        if state == 0.0:
            continue
        kind, i, m = int(fp[j, FP.KIND]), int(fp[j, FP.TARGET]), fp[j, FP.MAG]
        if kind == K.ENCODER_STUCK:
            if state == 1.0:
                fs[j, FS.HELD] = q[i]
            q[i] = fs[j, FS.HELD]
        elif kind == K.ENCODER_JUMP:
            q[i] += m * sp[S.ENC + i]
        elif kind == K.POTENTIOMETER_NOISE:
            q[2] += m * z[Z.POT]


@tick
def after_measure(
    fp: np.ndarray, fs: np.ndarray, t: float, y: np.ndarray, z: np.ndarray, sp: np.ndarray
) -> None:
    """The pressure-transducer and MRU faults on the measurement ``y``, in slot order; every
    latency fault's ring takes the MRU's readings, active or not."""
    for j in range(fp.shape[0]):
        kind = int(fp[j, FP.KIND])
        if kind == K.MRU_LATENCY:
            _delay(fs[j], int(fp[j, FP.MAG]), y)
        if fs[j, FS.ACTIVE] == 0.0 or kind == 0:
            continue
        if K.PRESSURE_STUCK <= kind <= K.PRESSURE_OPEN:
            _pressure(kind, fp[j], fs[j], y)
        elif kind <= K.MRU_NOISE:
            _mru(kind, fp[j], fs[j], t, y, z, sp)


@kernel
def _mru(
    kind: int, f: np.ndarray, fs: np.ndarray, t: float, y: np.ndarray, z: np.ndarray,
    sp: np.ndarray,
) -> None:  # fmt: skip
    """One active MRU fault on the readings y[H], y[HD], y[PHI], y[PHID]."""
    i, m = int(f[FP.TARGET]), f[FP.MAG]
    if kind == K.MRU_FROZEN:
        for c in range(4):
            if fs[FS.ACTIVE] == 1.0:
                fs[FS.HELD + c] = y[Y.H + c]
            y[Y.H + c] = fs[FS.HELD + c]
    elif kind == K.MRU_ZERO:
        for c in range(4):
            y[Y.H + c] = 0.0
    elif kind == K.MRU_BIAS:
        y[Y.H + i] += m
    elif kind == K.MRU_DRIFT:
        y[Y.H + i] += m * (t - f[FP.ONSET])
    elif kind == K.MRU_LATENCY:
        r = FS.HEAD + 1 + 4 * int(fs[FS.HEAD])  # the oldest slot: written m ticks ago
        for c in range(4):
            y[Y.H + c] = fs[r + c]
    elif kind == K.MRU_NOISE:
        for c in range(4):
            y[Y.H + c] += m * sp[S.MRU + c] * z[Z.MRU + c]


@kernel
def _pressure(kind: int, f: np.ndarray, fs: np.ndarray, y: np.ndarray) -> None:
    """One active pressure-transducer fault (transducers pA1-pA3, pB1-pB3: y[PA + i])."""
    i = Y.PA + int(f[FP.TARGET])
    if kind == K.PRESSURE_STUCK:
        if fs[FS.ACTIVE] == 1.0:
            fs[FS.HELD] = y[i]
        y[i] = fs[FS.HELD]
    elif kind == K.PRESSURE_OFFSET:
        y[i] += f[FP.MAG]
    elif kind == K.PRESSURE_OPEN:
        y[i] = 0.0


@kernel
def _delay(fs: np.ndarray, m: int, y: np.ndarray) -> None:
    """Write the MRU's readings into the ring's slot ``HEAD`` and step it on (m + 1 slots):
    the slot at the new head was written m ticks ago."""
    head = int(fs[FS.HEAD])
    w = FS.HEAD + 1 + 4 * head
    for c in range(4):
        fs[w + c] = y[Y.H + c]
    head += 1
    if head > m:
        head = 0
    fs[FS.HEAD] = head


@tick
def command(fp: np.ndarray, fs: np.ndarray, u: np.ndarray, u_valve: np.ndarray) -> None:
    """The commands the valves receive, ``u_valve`` (3,): the controller's ``u`` plus each
    active null bias."""
    for i in range(3):
        u_valve[i] = u[i]
    for j in range(fp.shape[0]):
        if fs[j, FS.ACTIVE] > 0.0 and int(fp[j, FP.KIND]) == K.VALVE_NULL_BIAS:
            u_valve[int(fp[j, FP.TARGET])] += fp[j, FP.MAG]
