"""A first controller of one's own: a PI on each cylinder's length, holding the start pose
in the global frame.

What a control engineer writes first, on the interface of :mod:`heave_gym.controllers`:

- global fixation (the paper's (29)-(33)): from the MRU's heave and pitch, the reference
  x_ref and its rate ẋ_ref in the base frame {b} for the tool point's global start X_T;
- a joint reference q_ref, integrated by resolved rates: q̇_ref = J⁺(q_ref) (ẋ_ref + k_x
  (x_ref − F(q_ref))) with the plain pseudo-inverse J⁺ = Jᵀ (J Jᵀ)⁻¹ (no weighting, no
  null-space motion), the k_x term keeping F(q_ref) on x_ref;
- per cylinder, a PI on its length with a velocity feed-forward: u_i = k_V,i l̇_i,ref +
  k_P (l_i(q_ref) − l_i(q̃)) + ∫ k_I (...) dt, with l̇_ref = C(q_ref) q̇_ref and k_V,i the
  nominal valve's opening per piston speed with half the supply pressure across each edge;
  clipped, the valve residual added before the clip (residual mode "valve").

The gains are low because nothing damps the lightly damped hydraulic modes (~10 Hz): on a
still base, k_P = 60 1/m without the feed-forward, or k_x = 20 1/s with it, leaves the loop
oscillating after a 2 cm step of the target. The constants were picked on a small grid on
training seeds (100000-100002, moderate sea).

Use it by import path, from the project's root folder::

    gym.make("HeaveComp-v0", controller="examples/pi_controller.py:PI")
    heave-gym benchmark --controllers classical,examples/pi_controller.py:PI

Parameters come from the parameter file where the plant has them (the nominal mechanics, the
controller tick) and are constants here otherwise; a copy of this file with other constants is
another controller.
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym.config import Config
from heave_gym.controller import RES, global_reference
from heave_gym.controllers import REPORT, Controller, Start, compiled, register
from heave_gym.dynamics import Manipulator, cylinder_geometry
from heave_gym.hydraulics import HYD, pack_hydraulics
from heave_gym.kinematics import MECH_SIZE, jacobian_terms, tool_position_kernel
from heave_gym.layout import Layout, field
from heave_gym.sensors import Y

KX, KP, KI = 5.0, 30.0, 150.0


def _constant(value: float):
    return lambda c: value


def _opening_per_speed(c: Config) -> np.ndarray:
    rows = pack_hydraulics(c, Manipulator(c).strokes)
    dp = 0.5 * c.hydraulics.supply_pressure
    return rows[:, HYD.AREA_A] / (rows[:, HYD.K_VALVE] * np.sqrt(dp))


PARAMS = Layout("pi_p", "P", "PI on the cylinder lengths: parameters", [
    field("MECH", "(mechanics row)", "the nominal mechanics (offset 0: a mechanics row)",
          size=MECH_SIZE, value=lambda c: Manipulator(c).mech),
    field("DT", "s", "controller tick", "sim.dt_ctrl"),
    field("E", "m", "base point A to pitch centre e (32)", "manipulator.e"),
    field("KX", "1/s", "task-space correction gain of the joint reference (assumed: the same "
          "grid)", value=_constant(KX)),
    field("KP", "1/m", "proportional gain on each length error (assumed: a grid on training "
          "seeds, below the oscillation limit)", size=3, value=_constant(KP)),
    field("KI", "1/(m s)", "integral gain on each length error (assumed: the same grid)", size=3,
          value=_constant(KI)),
    field("KV", "s/m", "velocity feed-forward: A_A / (K_v √(p_S/2)) per cylinder",
          "hydraulics.supply_pressure", "hydraulics.cylinder.bore_diameter",
          "hydraulics.valve.nominal_flow", "hydraulics.valve.nominal_pressure_drop", size=3,
          value=_opening_per_speed),
])  # fmt: skip
P = PARAMS.index

STATE = Layout("pi_s", "S", "PI on the cylinder lengths: state", [
    *REPORT,
    field("TARGET", "m", "the global target X_T", size=2),
    field("QREF", "rad, rad, m", "the joint reference q_ref", size=3),
    field("INT", "1", "the integrators (in units of u)", size=3),
])  # fmt: skip
S = STATE.index


@compiled
def pi_step(y: np.ndarray, res: np.ndarray, p: np.ndarray, s: np.ndarray, u: np.ndarray) -> None:
    """One tick: sensors ``y`` → valve commands ``u``; updates the state ``s``."""
    x_ref, y_ref, xd_ref, yd_ref = global_reference(
        s[S.TARGET], s[S.TARGET + 1], y[Y.H], y[Y.HD], y[Y.PHI], y[Y.PHID], p[P.E]
    )
    qr = s[S.QREF : S.QREF + 3]
    fx, fy = tool_position_kernel(qr, p)
    vx = xd_ref + p[P.KX] * (x_ref - fx)
    vy = yd_ref + p[P.KX] * (y_ref - fy)
    j00, j01, j02, j10, j11, j12 = jacobian_terms(qr, p)
    a = j00 * j00 + j01 * j01 + j02 * j02  # J Jᵀ = [[a, b], [b, d]]
    b = j00 * j10 + j01 * j11 + j02 * j12
    d = j10 * j10 + j11 * j11 + j12 * j12
    det = a * d - b * b
    wx, wy = (d * vx - b * vy) / det, (a * vy - b * vx) / det  # (J Jᵀ)⁻¹ v
    qd0, qd1, qd2 = j00 * wx + j10 * wy, j01 * wx + j11 * wy, j02 * wx + j12 * wy
    dt = p[P.DT]
    qr[0] += qd0 * dt
    qr[1] += qd1 * dt
    qr[2] += qd2 * dt
    # the lengths the reference asks for and their levers C_ii, and the measured lengths
    lr = cylinder_geometry(math.cos(qr[0]), math.sin(qr[0]), math.cos(qr[1]), math.sin(qr[1]),
                           qr[2], p)  # fmt: skip
    lm = cylinder_geometry(math.cos(y[Y.Q]), math.sin(y[Y.Q]), math.cos(y[Y.Q + 1]),
                           math.sin(y[Y.Q + 1]), y[Y.Q + 2], p)  # fmt: skip
    ld = (lr[3] * qd0, lr[4] * qd1, lr[5] * qd2)  # l̇_ref = C(q_ref) q̇_ref (17)
    for i in range(3):
        err = lr[i] - lm[i]
        v = p[P.KV + i] * ld[i] + p[P.KP + i] * err + s[S.INT + i] + res[RES.VALVE + i]
        if not (abs(v) >= 1.0 and v * err > 0.0):  # anti-windup: hold while saturated
            s[S.INT + i] = min(max(s[S.INT + i] + p[P.KI + i] * err * dt, -1.0), 1.0)
        s[S.U + i] = v
        u[i] = min(max(v, -1.0), 1.0)
    # the report the observation shows
    xh, yh = tool_position_kernel(y[Y.Q : Y.Q + 3], p)
    s[S.XERR], s[S.XERR + 1] = x_ref - xh, y_ref - yh
    s[S.XDREF], s[S.XDREF + 1] = xd_ref, yd_ref
    s[S.QDREF], s[S.QDREF + 1], s[S.QDREF + 2] = qd0, qd1, qd2


def _start(controller: Controller, p: np.ndarray, start: Start) -> np.ndarray:
    s = np.zeros(STATE.size)
    s[S.TARGET : S.TARGET + 2] = start.target
    s[S.QREF : S.QREF + 3] = start.q
    return s


PI = register(Controller("pi_lengths", pi_step, PARAMS, STATE, init_state=_start,
                         description="PI on each cylinder's length, start pose held in the "
                         "global frame (examples/pi_controller.py)"))  # fmt: skip
