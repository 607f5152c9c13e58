"""Property-based tests (hypothesis) over what a user can hand the package: parameter
overrides within the schema, parameter files, and actions. None may crash with anything but a
:class:`ConfigError` or ``ValueError`` naming the problem, put a NaN or inf into an observation
or a reward, or hang (each example has a deadline). numpy's overflow warnings at extreme
parameter values are expected and silenced here; what counts is what reaches the user."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import heave_gym
from heave_gym.config import ConfigError, load_config

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

DEFAULT = load_config()
META = DEFAULT._meta
#: leaves whose values choose a mode rather than a number (covered by their own tests)
SKIP = {"waves.kind", "waves.csv_path", "waves.preset", "env.residual_mode"}
LEAVES = sorted(k for k in META if k not in SKIP)
SETTINGS = settings(max_examples=60, deadline=20_000, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])  # fmt: skip


def _number(spec: dict, default: float | int) -> st.SearchStrategy:
    """Numbers the leaf's bounds accept: the bounds themselves, magnitudes from tiny to huge,
    and the default's neighbourhood."""
    lo = spec.get("min", spec.get("gt", -math.inf))
    hi = spec.get("max", spec.get("lt", math.inf))
    if isinstance(default, int) and not isinstance(default, bool):
        return st.integers(int(max(lo, -(10**6))), int(min(hi, 10**6)))
    edges = [v for v in (lo, hi) if math.isfinite(v)]
    specials = [v * s for v in (1e-300, 1e-9, 1e-3, 1.0, 1e3, 1e9, 1e300) for s in (1, -1)]
    near = [default * f for f in (0.0, 0.5, 2.0, 10.0)]
    floats = st.sampled_from(edges + specials + near) | st.floats(
        min_value=max(lo, -1e12), max_value=min(hi, 1e12), allow_nan=False
    )
    return floats.filter(lambda v: lo <= v <= hi and not (v == lo and "gt" in spec)
                         and not (v == hi and "lt" in spec))  # fmt: skip


@st.composite
def overrides(draw: st.DrawFn) -> dict:
    key = draw(st.sampled_from(LEAVES))
    spec, default = META[key], META[key]["value"]
    if isinstance(default, bool):
        value = draw(st.booleans())
    elif isinstance(default, str):
        value = draw(st.sampled_from(list(spec.get("choices", [default]))))
    elif isinstance(default, tuple):
        value = [draw(_number(spec, d)) for d in default]
    else:
        value = draw(_number(spec, default))
    return {key: value}


@SETTINGS
@given(overrides(), st.integers(0, 2**32))
def test_any_accepted_override_runs_or_fails_through_the_documented_termination(ov, seed):
    try:
        env = gym.make("HeaveComp-v0", config=ov, randomize=bool(seed % 2))
        obs, _ = env.reset(seed=seed)
    except ConfigError:
        return  # refused by a cross-check, naming the key
    assert np.all(np.isfinite(obs))
    rng = np.random.default_rng(seed)
    for _ in range(3):
        obs, reward, terminated, _, info = env.step(rng.uniform(-1, 1, 3))
        assert np.all(np.isfinite(obs)) and np.isfinite(np.float32(reward))
        if terminated:
            assert "failure" in info
            break


def _extremes(default: float | int) -> list[float | int]:
    if isinstance(default, int):
        return [0, 1, -1, 10**6, 10**9, -(10**9)]
    scale = abs(default) or 1.0
    return [0.0, 1e-300, 1e-9, -1e-3, -1.0, -1e300, 1e300, 1e3 * scale, 1e6 * scale]


def _runs_or_fails_cleanly(config: heave_gym.Config) -> None:
    env = gym.make("HeaveComp-v0", config=config)
    obs, _ = env.reset(seed=1)
    assert np.all(np.isfinite(obs))
    for _ in range(3):
        obs, reward, terminated, *_ = env.step(np.ones(env.action_space.shape))
        assert np.all(np.isfinite(obs)) and np.isfinite(np.float32(reward))
        if terminated:
            break


def _numeric(key: str) -> bool:
    """A leaf of plain numbers (faults.schedule, a list of mappings: tests/test_faults.py)."""
    if "entries" in META[key]:
        return False
    default = META[key]["value"]
    first = default[0] if isinstance(default, tuple) else default
    return not isinstance(first, bool | str)


@pytest.mark.slow
@pytest.mark.parametrize("key", [k for k in LEAVES if _numeric(k)])
def test_every_numeric_leaf_at_its_extremes_runs_or_is_refused(key: str):
    """Each numeric leaf alone at zero, tiny, negative and huge values (all entries of a
    list alike): refused by the schema (a ConfigError naming it), or an episode that steps
    with finite numbers or ends through the documented failure. (One case a leaf: the
    extremes that stiffen the plant make the adaptive stepper take its smallest steps.)"""
    default = META[key]["value"]
    first = default[0] if isinstance(default, tuple) else default
    failures = []
    for value in _extremes(first):
        given = [value] * len(default) if isinstance(default, tuple) else value
        try:
            _runs_or_fails_cleanly(load_config(overrides={key: given}))
        except ConfigError:
            continue
        except Exception as exc:
            failures.append(f"{key}={value!r}: {type(exc).__name__}: {exc}")
    assert not failures, "\n".join(failures)


_scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
_trees = st.recursive(_scalars, lambda kids: st.lists(kids, max_size=3)
                      | st.dictionaries(st.text(max_size=8) | st.sampled_from(LEAVES), kids,
                                        max_size=3), max_leaves=12)  # fmt: skip


@settings(max_examples=150, deadline=5_000, derandomize=True)
@given(st.one_of(_trees.map(lambda t: yaml.safe_dump(t)), st.text(max_size=200),
                 st.binary(max_size=200)))  # fmt: skip
def test_any_parameter_file_loads_or_names_its_problem(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("p") / "params.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    try:
        load_config(path)
    except ConfigError as exc:  # names the file or the key path, in one line
        assert str(exc).strip() and "\n" not in str(exc).strip(), str(exc)


@pytest.fixture(scope="module")
def env_pair():
    envs = [gym.make("HeaveComp-v0") for _ in range(2)]
    for env in envs:
        env.reset(seed=1)
    return envs


_actions = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    st.lists(st.lists(st.floats(-2, 2), min_size=3, max_size=3), max_size=2),
    st.floats(), st.none(), st.text(max_size=5), st.integers(),
    st.lists(st.complex_numbers(), min_size=3, max_size=3),
)  # fmt: skip


@settings(max_examples=150, deadline=5_000, derandomize=True)
@given(_actions)
def test_any_action_steps_or_is_refused_changing_nothing(env_pair, action):
    env, twin = env_pair
    before = env.unwrapped.batch.sim.plant.state
    try:
        obs, reward, *_ = env.step(action)
    except ValueError as exc:
        assert str(exc).startswith("action:"), exc
        np.testing.assert_array_equal(env.unwrapped.batch.sim.plant.state, before)
        return
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    twin_obs, twin_reward, *_ = twin.step(np.clip(np.asarray(action, np.float64), -1, 1))
    np.testing.assert_array_equal(obs, twin_obs)
    assert reward == twin_reward


def test_the_override_strategy_reaches_every_leaf():
    assert len(LEAVES) > 100 and all(k in heave_gym.load_config().flat() for k in LEAVES)
