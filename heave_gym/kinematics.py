"""Kinematics of the manipulator in its base frame {b}, and the packed mechanics vector.

Frame {b} has its origin at joint 1 (point A), x along the platform and y up when the
platform is level. q = (q1, q2, q3): q1 the inner boom's angle from x, q2 the knuckle angle
(the outer boom points along u = (cos(q1-q2), sin(q1-q2))), q3 the telescope's extension.
The knuckle is at K = L1 (cos q1, sin q1) and the tool point at K + (L2 + q3) u, (1)-(2).

The compiled kernels take the parameters as one float64 vector ``mech`` built by
:func:`pack_mechanics` from the ``manipulator`` section of the parameter file. Its layout
(``MECH_*`` are the module's index constants; a "[3]" entry holds joints 1-3 in order):

==========================  =====  =================================================  ==========
index constant              size   meaning                                            unit
==========================  =====  =================================================  ==========
MECH_L1                     1      inner boom length L1                               m
MECH_L2                     1      outer boom length L2 (knuckle to tool, q3 = 0)     m
MECH_R1                     1      joint 1 to cylinder 1's boom lug                   m
MECH_R2                     1      knuckle to cylinder 2's outer-boom lug             m
MECH_E                      1      base point A to pitch centre, e of (32)            m
MECH_G                      1      gravity                                            m/s^2
MECH_M_INNER, _C_, _I_      1 each inner boom mass, COM distance from A, inertia     kg, m, kg m^2
MECH_M_OUTER, _C_, _I_      1 each outer boom mass, COM distance from K, inertia     kg, m, kg m^2
MECH_M_TELE, _C_, _I_       1 each extension mass, COM distance from K at q3 = 0, I  kg, m, kg m^2
MECH_M_PAYLOAD              1      payload point mass at the tool point               kg
MECH_CYL1_X, MECH_CYL1_Y    1 each cylinder 1's base lug in {b}                       m
MECH_CYL1_COS, _SIN         1 each cos, sin of cylinder 1's bracket angle on the boom  -
MECH_CYL2_X, MECH_CYL2_Y    1 each cylinder 2's inner-boom lug, inner-boom frame at K m
MECH_CYL2_COS, _SIN         1 each cos, sin of cylinder 2's bracket angle on the       -
                                   outer boom
MECH_CYL3_L0                1      cylinder 3's length at q3 = 0                      m
MECH_L_CLOSED               [3]    cylinders' closed (fully retracted) lengths        m
MECH_STROKE                 [3]    cylinders' strokes                                 m
MECH_Q_MIN, MECH_Q_MAX      [3]    joint limits y^L, y^U (paper's table)              rad, rad, m
MECH_QD_MIN, MECH_QD_MAX    [3]    joint speed limits v^L, v^U of (11)                rad/s, m/s
==========================  =====  =================================================  ==========

``MECH_SIZE`` is the vector's length.
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config

__all__ = [
    "MECH_CYL1_COS",
    "MECH_CYL1_SIN",
    "MECH_CYL1_X",
    "MECH_CYL1_Y",
    "MECH_CYL2_COS",
    "MECH_CYL2_SIN",
    "MECH_CYL2_X",
    "MECH_CYL2_Y",
    "MECH_CYL3_L0",
    "MECH_C_INNER",
    "MECH_C_OUTER",
    "MECH_C_TELE",
    "MECH_E",
    "MECH_G",
    "MECH_I_INNER",
    "MECH_I_OUTER",
    "MECH_I_TELE",
    "MECH_L1",
    "MECH_L2",
    "MECH_L_CLOSED",
    "MECH_M_INNER",
    "MECH_M_OUTER",
    "MECH_M_PAYLOAD",
    "MECH_M_TELE",
    "MECH_QD_MAX",
    "MECH_QD_MIN",
    "MECH_Q_MAX",
    "MECH_Q_MIN",
    "MECH_R1",
    "MECH_R2",
    "MECH_SIZE",
    "MECH_STROKE",
    "jacobian_kernel",
    "pack_mechanics",
    "tool_position_kernel",
    "tool_velocity_kernel",
]

MECH_L1 = 0
MECH_L2 = 1
MECH_R1 = 2
MECH_R2 = 3
MECH_E = 4
MECH_G = 5
MECH_M_INNER = 6
MECH_C_INNER = 7
MECH_I_INNER = 8
MECH_M_OUTER = 9
MECH_C_OUTER = 10
MECH_I_OUTER = 11
MECH_M_TELE = 12
MECH_C_TELE = 13
MECH_I_TELE = 14
MECH_M_PAYLOAD = 15
MECH_CYL1_X = 16
MECH_CYL1_Y = 17
MECH_CYL1_COS = 18
MECH_CYL1_SIN = 19
MECH_CYL2_X = 20
MECH_CYL2_Y = 21
MECH_CYL2_COS = 22
MECH_CYL2_SIN = 23
MECH_CYL3_L0 = 24
MECH_L_CLOSED = 25
MECH_STROKE = 28
MECH_Q_MIN = 31
MECH_Q_MAX = 34
MECH_QD_MIN = 37
MECH_QD_MAX = 40
MECH_SIZE = 43

_SCALARS = {
    MECH_L1: "L1",
    MECH_L2: "L2",
    MECH_R1: "R1",
    MECH_R2: "R2",
    MECH_E: "e",
    MECH_G: "g",
    MECH_M_INNER: "m_inner",
    MECH_C_INNER: "c_inner",
    MECH_I_INNER: "I_inner",
    MECH_M_OUTER: "m_outer",
    MECH_C_OUTER: "c_outer",
    MECH_I_OUTER: "I_outer",
    MECH_M_TELE: "m_tele",
    MECH_C_TELE: "c_tele",
    MECH_I_TELE: "I_tele",
    MECH_M_PAYLOAD: "m_payload",
    MECH_CYL3_L0: "cyl3_length_at_zero",
}
_VECTORS = {
    MECH_CYL1_X: "cyl1_base",
    MECH_CYL2_X: "cyl2_mount",
    MECH_L_CLOSED: "cyl_closed_length",
    MECH_STROKE: "cyl_stroke",
    MECH_Q_MIN: "q_min",
    MECH_Q_MAX: "q_max",
    MECH_QD_MIN: "qd_min",
    MECH_QD_MAX: "qd_max",
}


def pack_mechanics(config: Config) -> np.ndarray:
    """The float64 vector ``mech`` (layout in the module docstring) from a root Config."""
    section = config.manipulator
    mech = np.zeros(MECH_SIZE)
    for index, key in _SCALARS.items():
        mech[index] = section[key]
    for index, key in _VECTORS.items():
        values = section[key]
        mech[index : index + len(values)] = values
    mech[MECH_CYL1_COS] = math.cos(section.cyl1_bracket)
    mech[MECH_CYL1_SIN] = math.sin(section.cyl1_bracket)
    mech[MECH_CYL2_COS] = math.cos(section.cyl2_bracket)
    mech[MECH_CYL2_SIN] = math.sin(section.cyl2_bracket)
    return mech


@kernel
def tool_position_kernel(q: np.ndarray, mech: np.ndarray) -> tuple[float, float]:
    """Tool point (x, y) in {b}, eqs (1)-(2). q: (3,), mech: (MECH_SIZE,)."""
    reach = mech[MECH_L2] + q[2]
    a12 = q[0] - q[1]
    x = mech[MECH_L1] * math.cos(q[0]) + reach * math.cos(a12)
    y = mech[MECH_L1] * math.sin(q[0]) + reach * math.sin(a12)
    return x, y


@kernel
def jacobian_kernel(q: np.ndarray, mech: np.ndarray, jac: np.ndarray) -> None:
    """Tool-point Jacobian J = ∂f/∂q of (5), entries as printed in the paper, into jac (2, 3)."""
    l1 = mech[MECH_L1]
    reach = mech[MECH_L2] + q[2]
    c1 = math.cos(q[0])
    s1 = math.sin(q[0])
    c12 = math.cos(q[0] - q[1])
    s12 = math.sin(q[0] - q[1])
    jac[0, 0] = -l1 * s1 - s12 * reach
    jac[0, 1] = s12 * reach
    jac[0, 2] = c12
    jac[1, 0] = l1 * c1 + c12 * reach
    jac[1, 1] = -c12 * reach
    jac[1, 2] = s12


@kernel
def tool_velocity_kernel(q: np.ndarray, qd: np.ndarray, mech: np.ndarray) -> tuple[float, float]:
    """Tool-point velocity J(q) q̇ in {b}, eq (4). q, qd: (3,), mech: (MECH_SIZE,)."""
    l1 = mech[MECH_L1]
    reach = mech[MECH_L2] + q[2]
    c12 = math.cos(q[0] - q[1])
    s12 = math.sin(q[0] - q[1])
    spin = reach * (qd[0] - qd[1])
    xd = -l1 * math.sin(q[0]) * qd[0] - s12 * spin + c12 * qd[2]
    yd = l1 * math.cos(q[0]) * qd[0] + c12 * spin + s12 * qd[2]
    return xd, yd
