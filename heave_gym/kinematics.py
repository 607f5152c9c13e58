"""Kinematics of the manipulator in its base frame {b}, and the packed mechanics vector.

Frame {b} has its origin at joint 1 (point A), x along the platform and y up when the
platform is level. q = (q1, q2, q3): q1 the inner boom's angle from x, q2 the knuckle angle
(the outer boom points along u = (cos(q1-q2), sin(q1-q2))), q3 the telescope's extension.
The knuckle is at K = L1 (cos q1, sin q1) and the tool point at K + (L2 + q3) u, (1)-(2).

The compiled kernels take the parameters as one float64 vector ``mech``, the layout
:data:`MECHANICS` (index constants ``MECH.*``; table in docs/design.md, "Packed rows") packed
from the ``manipulator`` section of the parameter file by :func:`pack_mechanics`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config
from heave_gym.layout import Field, Layout, field

__all__ = [
    "MECH",
    "MECHANICS",
    "MECH_SIZE",
    "jacobian_kernel",
    "pack_mechanics",
    "tool_position_kernel",
    "tool_velocity_kernel",
]

_M = "manipulator."


def _pick(key: str, i: int, f: Callable[[float], float] = float) -> Callable[[Config], float]:
    """The value: ``f`` of entry ``i`` of a list (or, i = -1, of a scalar) of the file."""
    return lambda c: f(c[key] if i < 0 else c[key][i])


def _m(name: str, unit: str, meaning: str, key: str, size: int = 1) -> Field:
    return field(name, unit, meaning, _M + key, size=size)


MECHANICS = Layout("mech", "MECH", "Mechanics", [
    _m("L1", "m", "inner boom length L1", "L1"),
    _m("L2", "m", "outer boom length L2 (knuckle to tool, q3 = 0)", "L2"),
    _m("R1", "m", "joint 1 to cylinder 1's boom lug", "R1"),
    _m("R2", "m", "knuckle to cylinder 2's outer-boom lug", "R2"),
    _m("E", "m", "base point A to pitch centre, e of (32)", "e"),
    _m("G", "m/s²", "gravity", "g"),
    _m("M_INNER", "kg", "inner boom mass", "m_inner"),
    _m("C_INNER", "m", "inner boom COM distance from A", "c_inner"),
    _m("I_INNER", "kg m²", "inner boom inertia about its COM", "I_inner"),
    _m("M_OUTER", "kg", "outer boom mass", "m_outer"),
    _m("C_OUTER", "m", "outer boom COM distance from K", "c_outer"),
    _m("I_OUTER", "kg m²", "outer boom inertia about its COM", "I_outer"),
    _m("M_TELE", "kg", "extension mass", "m_tele"),
    _m("C_TELE", "m", "extension COM distance from K at q3 = 0", "c_tele"),
    _m("I_TELE", "kg m²", "extension inertia about its COM", "I_tele"),
    _m("M_PAYLOAD", "kg", "payload point mass at the tool point", "m_payload"),
    field("CYL1_X", "m", "cylinder 1's base lug in {b}, x", _M + "cyl1_base",
          value=_pick(_M + "cyl1_base", 0)),
    field("CYL1_Y", "m", "cylinder 1's base lug in {b}, y", _M + "cyl1_base",
          value=_pick(_M + "cyl1_base", 1)),
    field("CYL1_COS", "1", "cos of cylinder 1's bracket angle on the boom", _M + "cyl1_bracket",
          value=_pick(_M + "cyl1_bracket", -1, math.cos)),
    field("CYL1_SIN", "1", "sin of cylinder 1's bracket angle on the boom", _M + "cyl1_bracket",
          value=_pick(_M + "cyl1_bracket", -1, math.sin)),
    field("CYL2_X", "m", "cylinder 2's inner-boom lug, inner-boom frame at K, x",
          _M + "cyl2_mount", value=_pick(_M + "cyl2_mount", 0)),
    field("CYL2_Y", "m", "cylinder 2's inner-boom lug, inner-boom frame at K, y",
          _M + "cyl2_mount", value=_pick(_M + "cyl2_mount", 1)),
    field("CYL2_COS", "1", "cos of cylinder 2's bracket angle on the outer boom",
          _M + "cyl2_bracket", value=_pick(_M + "cyl2_bracket", -1, math.cos)),
    field("CYL2_SIN", "1", "sin of cylinder 2's bracket angle on the outer boom",
          _M + "cyl2_bracket", value=_pick(_M + "cyl2_bracket", -1, math.sin)),
    _m("CYL3_L0", "m", "cylinder 3's length at q3 = 0", "cyl3_length_at_zero"),
    _m("L_CLOSED", "m", "cylinders' closed (fully retracted) lengths", "cyl_closed_length", 3),
    _m("STROKE", "m", "cylinders' strokes", "cyl_stroke", 3),
    _m("Q_MIN", "rad, rad, m", "joint limits y^L (paper's table)", "q_min", 3),
    _m("Q_MAX", "rad, rad, m", "joint limits y^U (paper's table)", "q_max", 3),
    _m("QD_MIN", "rad/s, rad/s, m/s", "joint speed limits v^L of (11)", "qd_min", 3),
    _m("QD_MAX", "rad/s, rad/s, m/s", "joint speed limits v^U of (11)", "qd_max", 3),
])  # fmt: skip
MECH = MECHANICS.index
MECH_SIZE = MECHANICS.size


def pack_mechanics(config: Config) -> np.ndarray:
    """The float64 vector ``mech`` (:data:`MECHANICS`) from a root Config."""
    return MECHANICS.pack(config)


@kernel
def tool_position_kernel(q: np.ndarray, mech: np.ndarray) -> tuple[float, float]:
    """Tool point (x, y) in {b}, eqs (1)-(2). q: (3,), mech: (MECH_SIZE,)."""
    reach = mech[MECH.L2] + q[2]
    a12 = q[0] - q[1]
    x = mech[MECH.L1] * math.cos(q[0]) + reach * math.cos(a12)
    y = mech[MECH.L1] * math.sin(q[0]) + reach * math.sin(a12)
    return x, y


@kernel
def jacobian_terms(
    q: np.ndarray, mech: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Tool-point Jacobian J = ∂f/∂q of (5), entries as printed in the paper, row by row:
    J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2]."""
    l1 = mech[MECH.L1]
    reach = mech[MECH.L2] + q[2]
    c1 = math.cos(q[0])
    s1 = math.sin(q[0])
    c12 = math.cos(q[0] - q[1])
    s12 = math.sin(q[0] - q[1])
    return -l1 * s1 - s12 * reach, s12 * reach, c12, l1 * c1 + c12 * reach, -c12 * reach, s12


@kernel
def jacobian_kernel(q: np.ndarray, mech: np.ndarray, jac: np.ndarray) -> None:
    """:func:`jacobian_terms` into jac (2, 3)."""
    jac[0, 0], jac[0, 1], jac[0, 2], jac[1, 0], jac[1, 1], jac[1, 2] = jacobian_terms(q, mech)


@kernel
def tool_velocity_kernel(q: np.ndarray, qd: np.ndarray, mech: np.ndarray) -> tuple[float, float]:
    """Tool-point velocity J(q) q̇ in {b}, eq (4). q, qd: (3,), mech: (MECH_SIZE,)."""
    l1 = mech[MECH.L1]
    reach = mech[MECH.L2] + q[2]
    c12 = math.cos(q[0] - q[1])
    s12 = math.sin(q[0] - q[1])
    spin = reach * (qd[0] - qd[1])
    xd = -l1 * math.sin(q[0]) * qd[0] - s12 * spin + c12 * qd[2]
    yd = l1 * math.cos(q[0]) * qd[0] + c12 * spin + s12 * qd[2]
    return xd, yd
