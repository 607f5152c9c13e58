"""Rigid-body dynamics and cylinder geometry of the manipulator on the moving base.

Bodies (planar, positions in {b}, see :mod:`heave_gym.kinematics` for the frame):

=============  ====================================  ====================  ==================
body           centre of mass p_k(q)                 absolute angle        inertia about COM
=============  ====================================  ====================  ==================
inner boom     c_inner (cos q1, sin q1)              φ_b + q1              I_inner
outer boom     K + c_outer u                         φ_b + q1 - q2         I_outer
extension      K + (c_tele + q3) u                   φ_b + q1 - q2         I_tele
payload        K + (L2 + q3) u  (the tool point)     (point mass)          0
=============  ====================================  ====================  ==================

Cylinders are not separate bodies: their masses are lumped into the booms that carry them
(parameter file). Base motion is ``base = (h, ḣ, ḧ, φ, φ̇, φ̈)`` (:data:`BASE_MOTION`, indices
``BASE.*``) with
A's global position x_A = [-e cos φ, h - e sin φ] (32), its derivative
ẋ_A = [e sin φ φ̇, ḣ - e cos φ φ̇] (docs/design.md's correction of (33)) and A(φ) of (31).

Equations of motion (docs/design.md, "The plant"): M(q) q̈ + b(q, q̇, base) = τ with
M = Σ m_k J_kᵀ J_k + I_k a_k a_kᵀ and
b = Σ m_k J_kᵀ (J̇_k q̇ + φ̈ S p_k + 2 φ̇ S J_k q̇ - φ̇² p_k + A(φ)(ẍ_A + g ŷ)) + I_k a_k φ̈.
τ holds the applied joint torques (joint 3: a force). The kernels evaluate this sum in
closed form. With e_K = (cos q1, sin q1), n_K = S e_K, n = S u, the bracket for a point at
K + r u (r = r0 + κ q3) is w = w_K + r (φ̈ n - Ω₂² u) + 2 ṙ Ω₂ n, where
w_K = -L1 Ω₁² e_K + L1 φ̈ n_K + A(φ)(ẍ_A + g ŷ), Ω₁ = φ̇ + q̇1 and Ω₂ = φ̇ + q̇1 - q̇2 are the
absolute angular speeds, and its Jacobian columns are (L1 n_K + r n, -r n, κ u). The sums
over the outer-boom bodies then only need Σm, Σ m r, Σ m r², Σ κ m and Σ κ m r.

Cylinders (docs/design.md "The plant", (17)-(18)): l_i(q_i) is the pin-to-pin length and
C(q) = diag(∂l_i/∂q_i) the paper's diag(R1 cos γ1, R2 cos γ2, 1).

- Cylinder 1 runs from a base lug P1 (fixed in {b}) to a lug on the inner boom at R1 from
  joint 1, a bracket angle δ1 off the boom axis. C_11 > 0: extending raises the boom.
- Cylinder 2 runs from a lug P2 fixed in the inner boom's frame (origin K, x along the inner
  boom) to a lug on the outer boom at R2 from the knuckle, δ2 off its axis. Both lugs are
  expressed in the inner boom's frame, so l_2 depends on q2 only. C_22 < 0: extending
  unfolds (raises) the outer boom, decreasing q2; both load-carrying cylinders push.
- Cylinder 3 lies along the telescope: l_3 = l_3(0) + q3, C_33 = 1.

Piston convention for the hydraulics: x_i = l_i(q) - l_closed,i ∈ [0, stroke_i],
ẋ_i = C_ii q̇_i and τ = C(q)ᵀ F, F the piston force (positive pushes the cylinder longer).

Mount-point design (values and reasons in ``params.yaml``; ``scripts/mechanics_design.py``
prints the check and ``tests/test_dynamics.py`` enforces it): over the whole joint box each
lever arm |C_ii| stays above 0.5 R_i with a constant sign, each closed length exceeds its
stroke by a dead length of at least 0.1 m, and the joint limits fall 0-10 mm inside the stroke
ends. Cylinder 1's geometry maximises the smallest lever arm over the 1.6 rad range of q1
(about 0.69 R1 is the best any base point gives); cylinder 2's bracket angle balances its
lever arms at the two q2 limits.
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config
from heave_gym.kinematics import MECH, jacobian_kernel, pack_mechanics, tool_position_kernel
from heave_gym.layout import Layout, field

__all__ = [
    "BASE",
    "BASE_MOTION",
    "BASE_SIZE",
    "Manipulator",
    "base_frame_acceleration",
    "cylinder_geometry",
    "cylinder_kernel",
    "kinetic_energy_kernel",
    "mass_bias_kernel",
    "mass_bias_terms",
    "mass_matrix_kernel",
    "potential_energy_kernel",
]

BASE_MOTION = Layout("base", "BASE", "Base motion (a row of the tick tables)", [
    field("H", "m", "heave h", label="h"),
    field("HD", "m/s", "heave rate ḣ", label="hd"),
    field("HDD", "m/s²", "heave acceleration ḧ", label="hdd"),
    field("PHI", "rad", "pitch φ", label="phi"),
    field("PHID", "rad/s", "pitch rate φ̇", label="phid"),
    field("PHIDD", "rad/s²", "pitch acceleration φ̈", label="phidd"),
])  # fmt: skip
BASE = BASE_MOTION.index
BASE_SIZE = BASE_MOTION.size


@kernel
def _angles(q: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """cos, sin of q1, of q1 - q2 and (from those, no further trig) of q2."""
    c1 = math.cos(q[0])
    s1 = math.sin(q[0])
    c12 = math.cos(q[0] - q[1])
    s12 = math.sin(q[0] - q[1])
    return c1, s1, c12, s12, c1 * c12 + s1 * s12, s1 * c12 - c1 * s12


@kernel
def _outer_sums(q3: float, mech: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """Σm, Σ m r, Σ m r², Σ κ m, Σ κ m r and ΣI over the outer boom, extension and payload."""
    m_o = mech[MECH.M_OUTER]
    m_t = mech[MECH.M_TELE]
    m_p = mech[MECH.M_PAYLOAD]
    r_o = mech[MECH.C_OUTER]
    r_t = mech[MECH.C_TELE] + q3
    r_p = mech[MECH.L2] + q3
    m_sum = m_o + m_t + m_p
    m_r = m_o * r_o + m_t * r_t + m_p * r_p
    m_rr = m_o * r_o * r_o + m_t * r_t * r_t + m_p * r_p * r_p
    m_k = m_t + m_p
    m_kr = m_t * r_t + m_p * r_p
    return m_sum, m_r, m_rr, m_k, m_kr, mech[MECH.I_OUTER] + mech[MECH.I_TELE]


@kernel
def _mass_entries(
    cq2: float, sq2: float, q3: float, mech: np.ndarray
) -> tuple[float, float, float, float, float]:
    """M11, M12, M13, M22, M33 (M23 = 0) of M = Σ m J_kᵀ J_k + I a_k a_kᵀ at (cos q2, sin q2)."""
    l1 = mech[MECH.L1]
    c_in = mech[MECH.C_INNER]
    m_sum, m_r, m_rr, m_k, _, i_sum = _outer_sums(q3, mech)
    m22 = m_rr + i_sum
    m11 = mech[MECH.M_INNER] * c_in * c_in + mech[MECH.I_INNER] + l1 * l1 * m_sum
    m11 += 2.0 * l1 * cq2 * m_r + m22
    m12 = -l1 * cq2 * m_r - m22
    m13 = -l1 * sq2 * m_k
    return m11, m12, m13, m22, m_k


@kernel
def _write_mass(m11: float, m12: float, m13: float, m22: float, m33: float, mm: np.ndarray) -> None:
    mm[0, 0] = m11
    mm[0, 1] = m12
    mm[0, 2] = m13
    mm[1, 0] = m12
    mm[1, 1] = m22
    mm[1, 2] = 0.0
    mm[2, 0] = m13
    mm[2, 1] = 0.0
    mm[2, 2] = m33


@kernel
def base_frame_acceleration(base: np.ndarray, mech: np.ndarray) -> tuple[float, float]:
    """Gravity and base acceleration felt in {b}, A(φ)(ẍ_A + g ŷ): x_A of (32) differentiated
    twice, A(φ) of (31). A function of the base alone: the integrator computes it once per
    base sample for the stages that share it."""
    e, g = mech[MECH.E], mech[MECH.G]
    cphi = math.cos(base[BASE.PHI])
    sphi = math.sin(base[BASE.PHI])
    phid = base[BASE.PHID]
    phidd = base[BASE.PHIDD]
    ax = e * (cphi * phid * phid + sphi * phidd)
    ay = base[BASE.HDD] + e * (sphi * phid * phid - cphi * phidd) + g
    return cphi * ax + sphi * ay, -sphi * ax + cphi * ay


@kernel
def mass_matrix_kernel(q: np.ndarray, mech: np.ndarray, mm: np.ndarray) -> None:
    """Mass matrix M(q) into mm (3, 3). q: (3,), mech: (MECH_SIZE,)."""
    _, _, _, _, cq2, sq2 = _angles(q)
    m11, m12, m13, m22, m33 = _mass_entries(cq2, sq2, q[2], mech)
    _write_mass(m11, m12, m13, m22, m33, mm)


@kernel
def mass_bias_kernel(
    q: np.ndarray,
    qd: np.ndarray,
    base: np.ndarray,
    mech: np.ndarray,
    mm: np.ndarray,
    b: np.ndarray,
) -> None:
    """M(q) into mm (3, 3) and b(q, q̇, base) into b (3,); q, qd: (3,), base: (BASE_SIZE,).

    docs/design.md's M q̈ + b = τ with the base terms of (31)-(33); closed form in the module
    docstring.
    """
    c1, s1, c12, s12, _, _ = _angles(q)
    felt = base_frame_acceleration(base, mech)
    m11, m12, m13, m22, m33, b[0], b[1], b[2] = mass_bias_terms(
        c1, s1, c12, s12, q[2], qd[0], qd[1], qd[2], base, felt, mech
    )
    _write_mass(m11, m12, m13, m22, m33, mm)


MassBias = tuple[float, float, float, float, float, float, float, float]


@kernel
def mass_bias_terms(
    c1: float,
    s1: float,
    c12: float,
    s12: float,
    q3: float,
    qd1: float,
    qd2: float,
    qd3: float,
    base: np.ndarray,
    felt: tuple[float, float],
    mech: np.ndarray,
) -> MassBias:
    """(M11, M12, M13, M22, M33, b1, b2, b3) of :func:`mass_bias_kernel` from cos, sin of q1
    and of q1 − q2, with ``felt`` = :func:`base_frame_acceleration` of ``base``. Scalars in and
    out: the integrator's right-hand side keeps them in registers."""
    l1 = mech[MECH.L1]
    c_in = mech[MECH.C_INNER]
    cq2, sq2 = c1 * c12 + s1 * s12, s1 * c12 - c1 * s12
    m11, m12, m13, m22, m33 = _mass_entries(cq2, sq2, q3, mech)
    gbx, gby = felt
    phidd = base[BASE.PHIDD]
    w1 = base[BASE.PHID] + qd1
    w2 = w1 - qd2
    m_sum, m_r, m_rr, m_k, m_kr, i_sum = _outer_sums(q3, mech)
    au = -l1 * w1 * w1 * cq2 - l1 * phidd * sq2 + c12 * gbx + s12 * gby
    an = -l1 * w1 * w1 * sq2 + l1 * phidd * cq2 - s12 * gbx + c12 * gby
    sum_wu = m_sum * au - m_r * w2 * w2
    sum_wn = m_sum * an + m_r * phidd + 2.0 * w2 * m_k * qd3
    sum_rwn = m_r * an + m_rr * phidd + 2.0 * w2 * m_kr * qd3
    inner = mech[MECH.M_INNER] * c_in * (c_in * phidd - s1 * gbx + c1 * gby)
    inner += mech[MECH.I_INNER] * phidd
    b1 = inner + l1 * (cq2 * sum_wn - sq2 * sum_wu) + sum_rwn + i_sum * phidd
    return m11, m12, m13, m22, m33, b1, -sum_rwn - i_sum * phidd, m_k * au - m_kr * w2 * w2


@kernel
def kinetic_energy_kernel(q: np.ndarray, qd: np.ndarray, mech: np.ndarray) -> float:
    """Kinetic energy ½ q̇ᵀ M(q) q̇ with the base at rest, J. q, qd: (3,)."""
    _, _, _, _, cq2, sq2 = _angles(q)
    m11, m12, m13, m22, m33 = _mass_entries(cq2, sq2, q[2], mech)
    v1, v2, v3 = qd[0], qd[1], qd[2]
    quad = m11 * v1 * v1 + m22 * v2 * v2 + m33 * v3 * v3
    return 0.5 * quad + v1 * (m12 * v2 + m13 * v3)


@kernel
def potential_energy_kernel(q: np.ndarray, phi: float, mech: np.ndarray) -> float:
    """Gravitational energy g Σ m_k y_k, heights from A, with the base at rest at pitch φ, J."""
    m_sum, m_r, _, _, _, _ = _outer_sums(q[2], mech)
    knuckle_moment = mech[MECH.M_INNER] * mech[MECH.C_INNER] + m_sum * mech[MECH.L1]
    height = knuckle_moment * math.sin(q[0] + phi) + m_r * math.sin(q[0] - q[1] + phi)
    return mech[MECH.G] * height


@kernel
def cylinder_geometry(
    c1: float, s1: float, c2: float, s2: float, q3: float, mech: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """(l1, l2, l3, C11, C22, C33): cylinder lengths l_i and C_ii = ∂l_i/∂q_i of (17)-(18)
    from cos, sin of q1 and of q2 (scalars, for the integrator's right-hand side)."""
    r1 = mech[MECH.R1]
    ux = c1 * mech[MECH.CYL1_COS] - s1 * mech[MECH.CYL1_SIN]
    uy = s1 * mech[MECH.CYL1_COS] + c1 * mech[MECH.CYL1_SIN]
    dx = r1 * ux - mech[MECH.CYL1_X]
    dy = r1 * uy - mech[MECH.CYL1_Y]
    l1 = math.sqrt(dx * dx + dy * dy)
    k1 = r1 * (dy * ux - dx * uy) / l1

    r2 = mech[MECH.R2]
    vx = mech[MECH.CYL2_COS] * c2 + mech[MECH.CYL2_SIN] * s2
    vy = mech[MECH.CYL2_SIN] * c2 - mech[MECH.CYL2_COS] * s2
    dx = r2 * vx - mech[MECH.CYL2_X]
    dy = r2 * vy - mech[MECH.CYL2_Y]
    l2 = math.sqrt(dx * dx + dy * dy)
    k2 = r2 * (dx * vy - dy * vx) / l2
    return l1, l2, mech[MECH.CYL3_L0] + q3, k1, k2, 1.0


@kernel
def cylinder_kernel(q: np.ndarray, mech: np.ndarray, lengths: np.ndarray, c: np.ndarray) -> None:
    """Cylinder lengths l_i(q) into lengths (3,) and C_ii = ∂l_i/∂q_i of (17)-(18) into c (3,)."""
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    lengths[0], lengths[1], lengths[2], c[0], c[1], c[2] = cylinder_geometry(
        c1, s1, c2, s2, q[2], mech
    )


def _vector(name: str, value: np.ndarray, size: int) -> np.ndarray:
    """``value`` as a float64 array of shape (size,), or ValueError naming ``name``."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    return array


class Manipulator:
    """The manipulator's mechanics with numpy-friendly methods around the compiled kernels.

    ``Manipulator(load_config())``. Every method takes q = (q1, q2, q3) in rad, rad, m and
    returns new arrays; ``base = (h, ḣ, ḧ, φ, φ̇, φ̈)`` in m, m/s, m/s², rad, rad/s, rad/s².
    """

    def __init__(self, config: Config) -> None:
        self._mech = pack_mechanics(config)

    @property
    def mech(self) -> np.ndarray:
        """A copy of the packed parameter vector (layout: :mod:`heave_gym.kinematics`)."""
        return self._mech.copy()

    def _slice(self, start: int) -> np.ndarray:
        return self._mech[start : start + 3].copy()

    @property
    def q_min(self) -> np.ndarray:
        """Lower joint limits y^L (rad, rad, m)."""
        return self._slice(MECH.Q_MIN)

    @property
    def q_max(self) -> np.ndarray:
        """Upper joint limits y^U (rad, rad, m)."""
        return self._slice(MECH.Q_MAX)

    @property
    def qd_min(self) -> np.ndarray:
        """Lower joint speed limits v^L of (11) (rad/s, rad/s, m/s)."""
        return self._slice(MECH.QD_MIN)

    @property
    def qd_max(self) -> np.ndarray:
        """Upper joint speed limits v^U of (11) (rad/s, rad/s, m/s)."""
        return self._slice(MECH.QD_MAX)

    @property
    def closed_lengths(self) -> np.ndarray:
        """Cylinders' fully retracted pin-to-pin lengths (m)."""
        return self._slice(MECH.L_CLOSED)

    @property
    def strokes(self) -> np.ndarray:
        """Cylinders' strokes (m)."""
        return self._slice(MECH.STROKE)

    def cylinder_sweep(self, joint: int, n: int = 401) -> tuple[np.ndarray, np.ndarray]:
        """Length l_i and lever C_ii of cylinder ``joint`` at ``n`` points from its joint's
        lower to upper limit, the other joints at mid-range (the mount design check)."""
        mid = 0.5 * (self.q_min + self.q_max)
        lengths, levers = np.empty(n), np.empty(n)
        for k, value in enumerate(np.linspace(self.q_min[joint], self.q_max[joint], n)):
            q = mid.copy()
            q[joint] = value
            lengths[k] = self.cylinder_lengths(q)[joint]
            levers[k] = self.cylinder_jacobian(q)[joint, joint]
        return lengths, levers

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """Tool point (x, y) in {b}, (1)-(2); shape (2,), m."""
        return np.array(tool_position_kernel(_vector("q", q, 3), self._mech))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tool-point Jacobian (5), shape (2, 3)."""
        jac = np.empty((2, 3))
        jacobian_kernel(_vector("q", q, 3), self._mech, jac)
        return jac

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), shape (3, 3), kg m², kg m and kg."""
        mm = np.empty((3, 3))
        mass_matrix_kernel(_vector("q", q, 3), self._mech, mm)
        return mm

    def bias_forces(self, q: np.ndarray, qd: np.ndarray, base: np.ndarray) -> np.ndarray:
        """b(q, q̇, base) with M q̈ + b = applied joint torques; shape (3,), N m, N m, N."""
        mm = np.empty((3, 3))
        b = np.empty(3)
        mass_bias_kernel(
            _vector("q", q, 3),
            _vector("qd", qd, 3),
            _vector("base", base, BASE_SIZE),
            self._mech,
            mm,
            b,
        )
        return b

    def _cylinders(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lengths = np.empty(3)
        c = np.empty(3)
        cylinder_kernel(_vector("q", q, 3), self._mech, lengths, c)
        return lengths, c

    def cylinder_lengths(self, q: np.ndarray) -> np.ndarray:
        """Pin-to-pin cylinder lengths l_i(q); shape (3,), m."""
        return self._cylinders(q)[0]

    def cylinder_jacobian(self, q: np.ndarray) -> np.ndarray:
        """C(q) = diag(∂l_i/∂q_i) of (17)-(18); shape (3, 3), m/rad, m/rad, 1."""
        return np.diag(self._cylinders(q)[1])

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """½ q̇ᵀ M q̇ with the base at rest, J."""
        return kinetic_energy_kernel(_vector("q", q, 3), _vector("qd", qd, 3), self._mech)

    def potential_energy(self, q: np.ndarray, phi: float = 0.0) -> float:
        """Gravitational energy, heights from A, with the base at rest at pitch ``phi``, J."""
        return potential_energy_kernel(_vector("q", q, 3), float(phi), self._mech)
