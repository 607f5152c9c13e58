"""A stronger classical baseline: the paper's controller with the fixes a hydraulic control
engineer adds (registered as ``"enhanced"``).

The paper's controller (:mod:`heave_gym.controller`) is limited by three things
(docs/benchmark.md, "Error budget of the classical controller"): the motion reference unit's
latency, the lightly damped hydraulic modes (8-12 Hz), which keep its task-space gain K_p at
3 s⁻¹, and the lag that low gain leaves. This controller keeps every part of it and adds

- prediction of the base motion over the MRU's latency and the actuator chain's lag: with
  T = L dt_ctrl + τ (L = ``sensors.mru_latency`` ticks, the latency the MRU's data sheet
  gives; τ = ``enhanced.lead``, tuned), the global fixation (29)-(33) uses
  h + ḣ T + ½ ḧ T², ḣ + ḧ T (and φ likewise), with ḧ, φ̈ the MRU rates differentiated and
  low-passed at ``enhanced.accel_cutoff``;
- active damping by dynamic pressure feedback on each valve: u_i −= s_i g HP(p_L,i), the load
  pressure p_L = p_A − (A_B/A_A) p_B high-passed at ``enhanced.pressure_highpass`` (the static
  load is not fed back), g = ``enhanced.pressure_feedback`` the piston speed commanded per Pa
  and s_i = A_A/(K_v √(p_S/2)) the valve opening per piston speed of (22): the feedback acts
  like a leak across the piston, which damps the oil-spring modes;
- its own task-space gains ``enhanced.kp``, ``enhanced.kd``, which the damping lets rise.

Everything else (the weighted pseudo-inverse, the null-space motion, the feed-forward with
its flow calibration, the valve PI, the switches) is the paper's controller's, from the
``controller`` section. The gains come from the same repeatable search on training seeds
(``python scripts/tune_controller.py --controller enhanced``).
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym.config import Config
from heave_gym.controller import (
    CLASSICAL,
    CONTROLLER,
    CONTROLLER_STATE,
    CP,
    actuator,
    joint_reference,
    start_state,
    task_command,
)
from heave_gym.controllers import Controller, Start, compiled, register
from heave_gym.dynamics import Manipulator, cylinder_geometry
from heave_gym.hydraulics import HYD, N_HYD, pack_hydraulics
from heave_gym.layout import Layout, field
from heave_gym.sensors import Y

__all__ = ["ENHANCED", "ENHANCED_PARAMS", "ENHANCED_STATE", "EP", "ES", "enhanced_step"]

_E = "enhanced."


def _own(name: str, key: str, meaning: str) -> object:
    """The paper's controller's field ``name``, read from this controller's own key."""
    return CONTROLLER.field(name)._replace(keys=(_E + key,), meaning=meaning)


def _pole(key: str) -> object:
    return lambda c: math.exp(-2.0 * math.pi * c[key] * c.sim.dt_ctrl)


def _feedback(c: Config) -> np.ndarray:
    """s_i g: the valve opening per Pa of high-passed load pressure, per cylinder."""
    rows = pack_hydraulics(c, Manipulator(c).strokes)
    slope = rows[:, HYD.AREA_A] / (rows[:, HYD.K_VALVE] * np.sqrt(0.5 * rows[:, HYD.P_SUPPLY]))
    return slope * c.enhanced.pressure_feedback


_OWN = {"KP": _own("KP", "kp", "task-space position gain K_p"),
        "KD": _own("KD", "kd", "task-space velocity gain K_d")}  # fmt: skip
ENHANCED_PARAMS = Layout("ep", "EP", "Enhanced controller parameters (the paper's, then its own)", [
    *(_OWN.get(f.name, f) for f in CONTROLLER.fields),
    field("HORIZON", "s", "prediction horizon T = L dt_ctrl + τ", "sensors.mru_latency",
          "sim.dt_ctrl", _E + "lead",
          value=lambda c: c.sensors.mru_latency * c.sim.dt_ctrl + c.enhanced.lead),
    field("AALPHA", "1", "pole exp(−2π f dt_ctrl) of the MRU rates' derivative",
          _E + "accel_cutoff", "sim.dt_ctrl", value=_pole(_E + "accel_cutoff")),
    field("DPF", "1/Pa", "dynamic pressure feedback s_i g per cylinder", _E + "pressure_feedback",
          "hydraulics.supply_pressure", "hydraulics.cylinder.bore_diameter",
          "hydraulics.valve.nominal_flow", "hydraulics.valve.nominal_pressure_drop", size=3,
          value=_feedback),
    field("HPALPHA", "1", "pole exp(−2π f dt_ctrl) of the load pressure's high-pass",
          _E + "pressure_highpass", "sim.dt_ctrl", value=_pole(_E + "pressure_highpass")),
])  # fmt: skip
EP = ENHANCED_PARAMS.index

ENHANCED_STATE = Layout("es", "ES", "Enhanced controller state (the paper's, then its own)", [
    *CONTROLLER_STATE.fields,
    field("RATE", "m/s, rad/s", "the MRU's ḣ, φ̇ of the last tick", size=2),
    field("ACC", "m/s², rad/s²", "their filtered derivatives ḧ, φ̈", size=2),
    field("PL", "Pa", "load pressures p_A − (A_B/A_A) p_B of the last tick", size=3),
    field("PLHP", "Pa", "their high-passed values", size=3),
    field("PRED", "m, m/s, rad, rad/s", "the predicted base motion h, ḣ, φ, φ̇, last tick", size=4),
])  # fmt: skip
ES = ENHANCED_STATE.index


@compiled
def enhanced_step(
    y: np.ndarray, res: np.ndarray, cp: np.ndarray, cs: np.ndarray, u: np.ndarray
) -> None:
    """One tick: the paper's controller on the predicted base motion, with dynamic pressure
    feedback on each valve (:mod:`heave_gym.controllers`' interface)."""
    dt, a, t = cp[CP.DT], cp[EP.AALPHA], cp[EP.HORIZON]
    for j, rate in enumerate((y[Y.HD], y[Y.PHID])):
        cs[ES.ACC + j] = a * cs[ES.ACC + j] + (1.0 - a) * (rate - cs[ES.RATE + j]) / dt
        cs[ES.RATE + j] = rate
    hdd, phidd = cs[ES.ACC], cs[ES.ACC + 1]
    h, hd = y[Y.H] + t * (y[Y.HD] + 0.5 * t * hdd), y[Y.HD] + t * hdd
    phi, phid = y[Y.PHI] + t * (y[Y.PHID] + 0.5 * t * phidd), y[Y.PHID] + t * phidd
    cs[ES.PRED], cs[ES.PRED + 1], cs[ES.PRED + 2], cs[ES.PRED + 3] = h, hd, phi, phid
    q = y[Y.Q : Y.Q + 3]
    qd = y[Y.QD : Y.QD + 3]
    vx, vy = task_command(q, qd, h, hd, phi, phid, res, cp, cs)
    joint_reference(vx, vy, q, res, cp, cs)
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    levers = cylinder_geometry(c1, s1, c2, s2, q[2], cp)[3:]  # C_ii (17)
    b = cp[EP.HPALPHA]
    for i in range(3):
        o = CP.HYD + i * N_HYD
        p_l = y[Y.PA + i] - cp[o + HYD.AREA_B] / cp[o + HYD.AREA_A] * y[Y.PB + i]
        cs[ES.PLHP + i] = b * (cs[ES.PLHP + i] + p_l - cs[ES.PL + i])
        cs[ES.PL + i] = p_l
        u[i] = actuator(i, levers[i], y, res, cp, cs, -cp[EP.DPF + i] * cs[ES.PLHP + i])


def _start(controller: Controller, cp: np.ndarray, start: Start) -> np.ndarray:
    """The paper's controller's start, the filters at rest on the start pressures."""
    cs = np.zeros(ENHANCED_STATE.size)
    cs[: CONTROLLER_STATE.size] = start_state(controller, cp, start)
    for i in range(3):
        o = CP.HYD + i * N_HYD
        cs[ES.PL + i] = start.p_a[i] - cp[o + HYD.AREA_B] / cp[o + HYD.AREA_A] * start.p_b[i]
    return cs


#: the stronger classical baseline on the interface of :mod:`heave_gym.controllers`
ENHANCED = register(Controller(
    "enhanced", enhanced_step, ENHANCED_PARAMS, ENHANCED_STATE, init_state=_start,
    residual_modes=CLASSICAL.residual_modes, pure=CLASSICAL.pure,
    description="the paper's controller with the MRU latency and actuator lag predicted "
    "away, dynamic pressure feedback, and its task-space gain raised",
))  # fmt: skip
