"""The paper's tool-point controller (section 2.3, Figs. 5-6), compiled, one tick per dt_ctrl.

Per controller tick it reads only the sensor vector ``y`` (:mod:`heave_gym.sensors`) and writes
the three valve commands. Symbols, once (docs/design.md "The classical controller"):

- Global fixation (29)-(33): the target X_T is fixed in {0}. With the MRU's h, ḣ, φ, φ̇ and
  x_A = [−e cos φ, h − e sin φ], x_PA = X_T − x_A, the reference in {b} is
  x_ref = A(φ) x_PA and ẋ_ref = φ̇ B(φ) x_PA − A(φ) ẋ_A, where A = [[cos φ, sin φ],
  [−sin φ, cos φ]], B = dA/dφ = [[−sin φ, cos φ], [−cos φ, −sin φ]] (the paper prints B = A)
  and ẋ_A = [e sin φ φ̇, ḣ − e cos φ φ̇] (the paper's (33) has the first sign wrong).
- Task-space command ẋ_cmd = ẋ_ref + K_p (x_ref − x̂) + K_d (ẋ_ref − ẋ̂), with x̂ = F(q̃) (1)-(2)
  and ẋ̂ = J(q̃) q̃̇ (4) from the measured joints.
- Weighted pseudo-inverse (12): J_W† = W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹, W = diag(1/(v_i^U − v_i^L)²) (11)
  (W = I in the unweighted ablation).
- Null-space motion (13): q̇_ref = J_W† ẋ_cmd + (I − J_W† J) q̇_0, q̇_0 = −k_0 ∂h/∂q with
  the joint-limit cost h(q) = ⅓ Σ ((q_i − a_i)/(a_i − y_i^U))² (15), a_i = (y_i^U + y_i^L)/2
  (16); the paper's (14) omits the gain and the sign of the gradient descent.
- Actuator controller per joint (Fig. 5): v_ref = C(q̃) q̇_ref (17)-(18); feed-forward
  u_ff = D(p̄_A) v_ref from (22), Δp from (21) on the measured piston-side pressure, guarded
  near Δp = 0 (:func:`heave_gym.hydraulics.valve_opening_for_speed`); PI on the cylinder
  velocity error v_ref − C(q̃) q̃̇ with conditional-integration anti-windup; u clipped to ±1.
  p̄_A is the measured p̃_A through a first-order low-pass (``controller.pressure_cutoff``):
  inverting (20) on the instantaneous pressure would cancel the valve's flow-pressure
  coefficient ∂Q/∂p, the main damping of the lightly damped hydraulic modes (8-12 Hz), and
  make the loop oscillate; below the cutoff (22) is applied exactly. (22) is a steady-state
  inversion: at the small openings of heave compensation the chamber pressures lag (~0.2 s)
  and the oil they release at each reversal drives the pistons 3-12 % faster than commanded,
  which the task-space loop turns into a ~10 ms lead (docs/limitations.md).

It is an instance of the controller interface (:mod:`heave_gym.controllers`):
:data:`CLASSICAL`, step :func:`classical_step`. It uses its own nominal model, the mechanics
and hydraulics packed into its parameter row (``CP.MECH`` at offset 0, so the row is also a
mechanics row for the kinematics kernels, and ``CP.HYD``: the three cylinders' rows), which may
differ from the plant's. A residual ``res`` (N_RES) enters at three levels:
RES.TASK + 0, 1 adds to ẋ_cmd (m/s), RES.JOINT + 0..2 to q̇_ref, RES.VALVE + 0..2 to u before
the clip. The flags CP.TASK_ON, CP.JOINT_ON, CP.VALVE_ON drop the classical part of a level
(pure RL: the residual is then the whole signal there).

Packed rows (tables in docs/design.md, "Packed rows"): the parameters ``cp``
(:data:`CONTROLLER`, from :func:`pack_controller`), the state ``cs`` (:data:`CONTROLLER_STATE`,
updated in place each tick: the interface's report (:data:`heave_gym.controllers.REPORT`), the
PI integrators, the global target X_T, the last tick's intermediate values and the filtered
p̄_A) and the residual ``res`` (:data:`RESIDUAL`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config
from heave_gym.controllers import REPORT, Controller, Start, compiled, register
from heave_gym.dynamics import Manipulator, cylinder_geometry
from heave_gym.hydraulics import HYDRAULICS, N_HYD, pack_hydraulics, valve_opening_for_speed
from heave_gym.kinematics import (
    MECH_SIZE,
    MECHANICS,
    jacobian_terms,
    tool_position_kernel,
    tool_velocity_kernel,
)
from heave_gym.layout import Layout, field
from heave_gym.sensors import Y

__all__ = [
    "ABLATIONS",
    "CLASSICAL",
    "CONTROLLER",
    "CONTROLLER_STATE",
    "CP",
    "CS",
    "N_CP",
    "N_CS",
    "N_RES",
    "RES",
    "RESIDUAL",
    "actuator",
    "classical_step",
    "global_reference",
    "global_tool_position",
    "joint_reference",
    "pack_controller",
    "pinv_terms",
    "scaled_joint_reference",
    "start_state",
    "task_command",
    "weighted_pinv",
]

_C, _M = "controller.", "manipulator."


def _limits(c: Config) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(c.manipulator.q_min), np.asarray(c.manipulator.q_max)


def _centre(c: Config) -> np.ndarray:
    q_min, q_max = _limits(c)
    return 0.5 * (q_min + q_max)


def _winv(c: Config) -> np.ndarray | float:
    qd_range = np.asarray(c.manipulator.qd_max) - np.asarray(c.manipulator.qd_min)
    return qd_range**2 if c.controller.weighted else 1.0


def _on() -> Callable[[Config], float]:
    return lambda c: 1.0


def _flag(key: str) -> Callable[[Config], float]:
    return lambda c: float(c[key])


def _mechanics(c: Config) -> np.ndarray:
    return Manipulator(c).mech


def _hydraulics(c: Config) -> np.ndarray:
    return pack_hydraulics(c, Manipulator(c).strokes).ravel()


CONTROLLER = Layout("cp", "CP", "Classical controller parameters", [
    field("MECH", "(mechanics row)", "the nominal mechanics (heave_gym.kinematics.MECHANICS)",
          *sorted(MECHANICS.keys()), size=MECH_SIZE, value=_mechanics),
    field("KP", "1/s", "task-space position gain K_p", _C + "kp"),
    field("KD", "1", "task-space velocity gain K_d", _C + "kd"),
    field("K0", "1/s", "null-space gain k_0 (0 in the no-null-space ablation)", _C + "k0",
          _C + "nullspace", value=lambda c: c.controller.k0 if c.controller.nullspace else 0.0),
    field("KPV", "s/m", "valve PI proportional gains", _C + "valve_kp", size=3),
    field("KIV", "1/m", "valve PI integral gains", _C + "valve_ki", size=3),
    field("WINV", "(rad/s)², (m/s)²", "W⁻¹ diagonal of (11): (v^U − v^L)², or 1 when unweighted",
          _M + "qd_min", _M + "qd_max", _C + "weighted", size=3, value=_winv),
    field("A", "rad, rad, m", "joint range centres a_i (16)", _M + "q_min", _M + "q_max", size=3,
          value=_centre),
    field("HSCALE", "1/rad², 1/m²", "(2/3)/(a_i − y_i^U)², so ∂h/∂q_i = HSCALE_i (q_i − a_i) (15)",
          _M + "q_min", _M + "q_max", size=3,
          value=lambda c: (2.0 / 3.0) / (_centre(c) - _limits(c)[1]) ** 2),
    field("FF", "1", "1: feed-forward on, 0: off (PI only)", _C + "feedforward",
          value=_flag(_C + "feedforward")),
    field("FB", "1", "1: PI feedback on, 0: off (feed-forward only)", _C + "feedback",
          value=_flag(_C + "feedback")),
    field("PASSIVE", "1", "1: valves held closed (u = 0)", _C + "passive",
          value=_flag(_C + "passive")),
    field("TASK_ON", "1", "1: classical ẋ_cmd, 0: ẋ_cmd = residual only (pure RL)", value=_on()),
    field("JOINT_ON", "1", "1: classical q̇_ref, 0: q̇_ref = residual only (pure RL)", value=_on()),
    field("VALVE_ON", "1", "1: classical u, 0: u = residual only (pure RL)", value=_on()),
    field("E", "m", "base point A to pitch centre e (32)", _M + "e"),
    field("PALPHA", "1", "pole exp(−2π f_c dt_ctrl) of the feed-forward's p_A filter",
          _C + "pressure_cutoff", "sim.dt_ctrl",
          value=lambda c: math.exp(-2.0 * math.pi * c.controller.pressure_cutoff * c.sim.dt_ctrl)),
    field("FFSCALE", "1", "effective valve flow the feed-forward inverts, ÷ nominal",
          _C + "ff_flow_scale", size=3),
    field("DT", "s", "controller tick dt_ctrl (the PI's integration step)", "sim.dt_ctrl"),
    field("HYD", "(hydraulics rows)", "the nominal hydraulics, cylinder i's row at "
          "HYD + i N_HYD (heave_gym.hydraulics.HYDRAULICS)",
          *sorted(HYDRAULICS.keys() | {_M + "cyl_stroke"}), size=3 * N_HYD, value=_hydraulics),
])  # fmt: skip
CP = CONTROLLER.index
N_CP = CONTROLLER.size

CONTROLLER_STATE = Layout("cs", "CS", "Classical controller state", [
    *REPORT,  # U, XERR = x_ref − x̂, XDREF = ẋ_ref (30), QDREF = q̇_ref (13)
    field("INT", "1", "PI integrators (in units of u)", size=3),
    field("TARGET", "m", "the global target X_T", size=2),
    field("XREF", "m", "x_ref (29), last tick", size=2),
    field("VREF", "m/s", "v_ref (17), last tick", size=3),
    field("UFF", "1", "u_ff (22), last tick", size=3),
    field("PF", "Pa", "the filtered p̄_A of the feed-forward", size=3),
])  # fmt: skip
CS = CONTROLLER_STATE.index
N_CS = CONTROLLER_STATE.size

RESIDUAL = Layout("res", "RES", "Residual (the agent's action, scaled)", [
    field("TASK", "m/s", "added to ẋ_cmd", size=2),
    field("JOINT", "rad/s, rad/s, m/s", "added to q̇_ref", size=3),
    field("VALVE", "1", "added to u before the clip", size=3),
])  # fmt: skip
RES = RESIDUAL.index
N_RES = RESIDUAL.size

#: Named ablations, as overrides of the ``controller`` section (``nominal_ff``: the feed-forward
#: (22) on the catalogue valve flow, without the calibration ``controller.ff_flow_scale``).
ABLATIONS: dict[str, dict[str, object]] = {
    "classical": {},
    "unweighted": {"controller.weighted": False},
    "no_nullspace": {"controller.nullspace": False},
    "pi_only": {"controller.feedforward": False},
    "ff_only": {"controller.feedback": False},
    "nominal_ff": {"controller.ff_flow_scale": [1.0, 1.0, 1.0]},
    "passive": {"controller.passive": True},
}


def pack_controller(config: Config) -> np.ndarray:
    """Packed controller parameters (N_CP,), :data:`CONTROLLER`, from a root Config."""
    return CONTROLLER.pack(config)


def start_state(controller: Controller, cp: np.ndarray, start: Start) -> np.ndarray:
    """Controller state (N_CS,): zero integrators, the global target X_T, and the
    feed-forward's pressure filter at the piston-side pressures."""
    cs = np.zeros(N_CS)
    cs[CS.TARGET : CS.TARGET + 2] = start.target
    cs[CS.PF : CS.PF + 3] = start.p_a
    return cs


def _pure(cp: np.ndarray, mode: str) -> np.ndarray:
    """Rows with the classical part of ``mode``'s level switched off (pure RL)."""
    cp = cp.copy()
    cp[..., getattr(CP, LEVELS[mode] + "_ON")] = 0.0
    return cp


#: residual mode → its level in the residual row (RESIDUAL) and its CP.<level>_ON switch
LEVELS = {"task_velocity": "TASK", "joint_velocity": "JOINT", "valve": "VALVE"}


@kernel
def global_reference(
    tx: float, ty: float, h: float, hd: float, phi: float, phid: float, e: float
) -> tuple[float, float, float, float]:
    """Global fixation (29)-(33), corrected: x_ref and ẋ_ref in {b} for the target (tx, ty)."""
    c, s = math.cos(phi), math.sin(phi)
    px = tx + e * c  # x_PA = X_T − x_A, x_A = (−e cos φ, h − e sin φ)  (32)
    py = ty - h + e * s
    xad = e * s * phid  # ẋ_A (33), corrected sign
    yad = hd - e * c * phid
    x_ref = c * px + s * py  # A x_PA  (29)
    y_ref = -s * px + c * py
    xd_ref = phid * (-s * px + c * py) - (c * xad + s * yad)  # φ̇ B x_PA + A ẋ_PA  (30)
    yd_ref = phid * (-c * px - s * py) - (-s * xad + c * yad)
    return x_ref, y_ref, xd_ref, yd_ref


@kernel
def global_tool_position(
    x_b: float, y_b: float, h: float, phi: float, e: float
) -> tuple[float, float]:
    """Global position of a point given in {b}: x_A + A(φ)ᵀ x_b (inverse of (29))."""
    c, s = math.cos(phi), math.sin(phi)
    return -e * c + c * x_b - s * y_b, h - e * s + s * x_b + c * y_b


@kernel
def pinv_terms(
    j00: float,
    j01: float,
    j02: float,
    j10: float,
    j11: float,
    j12: float,
    w0: float,
    w1: float,
    w2: float,
) -> tuple[float, float, float, float, float, float]:
    """J_W† = W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹ of (12) for J = [[j00, j01, j02], [j10, j11, j12]] and
    W⁻¹ = diag(w0, w1, w2): its entries (row 0, col 0), (0, 1), (1, 0), ..., (2, 1)."""
    a = b = d = 0.0
    a += j00 * w0 * j00
    b += j00 * w0 * j10
    d += j10 * w0 * j10
    a += j01 * w1 * j01
    b += j01 * w1 * j11
    d += j11 * w1 * j11
    a += j02 * w2 * j02
    b += j02 * w2 * j12
    d += j12 * w2 * j12
    inv_det = 1.0 / (a * d - b * b)
    return (
        (w0 * j00 * d - w0 * j10 * b) * inv_det,
        (w0 * j10 * a - w0 * j00 * b) * inv_det,
        (w1 * j01 * d - w1 * j11 * b) * inv_det,
        (w1 * j11 * a - w1 * j01 * b) * inv_det,
        (w2 * j02 * d - w2 * j12 * b) * inv_det,
        (w2 * j12 * a - w2 * j02 * b) * inv_det,
    )  # fmt: skip


@kernel
def weighted_pinv(jac: np.ndarray, winv: np.ndarray, out: np.ndarray) -> None:
    """J_W† of (12) into out (3, 2) (:func:`pinv_terms`); ``winv`` is W⁻¹'s diagonal."""
    t = pinv_terms(jac[0, 0], jac[0, 1], jac[0, 2], jac[1, 0], jac[1, 1], jac[1, 2],
                   winv[0], winv[1], winv[2])  # fmt: skip
    out[0, 0], out[0, 1], out[1, 0], out[1, 1], out[2, 0], out[2, 1] = t


@kernel
def task_command(
    q: np.ndarray,
    qd: np.ndarray,
    h: float,
    hd: float,
    phi: float,
    phid: float,
    res: np.ndarray,
    cp: np.ndarray,
    cs: np.ndarray,
) -> tuple[float, float]:
    """ẋ_cmd in {b} (task level) for the base motion h, ḣ, φ, φ̇, writing x_ref, x_ref − x̂
    and ẋ_ref into ``cs``."""
    x_ref, y_ref, xd_ref, yd_ref = global_reference(
        cs[CS.TARGET], cs[CS.TARGET + 1], h, hd, phi, phid, cp[CP.E]
    )
    x_hat, y_hat = tool_position_kernel(q, cp)  # cp starts with the mechanics row
    xd_hat, yd_hat = tool_velocity_kernel(q, qd, cp)
    cs[CS.XREF], cs[CS.XREF + 1] = x_ref, y_ref
    cs[CS.XERR], cs[CS.XERR + 1] = x_ref - x_hat, y_ref - y_hat
    cs[CS.XDREF], cs[CS.XDREF + 1] = xd_ref, yd_ref
    on = cp[CP.TASK_ON]
    kp, kd = cp[CP.KP], cp[CP.KD]
    vx = on * (xd_ref + kp * (x_ref - x_hat) + kd * (xd_ref - xd_hat)) + res[RES.TASK]
    vy = on * (yd_ref + kp * (y_ref - y_hat) + kd * (yd_ref - yd_hat)) + res[RES.TASK + 1]
    return vx, vy


@kernel
def joint_reference(
    vx: float, vy: float, q: np.ndarray, res: np.ndarray, cp: np.ndarray, cs: np.ndarray
) -> None:
    """q̇_ref of (13) into cs[CS.QDREF:]: weighted pseudo-inverse plus null-space motion."""
    scaled_joint_reference(vx, vy, q, res, cp, cs, 1.0, 1.0, 1.0)


@kernel
def scaled_joint_reference(
    vx: float,
    vy: float,
    q: np.ndarray,
    res: np.ndarray,
    cp: np.ndarray,
    cs: np.ndarray,
    r0: float,
    r1: float,
    r2: float,
) -> None:
    """q̇_ref of (13) with joint i's W⁻¹ entry and null-space motion scaled by r_i: (13)
    itself for r_i = 1 (a product with 1.0 is exact), the other two joints doing the task
    alone for one r_i = 0 (heave_gym.supervisor's locked joint)."""
    j00, j01, j02, j10, j11, j12 = jacobian_terms(q, cp)
    w = CP.WINV
    p00, p01, p10, p11, p20, p21 = pinv_terms(j00, j01, j02, j10, j11, j12, cp[w] * r0,
                                              cp[w + 1] * r1, cp[w + 2] * r2)  # fmt: skip
    on = cp[CP.JOINT_ON]
    k0 = cp[CP.K0]
    # q̇_0 = −k_0 ∂h/∂q (15); its projection (I − J_W† J) q̇_0 = q̇_0 − J_W† (J q̇_0)
    g0 = -k0 * cp[CP.HSCALE] * (q[0] - cp[CP.A]) * r0
    g1 = -k0 * cp[CP.HSCALE + 1] * (q[1] - cp[CP.A + 1]) * r1
    g2 = -k0 * cp[CP.HSCALE + 2] * (q[2] - cp[CP.A + 2]) * r2
    jx = j00 * g0 + j01 * g1 + j02 * g2
    jy = j10 * g0 + j11 * g1 + j12 * g2
    cs[CS.QDREF] = on * (p00 * (vx - jx) + p01 * (vy - jy) + g0) + res[RES.JOINT]
    cs[CS.QDREF + 1] = on * (p10 * (vx - jx) + p11 * (vy - jy) + g1) + res[RES.JOINT + 1]
    cs[CS.QDREF + 2] = on * (p20 * (vx - jx) + p21 * (vy - jy) + g2) + res[RES.JOINT + 2]


@kernel
def actuator(
    i: int, c_i: float, y: np.ndarray, res: np.ndarray, cp: np.ndarray, cs: np.ndarray, extra: float
) -> float:
    """Valve command of joint i (Fig. 5): feed-forward (22) + PI with anti-windup, clipped;
    ``extra`` is added to them (0 here; another controller's correction)."""
    v_ref = c_i * cs[CS.QDREF + i]
    v_hat = c_i * y[Y.QD + i]
    a = cp[CP.PALPHA]
    cs[CS.PF + i] = a * cs[CS.PF + i] + (1.0 - a) * y[Y.PA + i]
    opening = valve_opening_for_speed(v_ref, cs[CS.PF + i], cp, CP.HYD + i * N_HYD)
    u_ff = cp[CP.FF] * opening / cp[CP.FFSCALE + i]
    err = v_ref - v_hat
    fb = cp[CP.FB]
    classical = u_ff + fb * (cp[CP.KPV + i] * err + cs[CS.INT + i]) + extra
    u = cp[CP.VALVE_ON] * classical + res[RES.VALVE + i]
    # conditional integration: hold the integrator while saturated and pushing further out
    if not (abs(u) >= 1.0 and u * err > 0.0):
        cs[CS.INT + i] = min(max(cs[CS.INT + i] + fb * cp[CP.KIV + i] * err * cp[CP.DT], -1.0), 1.0)
    if cp[CP.PASSIVE] != 0.0:
        u = 0.0
    cs[CS.VREF + i] = v_ref
    cs[CS.UFF + i] = u_ff
    cs[CS.U + i] = u
    return min(max(u, -1.0), 1.0)


@compiled
def classical_step(
    y: np.ndarray, res: np.ndarray, cp: np.ndarray, cs: np.ndarray, u: np.ndarray
) -> None:
    """One tick of the paper's controller: sensors ``y`` → valve commands ``u`` (3,) in
    [−1, 1]; updates ``cs`` (the interface of :mod:`heave_gym.controllers`)."""
    q = y[Y.Q : Y.Q + 3]
    qd = y[Y.QD : Y.QD + 3]
    vx, vy = task_command(q, qd, y[Y.H], y[Y.HD], y[Y.PHI], y[Y.PHID], res, cp, cs)
    joint_reference(vx, vy, q, res, cp, cs)
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    _, _, _, k1, k2, k3 = cylinder_geometry(c1, s1, c2, s2, q[2], cp)  # lengths, C_ii (17)
    u[0] = actuator(0, k1, y, res, cp, cs, 0.0)
    u[1] = actuator(1, k2, y, res, cp, cs, 0.0)
    u[2] = actuator(2, k3, y, res, cp, cs, 0.0)


#: the paper's controller on the interface of :mod:`heave_gym.controllers`
CLASSICAL = Controller(
    "classical",
    classical_step,
    CONTROLLER,
    CONTROLLER_STATE,
    init_state=start_state,
    residual_modes=("valve", "joint_velocity", "task_velocity"),
    pure=_pure,
    description="the paper's controller (section 2.3): weighted pseudo-inverse, null-space "
    "joint-limit avoidance, valve feed-forward and PI",
)
for _name, _overrides in ABLATIONS.items():
    register(CLASSICAL, _name, _overrides)
