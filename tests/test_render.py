"""Side-view renderer: frames, cylinder geometry against the dynamics, limits, lifecycle."""

import gc
import warnings
import weakref
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from heave_gym import Manipulator, load_config
from heave_gym.controller import global_tool_position
from heave_gym.kinematics import MECH
from heave_gym.render import Renderer, cylinder_points

BASE = np.array([0.02, 0.0, 0.0, 0.05, 0.0, 0.0])


@pytest.fixture(scope="module")
def config():
    return load_config()


@pytest.fixture(scope="module")
def arm(config) -> Manipulator:
    return Manipulator(config)


@pytest.fixture(scope="module")
def renderer(config):
    r = Renderer(config)
    yield r
    r.close()


def _target(arm: Manipulator, q: np.ndarray, base: np.ndarray) -> np.ndarray:
    x, y = arm.tool_position(q)
    return np.array(global_tool_position(x, y, base[0], base[3], arm.mech[MECH.E]))


def test_cylinder_points_match_the_dynamics_cylinder_lengths(arm):
    rng = np.random.default_rng(3)
    for q in rng.uniform(arm.q_min, arm.q_max, size=(50, 3)):
        ends = cylinder_points(q, arm.mech)
        assert ends.shape == (3, 2, 2)
        lengths = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
        np.testing.assert_allclose(lengths, arm.cylinder_lengths(q), rtol=0, atol=1e-12)


def test_to_global_matches_the_controllers_global_tool_position(renderer, arm):
    points = np.random.default_rng(4).uniform(-1.0, 2.0, size=(20, 2))
    h, phi, e = 0.07, -0.12, arm.mech[MECH.E]
    expected = [global_tool_position(x, y, h, phi, e) for x, y in points]
    np.testing.assert_allclose(renderer.to_global(points, h, phi), expected, atol=1e-12)


@pytest.mark.parametrize("size", [(640, 480), (333, 250)])
def test_frame_shape_and_dtype(config, arm, size):
    width, height = size
    r = Renderer(config, width, height)
    try:
        q = np.array(config.sim.start_pose)
        errors = np.random.default_rng(0).normal(0.0, 2e-3, size=(500, 2))
        frame = r.frame(q, BASE, _target(arm, q, BASE), errors, 12.0)
    finally:
        r.close()
    assert frame.shape == (height, width, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > 10.0  # not a blank image


def test_frame_changes_with_q_and_repeats_exactly(renderer, config, arm):
    q = np.array(config.sim.start_pose)
    target = _target(arm, q, BASE)
    first = renderer.frame(q, BASE, target, np.zeros((0, 2)), 1.0)
    moved = renderer.frame(q + np.array([0.2, -0.1, 0.05]), BASE, target, np.zeros((0, 2)), 1.0)
    again = renderer.frame(q, BASE, target, np.zeros((0, 2)), 1.0)
    assert np.count_nonzero(np.any(first != moved, axis=-1)) > 500
    np.testing.assert_array_equal(first, again)


def test_empty_and_non_finite_error_traces_do_not_crash(renderer, config, arm):
    q = np.array(config.sim.start_pose)
    target = _target(arm, q, BASE)
    for errors in (np.zeros((0, 2)), [], np.full((30, 2), np.nan), [[np.inf, 0.0]]):
        frame = renderer.frame(q, BASE, target, errors, 0.0)
        assert frame.shape == (renderer.height, renderer.width, 3)


def test_limits_hold_the_joint_box_and_the_platform_envelope(renderer, config, arm):
    rng = np.random.default_rng(5)
    x0, x1, y0, y1 = renderer.limits
    hmax, pmax = config.platform.heave_max, config.platform.pitch_max
    corners = np.array(np.meshgrid(*zip(arm.q_min, arm.q_max, strict=True))).T.reshape(-1, 3)
    poses = np.concatenate([corners, rng.uniform(arm.q_min, arm.q_max, size=(200, 3))])
    for q in poses:
        h, phi = rng.choice([-hmax, hmax]), rng.uniform(-pmax, pmax)
        points = np.concatenate([cylinder_points(q, arm.mech).reshape(-1, 2),
                                 [arm.tool_position(q)]])  # fmt: skip
        g = renderer.to_global(points, h, phi)
        assert np.all((g[:, 0] > x0) & (g[:, 0] < x1) & (g[:, 1] > y0) & (g[:, 1] < y1))


def test_limits_follow_the_configuration(renderer):
    longer = Renderer(load_config(overrides={"manipulator.L1": 1.3, "platform.heave_max": 0.3}))
    x0, x1, y0, y1 = longer.limits
    longer.close()
    r0, r1, s0, s1 = renderer.limits
    assert y1 - y0 > s1 - s0 + 0.3 and x1 - x0 > r1 - r0


def test_human_mode_without_a_display_warns_once_and_does_nothing(config):
    plt.switch_backend("agg")
    before = plt.get_fignums()
    r = Renderer(config, 160, 120)
    frame = np.zeros((120, 160, 3), np.uint8)
    with pytest.warns(RuntimeWarning, match="no window"):
        r.show(frame)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.show(frame)
    r.close()
    assert plt.get_fignums() == before


def test_many_renderers_leak_no_figures(config, arm):
    before = plt.get_fignums()
    q = np.array(config.sim.start_pose)
    refs = []
    for _ in range(8):
        r = Renderer(config, 160, 120)
        r.frame(q, BASE, _target(arm, q, BASE), np.zeros((0, 2)), 0.0)
        refs.append(weakref.ref(r._figure))
        r.close()
        del r
    gc.collect()
    assert plt.get_fignums() == before
    assert all(ref() is None for ref in refs)


def test_render_fps_follows_the_agent_period_per_instance():
    import gymnasium as gym

    import heave_gym.env

    slow = gym.make("HeaveComp-v0", sim__dt_agent=0.04)
    default = gym.make("HeaveComp-v0")
    assert slow.metadata["render_fps"] == pytest.approx(25.0)
    assert default.metadata["render_fps"] == pytest.approx(1.0 / default.unwrapped.dt) == 50.0
    assert heave_gym.env.HeaveCompEnv.metadata["render_fps"] == 50  # the class is untouched


def test_human_mode_shows_frames_at_render_fps(monkeypatch):
    """With a window, each frame waits for its slot: frames 1 / render_fps apart in wall time,
    however fast the simulation runs (a fake clock: the simulation takes no time)."""
    import gymnasium as gym

    import heave_gym.env

    clock = {"t": 100.0}
    shown = []

    def sleep(seconds: float) -> None:
        clock["t"] += seconds

    fake = SimpleNamespace(perf_counter=lambda: clock["t"], sleep=sleep)
    monkeypatch.setattr(heave_gym.env, "time", fake)
    monkeypatch.setattr(Renderer, "showing", property(lambda self: True))
    monkeypatch.setattr(Renderer, "show", lambda self, frame: shown.append(clock["t"]))
    env = gym.make("HeaveComp-v0", render_mode="human", sim__dt_agent=0.04)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape))
    env.close()
    assert len(shown) == 6  # reset and five steps
    np.testing.assert_allclose(np.diff(shown), 0.04)
