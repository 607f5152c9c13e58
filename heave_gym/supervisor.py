"""A fault-aware option of the paper's controller: a supervisor that detects faults from the
sensor signals alone and reacts safely (registered as ``"supervised"``).

Each controller tick the supervisor checks what a real controller can check, without any
knowledge of the simulated faults (:mod:`heave_gym.faults`):

- **MRU frozen** (bit 1): the four MRU readings h, ḣ, φ, φ̇ repeat bit for bit for
  ``supervisor.mru_frozen`` ticks (a noisy MRU never repeats a frame; a dead one, frozen or
  reading zeros, does). Checked only when the MRU's heave has noise
  (``sensors.mru_heave_noise`` > 0, not ``sensors.clean``).
- **MRU jump** (bit 2): a position that disagrees with its own rate. Per channel (heave,
  pitch) an observer integrates the rate, ĥ⁻ = ĥ + dt ḣ, and follows the position slowly,
  ĥ = ĥ⁻ + L ν with the innovation ν = h − ĥ⁻ and L = dt / ``supervisor.mru_observer``;
  ν low-passed, ν̄ = (1 − β) ν̄ + β ν with β = dt / ``supervisor.mru_filter``, beyond
  ``supervisor.mru_jump`` is an alarm (a step of the position, or a drift faster than the
  level over the observer's time constant; a slower drift passes).
- **Pressure out of range** (bit 4): a transducer reading outside ``supervisor.pressure_range``
  (an open circuit reads 0 Pa; a chamber never goes below the anti-cavitation floor).
- **Pressure frozen** (bit 8): a transducer reading repeats bit for bit for
  ``supervisor.pressure_frozen`` ticks (checked when the transducers have noise).
- **Valve not responding** (bit 16): per cylinder, the leaky integral of the velocity
  tracking error, E_i = a E_i + dt (v_ref,i − C_ii q̃̇_i) with a = exp(−dt /
  ``supervisor.valve_window``) (a cylinder-length error, m), beyond ``supervisor.valve_error``:
  the valve does not move the piston as commanded (a stuck or slow spool, lost gain), or the
  joint's sensor does not see it move (a stuck encoder).

and reacts, for ``supervisor.hold_time`` after its detector last fired (a transient fault
clears, a lasting one fires again):

- a pressure alarm: the controller acts on the transducer's last good reading (the
  feed-forward's pressure, (21)-(22)); compensation goes on;
- an MRU jump: dead reckoning of that channel, the observer's integral of the MRU's rate in
  place of its position (the observer's correction stopped, so the alarm stands while the
  position disagrees), for ``supervisor.reckon_time`` at most; then the observer restarts
  on the position. An innovation that goes on growing under dead reckoning, by the alarm
  level beyond where it settled (5 τ_f), is taken for the rate's fault: the pose is then
  held as for a frozen MRU;
- a frozen MRU: the arm is brought to its start pose and held there from the joint sensors,
  q̇_ref = k_h (q_hold − q̃) in place of (13) (k_h = ``supervisor.hold_gain``; q_hold the
  start pose, which compensates the base at its mean position: the tool then rides the
  waves as with the valves closed; the observers follow the position and look for no jump
  until the hold ends);
- a valve alarm: that joint is locked, its valve command ramped to zero over
  ``supervisor.ramp_time``, and the other two joints, the redundancy of the arm, do the
  task alone: (12)-(13) with each joint's W⁻¹ entry and null-space motion scaled by its
  valve's factor r_i (1 open, 0 closed; so the task passes smoothly to the other two joints
  and back); the pose is held when two valves are shut, or when one is and a free joint
  comes within ``supervisor.limit_margin`` of its limits (two joints have no null space to
  keep clear of them). A reopening valve restarts its integral from zero; each new lock of
  the same joint lasts twice the one before (a lasting fault is retried ever less often).
  A joint near its limits raises no valve alarm (at an end stop a piston does not follow).

Everything else is the paper's controller (:func:`heave_gym.controller.classical_step`), the
same numbers bit for bit while no detector fires. The state row carries
:data:`heave_gym.controllers.ALARM_REPORT` (an alarm is raised when a detector fires while
no reaction stands), from which the evaluation counts alarms, false alarms and detection
delays.
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym._jit import kernel
from heave_gym.controller import (
    CLASSICAL,
    CONTROLLER,
    CONTROLLER_STATE,
    CP,
    CS,
    actuator,
    scaled_joint_reference,
    start_state,
    task_command,
)
from heave_gym.controllers import ALARM_REPORT, Controller, Start, compiled, register
from heave_gym.dynamics import cylinder_geometry
from heave_gym.layout import Layout, field
from heave_gym.sensors import MEASUREMENT, Y

__all__ = ["SUPERVISED", "SUPERVISOR", "SUPERVISOR_STATE", "SV", "SVS", "supervised_step"]

_S = "supervisor."
N_Y = MEASUREMENT.size

#: the detectors' bits in ALARM_ON
MRU_FROZEN, MRU_JUMP, PRESSURE_RANGE, PRESSURE_FROZEN, VALVE = 1, 2, 4, 8, 16


def _noise(key: str) -> object:
    return lambda c: 0.0 if c.sensors.clean else float(c[key])


SUPERVISOR = Layout("sv", "SV", "Supervised controller parameters (the paper's, then its own)", [
    *CONTROLLER.fields,
    field("MRU_FROZEN", "ticks", "identical MRU frames that make it frozen", _S + "mru_frozen"),
    field("MRU_NOISE", "m", "the MRU's heave noise, 0 when clean (the frozen check needs it)",
          "sensors.clean", "sensors.mru_heave_noise", value=_noise("sensors.mru_heave_noise")),
    field("GAIN", "1", "observer gain L = dt_ctrl / τ_o", _S + "mru_observer", "sim.dt_ctrl",
          value=lambda c: c.sim.dt_ctrl / c.supervisor.mru_observer),
    field("FGAIN", "1", "innovation filter gain β = dt_ctrl / τ_f", _S + "mru_filter",
          "sim.dt_ctrl", value=lambda c: c.sim.dt_ctrl / c.supervisor.mru_filter),
    field("JUMP", "m, rad", "alarm level of the filtered innovation ν̄ (heave, pitch)",
          _S + "mru_jump", size=2),
    field("SETTLE", "s", "ν̄'s settling after a step, 5 τ_f", _S + "mru_filter",
          value=lambda c: 5.0 * c.supervisor.mru_filter),
    field("RECKON", "s", "longest dead reckoning", _S + "reckon_time"),
    field("P_RANGE", "Pa", "the transducers' plausible range (low, high)", _S + "pressure_range",
          size=2),
    field("P_FROZEN", "ticks", "identical readings that make a transducer frozen",
          _S + "pressure_frozen"),
    field("P_NOISE", "Pa", "the transducers' noise, 0 when clean (the frozen check needs it)",
          "sensors.clean", "sensors.pressure_noise", value=_noise("sensors.pressure_noise")),
    field("V_ERROR", "m", "alarm level of a cylinder's tracking error integral |E_i|",
          _S + "valve_error"),
    field("V_ALPHA", "1", "leak exp(−dt_ctrl / τ_v) of the tracking error integral",
          _S + "valve_window", "sim.dt_ctrl",
          value=lambda c: math.exp(-c.sim.dt_ctrl / c.supervisor.valve_window)),
    field("HOLD", "s", "how long a reaction lasts after its detector last fired",
          _S + "hold_time"),
    field("MARGIN", "1", "joint margin (fraction of the range) of the limit checks",
          _S + "limit_margin"),
    field("K_HOLD", "1/s", "joint gain k_h of the pose hold", _S + "hold_gain"),
    field("RAMP", "1/s", "rate dt_ctrl⁻¹ × fraction per tick of the valve ramp: 1 / ramp time",
          _S + "ramp_time", value=lambda c: 1.0 / c.supervisor.ramp_time),
])  # fmt: skip
SV = SUPERVISOR.index

SUPERVISOR_STATE = Layout("svs", "SVS", "Supervised controller state (the paper's, then its own)", [
    *CONTROLLER_STATE.fields,
    *ALARM_REPORT,
    field("TICK", "1", "controller ticks since the episode's start"),
    field("YS", "(sensor vector)", "the readings the controller acts on (bad ones replaced)",
          size=N_Y),
    field("MRU", "m, m/s, rad, rad/s", "the MRU's last frame", size=4),
    field("MRU_SAME", "ticks", "consecutive identical MRU frames"),
    field("HAT", "m, rad", "observer estimates ĥ, φ̂", size=2),
    field("NU", "m, rad", "filtered innovations ν̄ of heave and pitch", size=2),
    field("DR", "1", "1: the channel (heave, pitch) is dead-reckoned", size=2),
    field("NU0", "m, rad", "ν̄ settled after the dead reckoning began", size=2),
    field("DR_T0", "s", "when the dead reckoning began", size=2),
    field("P_LAST", "Pa", "the transducers' last readings (pA1-3, pB1-3)", size=6),
    field("P_SAME", "ticks", "consecutive identical readings per transducer", size=6),
    field("P_GOOD", "Pa", "the transducers' last good readings", size=6),
    field("E", "m", "tracking error integrals E_i", size=3),
    field("FROZEN_UNTIL", "s", "end of the pose hold for a frozen MRU"),
    field("DR_UNTIL", "s", "end of the dead reckoning (heave, pitch)", size=2),
    field("P_UNTIL", "s", "end of the pressure alarm"),
    field("LOCK_UNTIL", "s", "end of each joint's lock", size=3),
    field("LOCKS", "1", "locks of each joint so far", size=3),
    field("HOLDING", "1", "1: the pose is held"),
    field("Q_HOLD", "rad, rad, m", "the pose where the hold began", size=3),
    field("Q_START", "rad, rad, m", "the episode's start pose", size=3),
    field("RAMP", "1", "valve command factors r_i (1 open, 0 closed)", size=3),
])  # fmt: skip
SVS = SUPERVISOR_STATE.index


@kernel
def _mru(t: float, y: np.ndarray, p: np.ndarray, s: np.ndarray, ys: np.ndarray) -> int:
    """The MRU's alarm bits (frozen frames, a position that jumps against its rate); a
    dead-reckoned channel's position replaced in ``ys``."""
    same = True
    for j in range(4):
        if y[Y.H + j] != s[SVS.MRU + j]:
            same = False
        s[SVS.MRU + j] = y[Y.H + j]
    s[SVS.MRU_SAME] = s[SVS.MRU_SAME] + 1.0 if same else 0.0
    bits = 0
    if p[SV.MRU_NOISE] > 0.0 and s[SVS.MRU_SAME] >= p[SV.MRU_FROZEN]:
        bits = MRU_FROZEN
        s[SVS.FROZEN_UNTIL] = t + p[SV.HOLD]
    gain, beta, dt = p[SV.GAIN], p[SV.FGAIN], p[CP.DT]
    frozen = t < s[SVS.FROZEN_UNTIL]
    for j in range(2):
        at = Y.H + 2 * j  # (h, ḣ), then (φ, φ̇)
        position, rate = y[at], y[at + 1]
        reckoning = (t < s[SVS.DR_UNTIL + j] and t < s[SVS.DR_T0 + j] + p[SV.RECKON]
                     and not frozen)  # fmt: skip
        if frozen or (s[SVS.DR + j] != 0.0 and not reckoning):  # restart on the position
            s[SVS.HAT + j], s[SVS.NU + j] = position, 0.0
            s[SVS.DR_UNTIL + j] = -math.inf
        predicted = s[SVS.HAT + j] + dt * rate
        nu = position - predicted
        s[SVS.HAT + j] = predicted if reckoning else predicted + gain * nu
        s[SVS.NU + j] = (1.0 - beta) * s[SVS.NU + j] + beta * nu
        if not frozen and abs(s[SVS.NU + j]) > p[SV.JUMP + j]:
            bits |= MRU_JUMP
            if not reckoning and s[SVS.DR + j] == 0.0:
                s[SVS.DR_T0 + j] = t
            if t < s[SVS.DR_T0 + j] + p[SV.SETTLE]:
                s[SVS.NU0 + j] = s[SVS.NU + j]  # the step, once ν̄ has settled on it
            elif abs(s[SVS.NU + j]) > abs(s[SVS.NU0 + j]) + p[SV.JUMP + j]:
                s[SVS.FROZEN_UNTIL] = t + p[SV.HOLD]  # the rate is the bad one: hold the pose
            s[SVS.DR_UNTIL + j] = t + p[SV.HOLD]
            reckoning = t < s[SVS.DR_T0 + j] + p[SV.RECKON]
        s[SVS.DR + j] = 1.0 if reckoning else 0.0
        if reckoning:
            ys[at] = s[SVS.HAT + j]
    return bits


@kernel
def _pressures(t: float, y: np.ndarray, p: np.ndarray, s: np.ndarray, ys: np.ndarray) -> int:
    """The transducers' alarm bits; a bad reading replaced by its last good one in ``ys``."""
    bits = 0
    for j in range(6):
        reading = y[Y.PA + j]  # pA1-3, then pB1-3
        s[SVS.P_SAME + j] = s[SVS.P_SAME + j] + 1.0 if reading == s[SVS.P_LAST + j] else 0.0
        s[SVS.P_LAST + j] = reading
        bad = 0
        if not p[SV.P_RANGE] <= reading <= p[SV.P_RANGE + 1]:
            bad = PRESSURE_RANGE
        elif p[SV.P_NOISE] > 0.0 and s[SVS.P_SAME + j] >= p[SV.P_FROZEN]:
            bad = PRESSURE_FROZEN
        if bad:
            ys[Y.PA + j] = s[SVS.P_GOOD + j]
            s[SVS.P_UNTIL] = t + p[SV.HOLD]
        else:
            s[SVS.P_GOOD + j] = reading
        bits |= bad
    return bits


@kernel
def _near_limit(i: int, q: np.ndarray, p: np.ndarray) -> bool:
    """Whether joint i is within ``supervisor.limit_margin`` of its range's ends (the range
    from (15)'s scale: ∂h/∂q_i = HSCALE_i (q_i − a_i), HSCALE_i = (2/3) / (a_i − y_i^U)²)."""
    half = math.sqrt((2.0 / 3.0) / p[CP.HSCALE + i])
    return half - abs(q[i] - p[CP.A + i]) < 2.0 * half * p[SV.MARGIN]


@kernel
def _valves(t: float, q: np.ndarray, p: np.ndarray, s: np.ndarray) -> int:
    """The valve alarm bit: a fully open valve whose integral passed the level, its joint
    clear of its limits (at an end stop a piston does not follow), is locked (its integral
    restarted), for twice as long as its last lock."""
    bits = 0
    for i in range(3):
        if (s[SVS.RAMP + i] == 1.0 and abs(s[SVS.E + i]) > p[SV.V_ERROR]
                and not _near_limit(i, q, p)):  # fmt: skip
            bits = VALVE
            s[SVS.LOCK_UNTIL + i] = t + p[SV.HOLD] * 2.0 ** min(s[SVS.LOCKS + i], 10.0)
            s[SVS.LOCKS + i] += 1.0
            s[SVS.E + i] = 0.0
    return bits


@kernel
def _standing(t: float, s: np.ndarray) -> bool:
    """Whether a reaction stands at time t."""
    last = max(s[SVS.FROZEN_UNTIL], s[SVS.DR_UNTIL], s[SVS.DR_UNTIL + 1], s[SVS.P_UNTIL])
    for i in range(3):
        last = max(last, s[SVS.LOCK_UNTIL + i])
    return t < last


@kernel
def _reference(
    vx: float, vy: float, q: np.ndarray, res: np.ndarray, t: float, p: np.ndarray, s: np.ndarray
) -> None:
    """q̇_ref: (13) on the open valves, or a pose held: the start pose for a frozen MRU, the
    pose where the hold began for two valves shut, or one shut and a free joint near its
    limits."""
    shut, near = 0, False
    for i in range(3):
        if t < s[SVS.LOCK_UNTIL + i] or s[SVS.RAMP + i] == 0.0:
            shut += 1
        elif _near_limit(i, q, p):
            near = True
    hold = t < s[SVS.FROZEN_UNTIL] or shut >= 2 or (shut == 1 and near)
    if hold and s[SVS.HOLDING] == 0.0:
        s[SVS.Q_HOLD : SVS.Q_HOLD + 3] = q
    s[SVS.HOLDING] = 1.0 if hold else 0.0
    if hold:  # a frozen MRU: the start pose (the base at its mean); else where it stands
        held = SVS.Q_START if t < s[SVS.FROZEN_UNTIL] else SVS.Q_HOLD
        for i in range(3):
            free = t >= s[SVS.LOCK_UNTIL + i]
            s[CS.QDREF + i] = p[SV.K_HOLD] * (s[held + i] - q[i]) if free else 0.0
    else:  # the valves' factors r_i scale each joint's part
        scaled_joint_reference(vx, vy, q, res, p, s, s[SVS.RAMP], s[SVS.RAMP + 1],
                               s[SVS.RAMP + 2])  # fmt: skip


@compiled
def supervised_step(
    y: np.ndarray, res: np.ndarray, p: np.ndarray, s: np.ndarray, u: np.ndarray
) -> None:
    """One tick: the detectors, the reactions, and the paper's controller on the readings the
    supervisor trusts (:mod:`heave_gym.controllers`' interface)."""
    dt = p[CP.DT]
    t = s[SVS.TICK] * dt
    s[SVS.TICK] += 1.0
    ys = s[SVS.YS : SVS.YS + N_Y]
    ys[:] = y
    standing = _standing(t, s)
    bits = _mru(t, y, p, s, ys) | _pressures(t, y, p, s, ys) | _valves(t, ys[Y.Q : Y.Q + 3], p, s)
    if bits != 0 and not standing:
        s[SVS.ALARMS] += 1.0
        s[SVS.ALARM_T] = t
    s[SVS.ALARM_ON] = float(bits)
    q = ys[Y.Q : Y.Q + 3]
    qd = ys[Y.QD : Y.QD + 3]
    vx, vy = task_command(q, qd, ys[Y.H], ys[Y.HD], ys[Y.PHI], ys[Y.PHID], res, p, s)
    _reference(vx, vy, q, res, t, p, s)
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    levers = cylinder_geometry(c1, s1, c2, s2, q[2], p)[3:]  # C_ii (17)
    step = p[SV.RAMP] * dt
    for i in range(3):
        u[i] = actuator(i, levers[i], ys, res, p, s, 0.0)
        r = s[SVS.RAMP + i]
        if t < s[SVS.LOCK_UNTIL + i]:
            r = max(r - step, 0.0)
        elif r < 1.0:
            r = min(r + step, 1.0)
        s[SVS.RAMP + i] = r
        if r < 1.0:
            u[i] *= r
            s[CS.U + i] *= r
            s[SVS.E + i] = 0.0  # a valve closing or reopening: no integral
        else:
            e = p[SV.V_ALPHA] * s[SVS.E + i] + dt * (s[CS.VREF + i] - levers[i] * qd[i])
            s[SVS.E + i] = e


def _start(controller: Controller, p: np.ndarray, start: Start) -> np.ndarray:
    """The paper's controller's start; the observers on the base's start, the valves open,
    the transducers' last good readings the start pressures."""
    s = np.zeros(SUPERVISOR_STATE.size)
    s[: CONTROLLER_STATE.size] = start_state(controller, p, start)
    s[SVS.ALARM_T] = -1.0
    s[SVS.HAT], s[SVS.HAT + 1] = start.base[0], start.base[3]
    s[SVS.MRU : SVS.MRU + 4] = np.inf  # no frame yet: the first one differs
    s[SVS.P_LAST : SVS.P_LAST + 6] = np.inf
    s[SVS.P_GOOD : SVS.P_GOOD + 6] = np.concatenate([start.p_a, start.p_b])
    s[SVS.FROZEN_UNTIL] = s[SVS.P_UNTIL] = -math.inf
    s[SVS.DR_UNTIL : SVS.DR_UNTIL + 2] = -math.inf
    s[SVS.DR_T0 : SVS.DR_T0 + 2] = -math.inf
    s[SVS.LOCK_UNTIL : SVS.LOCK_UNTIL + 3] = -math.inf
    s[SVS.RAMP : SVS.RAMP + 3] = 1.0
    s[SVS.Q_START : SVS.Q_START + 3] = start.q
    return s


#: the paper's controller under the fault supervisor, on the interface of
#: :mod:`heave_gym.controllers`
SUPERVISED = register(Controller(
    "supervised", supervised_step, SUPERVISOR, SUPERVISOR_STATE, init_state=_start,
    residual_modes=CLASSICAL.residual_modes, pure=CLASSICAL.pure, section="supervisor",
    description="the paper's controller with a fault supervisor: MRU, pressure transducer "
    "and valve checks; dead reckoning, a held pose or a locked joint while a fault lasts",
))  # fmt: skip
