"""Kinematics: the paper's table, the packed layout, tool point (1)-(2) and Jacobian (5)."""

import math

import numpy as np
import pytest

from heave_gym import Manipulator, load_config
from heave_gym import kinematics as kin

PAPER_TABLE = {
    "L1": 0.93,
    "L2": 0.88,
    "R1": 0.28,
    "R2": 0.10,
    "q_min": (1.1, 0.98, 0.0),
    "q_max": (2.7, 2.2, 0.2),
}


@pytest.fixture(scope="module")
def arm() -> Manipulator:
    return Manipulator(load_config())


def random_poses(arm: Manipulator, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(arm.q_min, arm.q_max, size=(n, 3))


def test_paper_table_is_exact_and_cited():
    section = load_config().manipulator
    for key, value in PAPER_TABLE.items():
        assert section[key] == value, key
        assert section.source(key).startswith("paper, Table"), key


def test_every_other_manipulator_value_is_assumed_with_a_reason():
    section = load_config().manipulator
    for key in section:
        if key in PAPER_TABLE:
            continue
        source = section.source(key)
        assert source.startswith("assumed: ") and len(source) > 20, (key, source)


# Each packed entry written out by hand: (index constant, config key, element).
LAYOUT = [
    (kin.MECH.L1, "L1", None),
    (kin.MECH.L2, "L2", None),
    (kin.MECH.R1, "R1", None),
    (kin.MECH.R2, "R2", None),
    (kin.MECH.E, "e", None),
    (kin.MECH.G, "g", None),
    (kin.MECH.M_INNER, "m_inner", None),
    (kin.MECH.C_INNER, "c_inner", None),
    (kin.MECH.I_INNER, "I_inner", None),
    (kin.MECH.M_OUTER, "m_outer", None),
    (kin.MECH.C_OUTER, "c_outer", None),
    (kin.MECH.I_OUTER, "I_outer", None),
    (kin.MECH.M_TELE, "m_tele", None),
    (kin.MECH.C_TELE, "c_tele", None),
    (kin.MECH.I_TELE, "I_tele", None),
    (kin.MECH.M_PAYLOAD, "m_payload", None),
    (kin.MECH.CYL1_X, "cyl1_base", 0),
    (kin.MECH.CYL1_Y, "cyl1_base", 1),
    (kin.MECH.CYL2_X, "cyl2_mount", 0),
    (kin.MECH.CYL2_Y, "cyl2_mount", 1),
    (kin.MECH.CYL3_L0, "cyl3_length_at_zero", None),
    *[(kin.MECH.L_CLOSED + i, "cyl_closed_length", i) for i in range(3)],
    *[(kin.MECH.STROKE + i, "cyl_stroke", i) for i in range(3)],
    *[(kin.MECH.Q_MIN + i, "q_min", i) for i in range(3)],
    *[(kin.MECH.Q_MAX + i, "q_max", i) for i in range(3)],
    *[(kin.MECH.QD_MIN + i, "qd_min", i) for i in range(3)],
    *[(kin.MECH.QD_MAX + i, "qd_max", i) for i in range(3)],
]
DERIVED = [kin.MECH.CYL1_COS, kin.MECH.CYL1_SIN, kin.MECH.CYL2_COS, kin.MECH.CYL2_SIN]


def test_packed_layout_covers_every_slot_once():
    slots = sorted([index for index, _, _ in LAYOUT] + DERIVED)
    assert slots == list(range(kin.MECH_SIZE))


def test_pack_puts_each_value_at_its_index():
    cfg = load_config()
    section = cfg.manipulator
    mech = kin.pack_mechanics(cfg)
    assert mech.shape == (kin.MECH_SIZE,) and mech.dtype == np.float64
    for index, key, element in LAYOUT:
        value = section[key] if element is None else section[key][element]
        assert mech[index] == value, key
    assert mech[kin.MECH.CYL1_COS] == math.cos(section.cyl1_bracket)
    assert mech[kin.MECH.CYL1_SIN] == math.sin(section.cyl1_bracket)
    assert mech[kin.MECH.CYL2_COS] == math.cos(section.cyl2_bracket)
    assert mech[kin.MECH.CYL2_SIN] == math.sin(section.cyl2_bracket)


def test_pack_follows_overrides():
    mech = kin.pack_mechanics(load_config(overrides={"manipulator.m_payload": 3.5}))
    assert mech[kin.MECH.M_PAYLOAD] == 3.5


def test_tool_position_is_eqs_1_2(arm):
    for q1, q2, q3 in random_poses(arm, 20, seed=1):
        x = 0.93 * math.cos(q1) + (0.88 + q3) * math.cos(q1 - q2)
        y = 0.93 * math.sin(q1) + (0.88 + q3) * math.sin(q1 - q2)
        np.testing.assert_allclose(arm.tool_position([q1, q2, q3]), [x, y], rtol=0, atol=1e-15)


def test_jacobian_matches_central_differences(arm):
    step = 1e-6
    for q in random_poses(arm, 20, seed=2):
        fd = np.empty((2, 3))
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = step
            fd[:, j] = (arm.tool_position(q + dq) - arm.tool_position(q - dq)) / (2 * step)
        np.testing.assert_allclose(arm.jacobian(q), fd, rtol=0, atol=1e-9)


def test_jacobian_entries_as_printed_in_the_paper(arm):
    l1, l2 = 0.93, 0.88
    for q1, q2, q3 in random_poses(arm, 10, seed=3):
        s12, c12 = math.sin(q1 - q2), math.cos(q1 - q2)
        printed = [
            [-l1 * math.sin(q1) - s12 * (l2 + q3), s12 * (l2 + q3), c12],
            [l1 * math.cos(q1) + c12 * (l2 + q3), -c12 * (l2 + q3), s12],
        ]
        np.testing.assert_allclose(arm.jacobian([q1, q2, q3]), printed, rtol=0, atol=1e-15)


def test_tool_velocity_is_the_derivative_along_a_path(arm):
    rng = np.random.default_rng(4)
    mech = arm.mech
    step = 1e-6
    for q in random_poses(arm, 10, seed=5):
        qd = rng.normal(size=3)
        ahead = np.array(kin.tool_position_kernel(q + step * qd, mech))
        behind = np.array(kin.tool_position_kernel(q - step * qd, mech))
        fd = (ahead - behind) / (2 * step)
        np.testing.assert_allclose(kin.tool_velocity_kernel(q, qd, mech), fd, atol=1e-9)


@pytest.mark.parametrize("method", ["tool_position", "jacobian", "cylinder_lengths"])
def test_wrong_shape_names_the_argument(arm, method):
    with pytest.raises(ValueError, match=r"q: expected shape \(3,\), got \(2,\)"):
        getattr(arm, method)([1.0, 2.0])


def test_limits_are_copies(arm):
    arm.q_min[0] = 99.0
    assert arm.q_min[0] == 1.1
    np.testing.assert_array_equal(arm.q_max, [2.7, 2.2, 0.2])
    assert np.all(arm.qd_min < 0) and np.all(arm.qd_max > 0)
