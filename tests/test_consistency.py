"""The default parameters fit the default sea state: the servo valves' nominal flows let every
cylinder move at least 1.5 times as fast, both ways, as ideal compensation of the moderate sea
demands, against the load along that motion.

The demand is the paper's global fixation (29)-(33) with docs/design.md's corrections ("Frames and
base motion"), resolved by the weighted pseudo-inverse (11)-(12) alone: the motion of a perfect
controller. (That the joint limits lie inside the strokes is
tests/test_dynamics.py::test_joint_limits_fall_just_inside_the_strokes.)
"""

from typing import NamedTuple

import numpy as np
import pytest

from heave_gym import load_config
from heave_gym.dynamics import Manipulator
from heave_gym.hydraulics import friction_force, pack_hydraulics, steady_motion
from heave_gym.waves import BaseMotion, make_base_motion

SEED = 0  # the wave realisation
DT = 1e-3  # s, integration step of the ideal joint motion
LOAD_STRIDE = 10  # loads every 10 ms
MARGIN = 1.5


class IdealMotion(NamedTuple):
    """Joint motion of perfect global fixation at the ticks t_k = k DT."""

    q: np.ndarray  # (n+1, 3)
    qd: np.ndarray  # (n+1, 3)
    base: np.ndarray  # (n+1, 6)
    x_ref: np.ndarray  # (n+1, 2), the target in {b}


def fixation_reference(
    motion: BaseMotion, e: float, x_start: np.ndarray, dt: float, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base motion, x_ref and ẋ_ref in {b} at t = 0, dt, .., n dt for a target fixed in {0}
    where the tool point ``x_start`` ({b}) is at t = 0 (29)-(33):
    x_ref = A(φ)(X_T − x_A), ẋ_ref = φ̇ B(φ)(X_T − x_A) − A(φ) ẋ_A,
    x_A = [−e cos φ, h − e sin φ], ẋ_A = [e sin φ φ̇, ḣ − e cos φ φ̇], B = dA/dφ."""
    base = motion.table(0.0, dt, n)
    h, hd, phi, phid = base[:, 0], base[:, 1], base[:, 3], base[:, 4]
    c, s = np.cos(phi), np.sin(phi)
    a = np.array([[c, s], [-s, c]]).transpose(2, 0, 1)  # A(φ) (31), (n+1, 2, 2)
    b = np.array([[-s, c], [-c, -s]]).transpose(2, 0, 1)
    x_a = np.stack([-e * c, h - e * s], axis=1)
    xd_a = np.stack([e * s * phid, hd - e * c * phid], axis=1)
    r = x_a[0] + a[0].T @ x_start - x_a  # X_T − x_A
    x_ref = np.einsum("kij,kj->ki", a, r)
    xd_ref = phid[:, None] * np.einsum("kij,kj->ki", b, r) - np.einsum("kij,kj->ki", a, xd_a)
    return base, x_ref, xd_ref


def ideal_motion(man: Manipulator, motion: BaseMotion, e: float, duration: float) -> IdealMotion:
    """q̇ = J_W† ẋ_ref from the mid pose by classical RK4 at DT; J_W† = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ with
    W_i = 1/(v_i^U − v_i^L)² (11)-(12). The half-step stages use the reference at DT/2."""
    w_inv = (man.qd_max - man.qd_min) ** 2
    n = round(duration / DT)
    q0 = 0.5 * (man.q_min + man.q_max)
    base, x_ref, xd_ref = fixation_reference(motion, e, man.tool_position(q0), 0.5 * DT, 2 * n)

    def rate(q: np.ndarray, xd: np.ndarray) -> np.ndarray:
        jac = man.jacobian(q)
        jw = jac * w_inv
        return jw.T @ np.linalg.solve(jw @ jac.T, xd)

    q, qd = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    q[0] = q0
    for k in range(n):
        k1 = qd[k] = rate(q[k], xd_ref[2 * k])
        k2 = rate(q[k] + 0.5 * DT * k1, xd_ref[2 * k + 1])
        k3 = rate(q[k] + 0.5 * DT * k2, xd_ref[2 * k + 1])
        k4 = rate(q[k] + DT * k3, xd_ref[2 * k + 2])
        q[k + 1] = q[k] + DT / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    qd[n] = rate(q[n], xd_ref[2 * n])
    return IdealMotion(q, qd, base[::2], x_ref[::2])


@pytest.mark.slow(seconds=10)
def test_valves_deliver_one_and_a_half_times_the_compensation_speed():
    """Moderate sea, ramp-in plus 60 s. Per cylinder and direction: the peak piston speed
    C_ii q̇_i of ideal compensation against the slowest steady speed the fully open valve
    gives (hydraulics.steady_motion(±1, F, row)) at any visited pose, F the piston force of
    the motion's joint torques M q̈ + b(q, q̇, base) (18) plus friction at 1.5x the peak."""
    cfg = load_config()
    man = Manipulator(cfg)
    hyd = pack_hydraulics(cfg, man.strokes)
    motion = make_base_motion(cfg, np.random.default_rng(SEED))
    ideal = ideal_motion(man, motion, cfg.manipulator.e, cfg.waves.ramp_time + 60.0)

    # the demand is what it claims: the tool stays on the target, inside the joint limits
    tool = np.array([man.tool_position(q) for q in ideal.q[::LOAD_STRIDE]])
    assert np.max(np.abs(tool - ideal.x_ref[::LOAD_STRIDE])) < 1e-6
    assert np.all((ideal.q > man.q_min) & (ideal.q < man.q_max))

    lever = np.array([np.diag(man.cylinder_jacobian(q)) for q in ideal.q])
    speed = lever * ideal.qd  # piston speeds ẋ_i = C_ii q̇_i
    qdd = np.gradient(ideal.qd, DT, axis=0)
    samples = (x[::LOAD_STRIDE] for x in (ideal.q, ideal.qd, qdd, ideal.base, lever))
    force = np.array(
        [(man.mass_matrix(q) @ a + man.bias_forces(q, v, b)) / c
         for q, v, a, b, c in zip(*samples, strict=True)]
    )  # fmt: skip
    ratios = {}
    for i in range(3):
        for d in (1.0, -1.0):
            demand = np.max(d * speed[:, i])
            assert demand > 0.0  # the waves drive every cylinder both ways
            held = force[:, i] + friction_force(MARGIN * d * demand, hyd[i])
            reach = min(abs(steady_motion(d, f, hyd[i])[0]) for f in held)
            ratios[f"cylinder {i + 1} {'out' if d > 0 else 'in'}"] = float(reach / demand)
    report = ", ".join(f"{name} {ratio:.2f}" for name, ratio in ratios.items())
    print(f"peak |q̇| demanded {np.abs(ideal.qd).max(axis=0).round(3)}; reach / demand: {report}")
    assert min(ratios.values()) >= MARGIN, report
