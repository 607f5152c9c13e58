"""HeaveComp-v0: registration, spaces, the classical controller at zero action, reward, episode
end, seeding, checkers, rendering, and the vectorized environments against N single ones."""

from __future__ import annotations

import copy
import inspect
import pickle
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import heave_gym
from heave_gym import core, simulation
from heave_gym.controller import ABLATIONS, CP, global_tool_position, pack_controller
from heave_gym.env import HeaveCompEnv
from heave_gym.sensors import N_NOISE, S, Y, Z
from heave_gym.simulation import Simulation, start_episode
from heave_gym.vector import HeaveCompVectorEnv

MODES = ("valve", "joint_velocity", "task_velocity")
SHORT = {"sim.episode_duration": 0.4}  # 20 agent steps


def rollout(env: gym.Env, actions: np.ndarray, **reset) -> dict[str, np.ndarray]:
    obs, _ = env.reset(**reset)
    out: dict[str, list] = {"obs": [obs], "reward": [], "tool_error": []}
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["tool_error"].append(info["tool_error"])
        if term or trunc:
            break
    return {k: np.array(v) for k, v in out.items()}


# --- 1./2. registration, arguments, docstring -------------------------------------------------


def test_import_registers_the_id() -> None:
    spec = gym.spec("HeaveComp-v0")
    assert spec.entry_point == "heave_gym.env:HeaveCompEnv"
    assert spec.vector_entry_point == "heave_gym.vector:HeaveCompVectorEnv"
    env = gym.make("HeaveComp-v0")
    assert isinstance(env.unwrapped, HeaveCompEnv)
    env.close()


def test_module_prefix_works_in_a_fresh_interpreter() -> None:
    code = textwrap.dedent("""
        import gymnasium as gym
        env = gym.make("heave_gym:HeaveComp-v0")
        obs, _ = env.reset(seed=0)
        print(type(env.unwrapped).__name__, obs.shape)
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split() == ["HeaveCompEnv", "(29,)"]


def test_keyword_dict_and_path_overrides(tmp_path: Path) -> None:
    assert gym.make("HeaveComp-v0", sim__dt_agent=0.04).unwrapped.dt == 0.04
    assert HeaveCompEnv({"sim.dt_agent": 0.04}).dt == 0.04
    assert HeaveCompEnv({"sim": {"dt_agent": 0.01}}).dt == 0.01
    path = tmp_path / "user.yaml"
    path.write_text("sim:\n  dt_agent: {value: 0.05}\n")
    assert HeaveCompEnv(str(path)).dt == 0.05
    with pytest.raises(heave_gym.ConfigError, match=r"sim\.dt_agnet"):
        HeaveCompEnv(sim__dt_agnet=0.04)
    with pytest.raises(heave_gym.ConfigError, match=r"sea_state: 'hurricane' is not one of"):
        HeaveCompEnv(sea_state="hurricane")
    with pytest.raises(heave_gym.ConfigError, match=r"env\.residual_mode"):
        HeaveCompEnv(residual_mode="torque")


def test_docstring_arguments_match_the_signature() -> None:
    doc = inspect.getdoc(HeaveCompEnv)
    table = doc.split("## Arguments")[1].split("##")[0]
    documented = re.findall(r"^\|\s*(\*\*)?(\w+)\s*\|", table, flags=re.M)
    names = [name for _, name in documented if name != "argument"]
    params = [p for p in inspect.signature(HeaveCompEnv.__init__).parameters if p != "self"]
    assert names == params
    for section in ("Action Space", "Observation Space", "Rewards", "Starting State",
                    "Episode End", "Arguments", "Version History"):  # fmt: skip
        assert f"## {section}" in doc


def test_observation_table_covers_the_space() -> None:
    table = inspect.getdoc(HeaveCompEnv).split("## Observation Space")[1].split("##")[0]
    covered: list[int] = []
    for cell in re.findall(r"^\|\s*(\d[\d,\- ]*?)\s*\|", table, flags=re.M):
        for part in cell.split(","):
            low, _, high = part.strip().partition("-")
            covered += range(int(low), int(high or (low if not _ else 26)) + 1)
    assert sorted(covered) == list(range(27))  # 0-25 and "26-" (the previous action)
    for mode, n in (("valve", 3), ("joint_velocity", 3), ("task_velocity", 2)):
        assert HeaveCompEnv(residual_mode=mode).observation_space.shape == (26 + n,)


# --- 3. actions ------------------------------------------------------------------------------


def simulation_alone(seed: int, n_steps: int, overrides: dict | None = None) -> np.ndarray:
    """Tool errors at the agent steps of the controller run without the env."""
    cfg = heave_gym.load_config(overrides=overrides)
    sim = Simulation(cfg, 1)
    start_episode(sim, 0, seed)
    return np.array([sim.run()[0, -1, core.LOG.E : core.LOG.E + 2] for _ in range(n_steps)])


@pytest.mark.parametrize("mode", MODES)
def test_zero_action_is_the_classical_controller(mode: str) -> None:
    env = HeaveCompEnv(residual_mode=mode)
    got = rollout(env, np.zeros((100, env.action_space.shape[0])), options={"wave_seed": 7})
    np.testing.assert_array_equal(got["tool_error"], simulation_alone(7, 100))


def test_pure_rl_zero_valve_action_is_the_passive_case() -> None:
    env = HeaveCompEnv(classical=False)
    got = rollout(env, np.zeros((100, 3)), options={"wave_seed": 7})
    passive = simulation_alone(7, 100, ABLATIONS["passive"])
    np.testing.assert_array_equal(got["tool_error"], passive)


def test_bad_actions_raise_and_large_ones_are_clipped() -> None:
    env = HeaveCompEnv()
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action: expected shape \(3,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([0.0, np.nan, 0.0]))
    a = rollout(env, np.full((10, 3), 5.0), seed=1)
    b = rollout(env, np.full((10, 3), 1.0), seed=1)
    np.testing.assert_array_equal(a["obs"], b["obs"])


def test_residual_acts_in_its_mode() -> None:
    """A constant residual changes the motion in each mode (it reaches the plant)."""
    for mode in MODES:
        env = HeaveCompEnv(residual_mode=mode)
        n = env.action_space.shape[0]
        zero = rollout(env, np.zeros((20, n)), options={"wave_seed": 3})
        push = rollout(env, np.full((20, n), 0.5), options={"wave_seed": 3})
        assert np.abs(push["tool_error"] - zero["tool_error"]).max() > 1e-4, mode


# --- 4./5. observations, reward, episode end ---------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_observations_stay_finite_inside_the_space(mode: str) -> None:
    env = HeaveCompEnv(residual_mode=mode, sea_state="rough")
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    previous = obs
    for _ in range(1500):  # 30 s of random residuals
        obs, r, term, _trunc, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(r)
        assert not np.shares_memory(obs, previous)
        previous = obs
        assert not term


def test_reward_terms_add_up_and_tool_error_is_true_global_error() -> None:
    env = HeaveCompEnv()
    env.reset(options={"wave_seed": 11})
    rng = np.random.default_rng(0)
    sim = env.batch.sim
    for k in range(300):
        _obs, r, _, _, info = env.step(rng.uniform(-1, 1, 3))
        parts = info["reward_tracking"] + info["reward_action"] + info["reward_joint_limit"]
        assert r == pytest.approx(parts, rel=1e-12, abs=1e-15)
        # the true error, rebuilt from the plant state and the exact base motion
        q = sim.plant.joint_positions()[0]
        base = sim.motions[0]((k + 1) * env.dt)
        xb, yb = env.batch.sim.plant.manipulator.tool_position(q)
        g = global_tool_position(xb, yb, base[0], base[3], heave_gym.load_config().manipulator.e)
        np.testing.assert_allclose(info["tool_error"], sim.target[0] - g,
                                   atol=1e-12)  # fmt: skip
    assert info["reward_action"] < 0.0


def test_truncation_at_the_episode_duration() -> None:
    env = HeaveCompEnv(SHORT)
    got = rollout(env, np.zeros((100, 3)), seed=0)
    assert len(got["reward"]) == 20


def test_numerical_failure_terminates_without_nan() -> None:
    env = HeaveCompEnv()
    _obs0, _ = env.reset(seed=0)
    env.batch.sim.plant.x[0, core.X.PA] = np.inf  # a diverged integrator
    obs, r, term, trunc, info = env.step(np.zeros(3))
    assert term and not trunc and "failure" in info
    assert np.all(np.isfinite(obs)) and np.isfinite(r) and np.all(np.isfinite(info["tool_error"]))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    env.step(np.zeros(3))


# --- 6. seeding and randomisation -------------------------------------------------------------


def test_reset_seed_reproduces_the_episode() -> None:
    env = HeaveCompEnv()
    actions = np.random.default_rng(0).uniform(-1, 1, (50, 3))
    a = rollout(env, actions, seed=5)
    b = rollout(env, actions, seed=5)
    c = rollout(env, actions, seed=6)
    np.testing.assert_array_equal(a["obs"], b["obs"])
    assert not np.array_equal(a["obs"], c["obs"])


def test_sensor_noise_is_the_episode_generators_draws_tick_by_tick() -> None:
    """The compiled loop draws N_NOISE standard normals per tick from each environment's own
    generator: the pressure transducers and the potentiometer read the true value plus std
    times exactly numpy's draws of a generator seeded alike, tick by tick, in a batch of two
    where the other environment draws too; the generator is left where numpy's would be."""
    cfg = heave_gym.load_config()
    sim = Simulation(cfg, 2)
    start_episode(sim, 0, 3)
    start_episode(sim, 1, 4)
    _, sensors_rng, _ = simulation.episode_rngs(4)
    sp = sim.sp[1]
    for _ in range(30):
        x = sim.plant.state[1].copy()  # the true state the sensors sample at the tick's start
        sim.run(1)
        z = sensors_rng.standard_normal(N_NOISE)
        y = sim.y[1]
        p_a, p_b = x[core.X.PA : core.X.PA + 3], x[core.X.PB : core.X.PB + 3]
        scale = max(p_a.max(), p_b.max()) * 1e-15  # the rounding of p + std z
        noise_a, noise_b = sp[S.PRESSURE] * z[Z.PA : Z.PA + 3], sp[S.PRESSURE] * z[Z.PB : Z.PB + 3]
        np.testing.assert_allclose(y[Y.PA : Y.PA + 3] - p_a, noise_a, atol=scale)
        np.testing.assert_allclose(y[Y.PB : Y.PB + 3] - p_b, noise_b, atol=scale)
        assert y[Y.Q + 2] - x[core.X.Q + 2] == pytest.approx(sp[S.POT] * z[Z.POT], abs=1e-15)
    assert sim._rngs[1].bit_generator.state == sensors_rng.bit_generator.state


def test_deep_copied_and_unpickled_envs_go_on_alone() -> None:
    """A copy continues the episode exactly as the original does, from its own generators:
    stepping one first does not change the other's numbers (the compiled loop draws through
    each copy's own generator pointers)."""
    env = gym.make("HeaveComp-v0")
    env.reset(seed=1)
    action = np.full(3, 0.2, np.float32)
    for _ in range(5):
        env.step(action)
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env.unwrapped))]
    ours = [env.step(action) for _ in range(10)]
    for twin in twins:
        theirs = [twin.step(action) for _ in range(10)]
        for (obs, reward, *_), (obs_twin, reward_twin, *_) in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(obs, obs_twin)
            assert reward == reward_twin


def test_one_generator_for_two_environments_is_refused() -> None:
    sim = Simulation(heave_gym.load_config(), 2)
    start_episode(sim, 0, 3)
    rng = np.random.default_rng(1)
    sim.reset(1, sim.motions[0], rng)
    with pytest.raises(ValueError, match="rng: already the sensor-noise generator"):
        sim.reset(0, sim.motions[0], rng)


def test_seeded_episode_is_identical_in_a_fresh_process() -> None:
    code = textwrap.dedent("""
        import numpy as np, heave_gym, gymnasium as gym
        env = gym.make("HeaveComp-v0")
        env.reset(seed=123)
        for _ in range(50):
            obs, r, *_ = env.step(np.full(3, 0.3))
        print(repr(float(r)), obs.tobytes().hex())
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    env = gym.make("HeaveComp-v0")
    env.reset(seed=123)
    for _ in range(50):
        obs, r, *_ = env.step(np.full(3, 0.3))
    assert run.stdout.split() == [repr(float(r)), obs.tobytes().hex()]


def test_options_pick_sea_state_and_wave_seed() -> None:
    env = HeaveCompEnv()
    _, info = env.reset(seed=0, options={"sea_state": "rough", "wave_seed": 42})
    assert info == {"wave_seed": 42, "sea_state": "rough"}
    _, info = env.reset(seed=0)
    assert info["wave_seed"] >= 100_000  # drawn seeds stay clear of the held-out ones
    with pytest.raises(ValueError, match="unknown keys"):
        env.reset(options={"seed": 1})


def test_randomisation_is_off_by_default_and_within_ranges() -> None:
    cfg = heave_gym.load_config()
    assert "randomization" not in HeaveCompEnv().reset(seed=0)[1]
    env = HeaveCompEnv(randomize=True)
    draws = [env.reset(seed=s)[1]["randomization"] for s in range(20)]
    for name in draws[0]:
        low, high = cfg.env.randomize[name]
        values = [d[name] for d in draws]
        assert all(low <= v <= high for v in values) and len(set(values)) == 20, name
    again = env.reset(seed=3)[1]["randomization"]
    assert again == draws[3]
    mech = env.batch.sim.plant.mech[0]
    assert mech[heave_gym.kinematics.MECH.M_PAYLOAD] == again["payload"]
    nominal = slice(CP.MECH, CP.MECH + heave_gym.kinematics.MECH_SIZE)  # the controller's model
    assert np.all(env.batch.sim.cp[0, nominal] == HeaveCompEnv().batch.sim.cp[0, nominal])
    assert np.all(env.batch.sim.cp[0, nominal] == pack_controller(cfg)[nominal])


# --- 7. checkers and subprocess vector envs ----------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("classical", [True, False])
def test_gymnasium_and_sb3_env_checkers(mode: str, classical: bool) -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("HeaveComp-v0", residual_mode=mode, classical=classical)
    gym_check(env.unwrapped, skip_render_check=True)
    sb3_check(HeaveCompEnv(residual_mode=mode, classical=classical), warn=True)


@pytest.mark.slow(seconds=7)
def test_sb3_subprocess_vec_env_with_default_start_method() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("heave_gym:HeaveComp-v0", n_envs=4, vec_env_cls=SubprocVecEnv, seed=0)
    try:
        obs = venv.reset()
        assert obs.shape == (4, 29)
        for _ in range(5):
            obs, _rewards, _dones, infos = venv.step(np.zeros((4, 3)))
        assert np.all(np.isfinite(obs)) and len(infos) == 4 and "tool_error" in infos[0]
    finally:
        venv.close()


# --- 8. rendering -----------------------------------------------------------------------------


def test_rgb_array_render() -> None:
    env = gym.make("HeaveComp-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(3))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


# --- 9. vectorized environments ---------------------------------------------------------------


def singles(n: int, seed: int, actions: np.ndarray, overrides: dict) -> list[dict]:
    """Each of n single envs with Gymnasium's NEXT_STEP autoreset done by hand."""
    out = []
    for i in range(n):
        env = HeaveCompEnv(overrides)
        obs, _ = env.reset(seed=seed + i)
        rows: dict[str, list] = {"obs": [obs], "reward": [], "done": []}
        done = False
        for a in actions[:, i]:
            if done:
                obs, _ = env.reset()
                r, done_now = 0.0, False
            else:
                obs, r, term, trunc, _ = env.step(a)
                done_now = term or trunc
            rows["obs"].append(obs)
            rows["reward"].append(r)
            rows["done"].append(done_now)
            done = done_now
        out.append({k: np.array(v) for k, v in rows.items()})
    return out


def test_vector_env_equals_single_envs_with_autoreset() -> None:
    n, steps = 3, 45
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 3))
    envs = gym.make_vec("HeaveComp-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        **{k.replace(".", "__"): v for k, v in SHORT.items()})  # fmt: skip
    assert isinstance(envs.unwrapped, HeaveCompVectorEnv)
    obs, _ = envs.reset(seed=10)
    rows = {"obs": [obs], "reward": [], "done": []}
    for a in actions:
        obs, r, term, trunc, _info = envs.step(a)
        rows["obs"].append(obs)
        rows["reward"].append(r)
        rows["done"].append(term | trunc)
    ref = singles(n, 10, actions, SHORT)
    for i in range(n):
        np.testing.assert_array_equal(np.array(rows["obs"])[:, i], ref[i]["obs"])
        np.testing.assert_array_equal(np.array(rows["reward"])[:, i], ref[i]["reward"])
        np.testing.assert_array_equal(np.array(rows["done"])[:, i], ref[i]["done"])
    assert np.array(rows["done"]).sum() >= 2 * n  # autoreset really happened


@pytest.mark.parametrize("mode", list(AutoresetMode), ids=lambda m: m.name)
def test_each_autoreset_mode_gives_what_gymnasiums_sync_vector_env_gives(mode) -> None:
    """The batched env in each of Gymnasium's autoreset modes against Gymnasium's own
    SyncVectorEnv of single envs in that mode: observations, rewards, endings, the final
    observations of SAME_STEP, masked resets (DISABLED's way), bit for bit."""
    n, steps = 3, 50
    kwargs = {k.replace(".", "__"): v for k, v in SHORT.items()}
    ours = gym.make_vec("HeaveComp-v0", n, "vector_entry_point", autoreset_mode=mode, **kwargs)
    ref = gym.make_vec("HeaveComp-v0", n, "sync", vector_kwargs={"autoreset_mode": mode},
                       **kwargs)  # fmt: skip
    assert ours.autoreset_mode == mode and ours.metadata["autoreset_mode"] == mode
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 3))
    np.testing.assert_array_equal(ours.reset(seed=10)[0], ref.reset(seed=10)[0])
    ended = 0
    for k, a in enumerate(actions):
        if k == 7:  # the second env starts again: its episodes end at other steps
            mask = np.array([False, True, False])
            np.testing.assert_array_equal(ours.reset(options={"reset_mask": mask})[0],
                                          ref.reset(options={"reset_mask": mask})[0])  # fmt: skip
        got, want = ours.step(a), ref.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), got[:4], want[:4],
                              strict=True):  # fmt: skip
            np.testing.assert_array_equal(x, y, err_msg=name)
        done = got[2] | got[3]
        ended += int(done.sum())
        if mode == AutoresetMode.SAME_STEP:
            np.testing.assert_array_equal(got[4].get("_final_obs", np.zeros(n, bool)),
                                          want[4].get("_final_obs", np.zeros(n, bool)))  # fmt: skip
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(got[4]["final_obs"][i], want[4]["final_obs"][i])
        if mode == AutoresetMode.DISABLED and done.any():
            with pytest.raises(gym.error.ResetNeeded, match="reset_mask"):
                ours.step(a)
            np.testing.assert_array_equal(ours.reset(options={"reset_mask": done})[0],
                                          ref.reset(options={"reset_mask": done})[0])  # fmt: skip
    assert ended >= 2 * n


def test_a_bad_autoreset_mode_or_reset_mask_is_named() -> None:
    with pytest.raises(ValueError, match="autoreset_mode: 'sometimes' is not one of"):
        HeaveCompVectorEnv(2, autoreset_mode="sometimes")
    envs = HeaveCompVectorEnv(2)
    envs.reset(seed=0)
    for mask, error in (([True, False], TypeError), (np.zeros(2, bool), ValueError),
                        (np.ones(3, bool), ValueError)):  # fmt: skip
        with pytest.raises(error, match="reset_mask"):
            envs.reset(options={"reset_mask": mask})


@pytest.mark.parametrize("faulty", [False, True])
def test_a_batch_of_one_steps_in_one_call_as_in_three(faulty: bool) -> None:
    """A batch of one is stepped by one compiled call (Task.advance: the residual, the closed
    loop and the results); it gives the numbers of Task.residual, Simulation.run and
    Task.finish called in turn, bit for bit, in every array it writes, with faults too."""
    from heave_gym.batch import EnvBatch
    from heave_gym.config import load_config

    config = load_config()
    fused, apart = (EnvBatch(config, 1, residual_mode="joint_velocity", randomize=True)
                    for _ in range(2))  # fmt: skip
    options = {"wave_seed": 4, "sea_state": "rough"}
    if faulty:
        options["faults"] = [{"kind": "valve_null_bias", "target": "2", "magnitude": 0.4,
                              "onset": 0.05, "duration": 0.1}]  # fmt: skip
    for batch in (fused, apart):
        batch.reset_env(0, np.random.default_rng(3), options)
    actions = np.random.default_rng(5).uniform(-1, 1, (12, 1, 3))
    for a in actions:
        assert fused.advance(a)
        apart.task.residual(a, apart._residual)
        log = apart.sim.run()
        assert apart.task.finish(log, a, apart.sim.loop, apart.out)
        np.testing.assert_array_equal(fused.last_log, log)
        for name, got, want in zip(fused.out._fields, fused.out, apart.out, strict=True):
            np.testing.assert_array_equal(got, want, err_msg=name)
        for name, got, want in zip(core.LoopState._fields, fused.sim.loop, apart.sim.loop,
                                   strict=True):  # fmt: skip
            if name != "rngs":  # pointers to each batch's own generators: their states below
                np.testing.assert_array_equal(got, want, err_msg=name)
        np.testing.assert_array_equal(fused.sim.res, apart.sim.res)
        states = [b.sim._rngs[0].bit_generator.state["state"] for b in (fused, apart)]
        assert states[0] == states[1]
    assert np.any(fused.sim.res != 0.0)  # the residual was written
    assert bool(fused.sim.faults[0]) == faulty


def test_sb3_vec_env_equals_single_envs() -> None:
    from heave_gym.sb3 import HeaveCompVecEnv

    n, steps = 2, 30
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, n, 3))
    venv = HeaveCompVecEnv(n, SHORT)
    venv.seed(20)
    obs = venv.reset()
    got_obs, got_rew, terminal = [obs], [], []
    for a in actions:
        obs, r, _dones, infos = venv.step(a)
        got_obs.append(obs)
        got_rew.append(r)
        terminal.append([info.get("terminal_observation") for info in infos])
    for i in range(n):  # SB3: reset inside the same step, terminal obs in the info
        env = HeaveCompEnv(SHORT)
        o, _ = env.reset(seed=20 + i)
        np.testing.assert_array_equal(got_obs[0][i], o)
        for k, a in enumerate(actions[:, i]):
            o, r, term, trunc, _ = env.step(a)
            assert got_rew[k][i] == np.float32(r)
            if term or trunc:
                np.testing.assert_array_equal(terminal[k][i], o)
                o, _ = env.reset()
            np.testing.assert_array_equal(got_obs[k + 1][i], o)


def test_vector_env_uses_the_controller_rows_of_its_mode() -> None:
    envs = HeaveCompVectorEnv(2, classical=False)
    expect = pack_controller(heave_gym.load_config())
    assert np.all(envs.batch.sim.cp[:, CP.VALVE_ON] == 0.0) and expect[CP.VALVE_ON] == 1.0
