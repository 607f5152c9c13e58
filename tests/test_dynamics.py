"""Dynamics and cylinders against finite differences and an independent Lagrangian.

The reference below writes each body's global position and absolute angle directly in {0}
(x_A of (32) plus absolute-angle unit vectors: no A(φ), no base-frame acceleration formula),
forms L = T - V numerically (complex-step velocities) and evaluates the Euler-Lagrange
expression by finite differences along a trajectory. It checks docs/design.md's base-motion terms,
including the corrected ẋ_A of (33), which the reference never writes down.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from heave_gym import Manipulator, load_config
from heave_gym.dynamics import mass_bias_kernel

CS = 1e-30  # complex step
ZERO_MASSES = {
    "manipulator.m_inner": 0.0,
    "manipulator.I_inner": 0.0,
    "manipulator.m_outer": 0.0,
    "manipulator.I_outer": 0.0,
    "manipulator.m_tele": 0.0,
    "manipulator.I_tele": 0.0,
}


@pytest.fixture(scope="module")
def arm() -> Manipulator:
    return Manipulator(load_config())


@pytest.fixture(scope="module")
def par():
    return load_config().manipulator


def random_poses(arm: Manipulator, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(arm.q_min, arm.q_max, size=(n, 3))


def bodies(q, h, phi, p) -> list[tuple[float, float, np.ndarray, complex]]:
    """(mass, inertia, global COM, absolute angle) of each body; complex-safe."""
    q1, q2, q3 = q
    x_a = np.array([-p.e * np.cos(phi), h - p.e * np.sin(phi)])
    a_in, a_out = phi + q1, phi + q1 - q2
    e_in = np.array([np.cos(a_in), np.sin(a_in)])
    e_out = np.array([np.cos(a_out), np.sin(a_out)])
    knuckle = x_a + p.L1 * e_in
    return [
        (p.m_inner, p.I_inner, x_a + p.c_inner * e_in, a_in),
        (p.m_outer, p.I_outer, knuckle + p.c_outer * e_out, a_out),
        (p.m_tele, p.I_tele, knuckle + (p.c_tele + q3) * e_out, a_out),
        (p.m_payload, 0.0, knuckle + (p.L2 + q3) * e_out, a_out),
    ]


class Wave:
    """A smooth prescribed base motion h(t), φ(t) with its analytic derivatives at t."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.h = (0.3, 2.0, rng.uniform(0, 2 * np.pi))  # amplitude, rad/s, phase
        self.phi = (0.2, 1.5, rng.uniform(0, 2 * np.pi))

    @staticmethod
    def _sine(spec, t):
        amp, omega, phase = spec
        return amp * np.sin(omega * t + phase)

    def at(self, t):
        return self._sine(self.h, t), self._sine(self.phi, t)

    def base(self, t: float) -> np.ndarray:
        out = []
        for amp, omega, phase in (self.h, self.phi):
            arg = omega * t + phase
            out += [amp * math.sin(arg), amp * omega * math.cos(arg)]
            out.append(-amp * omega**2 * math.sin(arg))
        return np.array(out)


def lagrangian(q, qd, t, wave: Wave, p) -> float:
    """L = Σ ½ m |ṙ|² + ½ I θ̇² - m g r_y in {0}; velocities by complex step in (q, t)."""
    moving = bodies(q + 1j * CS * qd, *wave.at(t + 1j * CS), p)
    still = bodies(q, *wave.at(t), p)
    total = 0.0
    for (m, inertia, r_c, a_c), (_, _, r, _) in zip(moving, still, strict=True):
        v = r_c.imag / CS
        omega = a_c.imag / CS
        total += 0.5 * m * (v @ v) + 0.5 * inertia * omega**2 - m * p.g * r[1].real
    return total


def stencil(f: Callable[[float], np.ndarray], step: float) -> np.ndarray:
    """Fourth-order central difference f'(0)."""
    return (f(-2 * step) - 8 * f(-step) + 8 * f(step) - f(2 * step)) / (12 * step)


def euler_lagrange(q0, qd0, qdd0, wave: Wave, p) -> np.ndarray:
    """d/dt ∂L/∂q̇ - ∂L/∂q at t = 0 along q(t) = q0 + q̇0 t + ½ q̈0 t²."""
    eye = np.eye(3)

    def dl_dqd(t):  # L is quadratic in q̇: a unit central difference is exact
        q, qd = q0 + qd0 * t + 0.5 * qdd0 * t * t, qd0 + qdd0 * t
        return np.array(
            [
                (lagrangian(q, qd + e, t, wave, p) - lagrangian(q, qd - e, t, wave, p)) / 2
                for e in eye
            ]
        )

    dl_dq = np.array(
        [
            stencil(lambda s, e=e: np.array(lagrangian(q0 + s * e, qd0, 0.0, wave, p)), 1e-3)
            for e in eye
        ]
    )
    return stencil(dl_dqd, 1e-3) - dl_dq


def still_base(phi: float = 0.0) -> np.ndarray:
    return np.array([0.0, 0.0, 0.0, phi, 0.0, 0.0])


def fd_mass_derivatives(arm: Manipulator, q: np.ndarray, step: float = 1e-5) -> np.ndarray:
    """dM[k] = ∂M/∂q_k by central differences."""
    out = np.empty((3, 3, 3))
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = step
        out[k] = (arm.mass_matrix(q + dq) - arm.mass_matrix(q - dq)) / (2 * step)
    return out


# --- mass matrix ------------------------------------------------------------------------------


def test_mass_matrix_symmetric_positive_definite_over_the_box(arm):
    grids = [np.linspace(lo, hi, 7) for lo, hi in zip(arm.q_min, arm.q_max, strict=True)]
    for q in np.stack(np.meshgrid(*grids), axis=-1).reshape(-1, 3):
        mm = arm.mass_matrix(q)
        np.testing.assert_array_equal(mm, mm.T)
        assert np.linalg.eigvalsh(mm).min() > 0.1, q


def test_mass_matrix_is_the_hessian_of_an_independent_kinetic_energy(arm, par):
    wave = Wave(np.random.default_rng(0))
    wave.h = wave.phi = (0.0, 0.0, 0.0)  # base at rest
    eye = np.eye(3)
    for q in random_poses(arm, 5, seed=10):

        def kinetic(qd, q=q):
            return lagrangian(q, qd, 0.0, wave, par) - lagrangian(q, 0 * qd, 0.0, wave, par)

        ref = np.array([[kinetic(a + b) - kinetic(a) - kinetic(b) for b in eye] for a in eye])
        np.testing.assert_allclose(arm.mass_matrix(q), ref, rtol=1e-12, atol=1e-12)
        qd = np.random.default_rng(11).normal(size=3)
        assert arm.kinetic_energy(q, qd) == pytest.approx(kinetic(qd), rel=1e-12)


# --- bias forces --------------------------------------------------------------------------------


def test_coriolis_part_is_the_christoffel_form_of_finite_differenced_mass(arm):
    rng = np.random.default_rng(20)
    for q in random_poses(arm, 10, seed=21):
        qd = rng.normal(size=3)
        coriolis = arm.bias_forces(q, qd, still_base()) - arm.bias_forces(q, 0 * qd, still_base())
        dm = fd_mass_derivatives(arm, q)
        christoffel = np.einsum("kij,j,k->i", dm, qd, qd) - 0.5 * np.einsum(
            "ijk,j,k->i", dm, qd, qd
        )
        np.testing.assert_allclose(coriolis, christoffel, rtol=0, atol=1e-7)


@pytest.mark.parametrize("phi", [0.0, 0.25])
def test_gravity_part_is_the_gradient_of_the_potential(arm, phi):
    for q in random_poses(arm, 10, seed=30):
        grad = np.empty(3)
        for k in range(3):
            dq = np.zeros(3)
            dq[k] = 1e-6
            ahead, behind = arm.potential_energy(q + dq, phi), arm.potential_energy(q - dq, phi)
            grad[k] = (ahead - behind) / 2e-6
        np.testing.assert_allclose(
            arm.bias_forces(q, np.zeros(3), still_base(phi)), grad, atol=1e-6
        )


def test_potential_energy_matches_global_heights(arm, par):
    for phi in (0.0, -0.3):
        for q in random_poses(arm, 5, seed=31):
            y_a = -par.e * math.sin(phi)
            ref = sum(m * par.g * (r[1] - y_a) for m, _, r, _ in bodies(q, 0.0, phi, par))
            assert arm.potential_energy(q, phi) == pytest.approx(ref, rel=1e-13)


def test_equations_of_motion_match_euler_lagrange_on_a_moving_base(arm, par):
    rng = np.random.default_rng(40)
    for q in random_poses(arm, 6, seed=41):
        qd, qdd = rng.normal(size=3), rng.normal(size=3)
        wave = Wave(rng)
        ref = euler_lagrange(q, qd, qdd, wave, par)
        model = arm.mass_matrix(q) @ qdd + arm.bias_forces(q, qd, wave.base(0.0))
        np.testing.assert_allclose(model, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_euler_lagrange_check_can_fail(arm, par):
    """The reference sees a wrong sign of the Coriolis-of-the-base term (2 φ̇ S J q̇)."""
    rng = np.random.default_rng(42)
    q, qd = random_poses(arm, 1, seed=43)[0], rng.normal(size=3)
    wave = Wave(rng)
    base = wave.base(0.0)
    ref = euler_lagrange(q, qd, np.zeros(3), wave, par)
    flipped = base.copy()
    flipped[4] = -base[4]
    assert np.abs(arm.bias_forces(q, qd, flipped) - ref).max() > 1e-3 * np.abs(ref).max()


def test_uniform_base_velocity_changes_nothing_and_heave_acceleration_adds_to_g(arm):
    rng = np.random.default_rng(50)
    lifted = Manipulator(load_config(overrides={"manipulator.g": 9.81 + 2.5}))
    for q in random_poses(arm, 5, seed=51):
        qd = rng.normal(size=3)
        fixed = arm.bias_forces(q, qd, still_base())
        drifting = arm.bias_forces(q, qd, np.array([0.4, 0.7, 0.0, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(drifting, fixed, rtol=0, atol=1e-12)
        heaving = arm.bias_forces(q, qd, np.array([0.0, 0.0, 2.5, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(heaving, lifted.bias_forces(q, qd, still_base()), atol=1e-12)


def test_power_balance_with_a_fixed_base(arm):
    """d(T + V)/dt = q̇ᵀ τ when M q̈ = τ - b: the energies are the model's own."""
    rng = np.random.default_rng(60)
    for q in random_poses(arm, 5, seed=61):
        qd, tau = rng.normal(size=3), rng.normal(scale=50.0, size=3)
        qdd = np.linalg.solve(arm.mass_matrix(q), tau - arm.bias_forces(q, qd, still_base()))

        def energy(t, q=q, qd=qd, qdd=qdd):
            qt, qdt = q + qd * t + 0.5 * qdd * t * t, qd + qdd * t
            return np.array(arm.kinetic_energy(qt, qdt) + arm.potential_energy(qt))

        assert stencil(energy, 1e-3) == pytest.approx(qd @ tau, rel=1e-8, abs=1e-8)


def test_payload_sits_at_the_tool_point(arm):
    only_payload = Manipulator(load_config(overrides=ZERO_MASSES))
    m_p, g = 15.0, 9.81
    for q in random_poses(arm, 5, seed=70):
        jac = arm.jacobian(q)
        np.testing.assert_allclose(only_payload.mass_matrix(q), m_p * jac.T @ jac, atol=1e-12)
        height = arm.tool_position(q)[1]
        assert only_payload.potential_energy(q) == pytest.approx(m_p * g * height, rel=1e-13)


def test_bias_forces_shape_errors(arm):
    with pytest.raises(ValueError, match=r"base: expected shape \(6,\), got \(5,\)"):
        arm.bias_forces(np.full(3, 1.5), np.zeros(3), np.zeros(5))
    with pytest.raises(ValueError, match=r"qd: expected shape \(3,\)"):
        arm.bias_forces(np.full(3, 1.5), np.zeros((3, 1)), np.zeros(6))


def test_kernel_writes_the_same_as_the_methods(arm):
    q, qd = np.array([1.9, 1.6, 0.1]), np.array([0.3, -0.2, 0.1])
    base = np.array([0.01, 0.1, -0.5, 0.05, 0.1, -0.3])
    mm, b = np.full((3, 3), np.nan), np.full(3, np.nan)
    mass_bias_kernel(q, qd, base, arm.mech, mm, b)
    np.testing.assert_array_equal(mm, arm.mass_matrix(q))
    np.testing.assert_array_equal(b, arm.bias_forces(q, qd, base))


# --- cylinders ----------------------------------------------------------------------------------


def reference_cylinder_lengths(q, p) -> np.ndarray:
    """Pin-to-pin lengths with every lug placed in {b} directly."""
    q1, q2, q3 = q
    knuckle = p.L1 * np.array([math.cos(q1), math.sin(q1)])
    a1 = q1 + p.cyl1_bracket
    boom_lug = p.R1 * np.array([math.cos(a1), math.sin(a1)])
    rot = np.array([[math.cos(q1), -math.sin(q1)], [math.sin(q1), math.cos(q1)]])
    inner_lug = knuckle + rot @ np.array(p.cyl2_mount)
    a2 = q1 - q2 + p.cyl2_bracket
    outer_lug = knuckle + p.R2 * np.array([math.cos(a2), math.sin(a2)])
    return np.array(
        [
            np.linalg.norm(boom_lug - np.array(p.cyl1_base)),
            np.linalg.norm(outer_lug - inner_lug),
            p.cyl3_length_at_zero + q3,
        ]
    )


def test_cylinder_lengths_match_lugs_placed_in_the_base_frame(arm, par):
    for q in random_poses(arm, 20, seed=80):
        np.testing.assert_allclose(
            arm.cylinder_lengths(q), reference_cylinder_lengths(q, par), atol=1e-14
        )


def test_cylinder_jacobian_matches_central_differences(arm):
    step = 1e-6
    for q in random_poses(arm, 20, seed=81):
        fd = np.empty((3, 3))
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = step
            fd[:, j] = (arm.cylinder_lengths(q + dq) - arm.cylinder_lengths(q - dq)) / (2 * step)
        np.testing.assert_allclose(arm.cylinder_jacobian(q), fd, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("joint", "sign", "lever_min"), [(0, 1, 0.5 * 0.28), (1, -1, 0.5 * 0.10), (2, 1, 1.0)]
)
def test_lever_arms_are_healthy_with_a_constant_sign(arm, joint, sign, lever_min):
    _, levers = arm.cylinder_sweep(joint)
    assert np.all(sign * levers >= lever_min - 1e-12)


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_joint_limits_fall_just_inside_the_strokes(arm, joint):
    lengths, _ = arm.cylinder_sweep(joint)
    closed, stroke = arm.closed_lengths[joint], arm.strokes[joint]
    piston = lengths - closed
    margins = np.array([piston.min(), stroke - piston.max()])
    assert np.all(margins > 0.0) and np.all(margins <= 0.010), margins
    assert closed - stroke >= 0.10  # eyes, piston and rod guide: a plausible dead length
