"""Bad input ends in one clear error naming the problem, a refused call changes nothing,
results are never stale, and untrusted files run no code."""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import heave_gym
import heave_gym.batch
import heave_gym.env
import heave_gym.evaluation
from heave_gym import benchmark as bm
from heave_gym import rl
from heave_gym.cli import main
from heave_gym.config import ConfigError, load_config
from heave_gym.results import Run

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "agents" / "models" / "sac_residual" / "best_model.zip"


# --- parameters ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"sim.dt_agent": 10**400}, "sim.dt_agent"),
        ({"env.render_trace": 1e30}, "env.render_trace"),
        ({"env.reward.error_scale": 1e-300}, "env.reward.error_scale"),
        ({"sim.dt_phys": 5e-324}, "sim.dt_phys"),
        ({"sim.dt_phys": 3.3e-10}, "sim.dt_phys"),
        ({"waves.presets.moderate.t1": 1e300}, "waves.presets.moderate.t1"),
        ({"waves.presets.moderate.t1": 1e-300}, "waves.presets.moderate.t1"),
        ({"waves.presets.moderate.hs": 1e300}, "waves.presets.moderate.hs"),
        ({"waves.presets.moderate.scale": 1e300}, "waves.presets.moderate.scale"),
        ({"waves.n_components": 10**8}, "waves.n_components"),
        ({"sim.episode_duration": 6e7}, "sim.episode_duration"),
        ({"manipulator.cyl_stroke": [-0.4, 0.121, 0.206]}, "manipulator.cyl_stroke[0]"),
        ({"hydraulics.valve.laminar_pressure": 1e300}, "hydraulics.valve.laminar_pressure"),
        ({"env.reward.error_scale": 1e300}, "env.reward.error_scale"),
    ],
)
def test_values_beyond_the_documented_bounds_name_their_key(overrides, key) -> None:
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)}:"):
        load_config(overrides=overrides)


@pytest.mark.parametrize("encoding", ["utf-16", "latin-1"])
def test_a_parameter_file_or_csv_not_in_utf8_names_the_file(tmp_path, encoding) -> None:
    params, csv = tmp_path / "p.yaml", tmp_path / "w.csv"
    params.write_text("sim:\n  dt_agent: 0.04  # é\n", encoding=encoding)
    with pytest.raises(ConfigError, match=r"p\.yaml: the parameter file is not UTF-8"):
        load_config(params)
    csv.write_text("t,h,phi\n0,0,0 # é\n", encoding=encoding)
    config = load_config(overrides={"waves.kind": "csv", "waves.csv_path": str(csv)})
    with pytest.raises(ConfigError, match=r"w\.csv: the base-motion CSV is not UTF-8"):
        heave_gym.env.HeaveCompEnv(config).reset(seed=0)


def test_a_section_given_twice_is_refused(tmp_path) -> None:
    path = tmp_path / "twice.yaml"
    path.write_text("sim:\n  dt_agent: 0.04\nwaves:\n  ramp_time: 4.0\nsim:\n  dt_ctrl: 0.002\n")
    with pytest.raises(ConfigError, match=r"twice\.yaml: line 5: key 'sim' given twice"):
        load_config(path)


def test_deep_nesting_is_refused(tmp_path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("[" * 5000 + "]" * 5000)
    with pytest.raises(ConfigError, match=r"deep\.yaml"):
        load_config(path)


# --- episodes --------------------------------------------------------------------------------


def _state(env: gym.Env) -> tuple:
    base = env.unwrapped
    return (base.batch.sim.plant.state, base.batch.obs.copy(), base.batch.steps.copy(),
            base.batch.sim.plant.mech.copy(), base.episode_seed,
            base.np_random.bit_generator.state)  # fmt: skip


def _same(a: tuple, b: tuple) -> None:
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"wave_seed": 2**63}, "wave_seed"),
        ({"wave_seed": -1}, "wave_seed"),
        ({"wave_seed": 1.5}, "wave_seed"),
        ({"sea_state": "stormy"}, "sea_state"),
        ({"tide": 1}, "unknown keys"),
    ],
)
def test_a_refused_reset_changes_nothing(options, message) -> None:
    """Checked against an undisturbed twin: state, observation, plant rows, seed and RNG."""
    env = gym.make("HeaveComp-v0", randomize=True)
    twin = gym.make("HeaveComp-v0", randomize=True)
    for e in (env, twin):
        e.reset(seed=3)
        e.step(np.full(e.action_space.shape, 0.5))
    with pytest.raises(ValueError, match=message):
        env.reset(seed=99, options=options)
    _same(_state(env), _state(twin))
    a, b = env.step(np.zeros(3)), twin.step(np.zeros(3))
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]


def test_rewards_stay_finite_in_float32_up_to_a_divergence() -> None:
    """A configuration inside the bounds that diverges (stiffer oil, and the adaptive steps
    kept at 1 ms or longer in 10 ms ticks) ends through the documented failure; no step
    before it returns a huge reward."""
    env = gym.make("HeaveComp-v0", sim__dt_ctrl=0.01, sim__dt_phys=0.01, sim__dt_min=1e-3,
                   hydraulics__bulk_modulus=1e11)  # fmt: skip
    env.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, _, info = env.step(np.ones(3))
        assert np.isfinite(np.float32(reward)) and np.all(np.isfinite(obs))
        if terminated:
            break
    assert terminated and reward == -env.unwrapped.config.env.reward.failure_penalty
    assert info["failure"] == heave_gym.batch.FAILURE


def test_render_before_reset_and_copies_of_a_rendered_env() -> None:
    env = heave_gym.env.HeaveCompEnv(render_mode="rgb_array")
    with pytest.raises(ResetNeeded, match="reset"):
        env.render()
    env.reset(seed=0)
    frame = env.render()
    for other in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(other.render(), frame)
        other.close()
    env.close()


# --- command line ----------------------------------------------------------------------------


def _one_line(capsys, code, *needles) -> None:
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert all(n in err for n in needles), err


def test_cli_value_errors_are_one_line(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["benchmark", "--set", "k=[0.02"])
    _one_line(capsys, exit_.value.code, "--set", "not valid YAML")
    _one_line(capsys, main(["benchmark", "--duration", "1e300", "--out", str(tmp_path)]),
              "--duration", "longest")  # fmt: skip


def test_an_out_that_cannot_be_written_is_found_before_any_work(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    for command in ("benchmark", "operability", "seastates"):
        _one_line(capsys, main([command, "--out", str(blocker / "sub")]), "--out", str(blocker))
    _one_line(capsys, main(["evaluate", "--model", str(MODEL), "--out", str(blocker)]), "--out")


def test_an_unwritable_out_is_found_before_any_work(tmp_path, monkeypatch, capsys) -> None:
    """(As root every folder is writable, so the refusal is simulated where it would come.)"""
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refuse)
    _one_line(capsys, main(["benchmark", "--out", str(tmp_path)]), "--out", "Permission denied")
    assert not list(tmp_path.iterdir())


def test_each_algorithm_trains_into_a_folder_of_its_own() -> None:
    from heave_gym.cli.train import train_folder

    folders = {train_folder(a, p) for a in rl.ALGOS for p in (False, True)}
    assert len(folders) == 2 * len(rl.ALGOS)


# --- results ---------------------------------------------------------------------------------

RUNS = [Run("default", "moderate", c, 0) for c in ("classical", "passive")]


def _sweep(out: Path, config: str | None = None) -> dict:
    return bm.run_sweep(config, {"default": {}}, RUNS, 6.0, out, traces=[RUNS[0].key])


def test_an_edited_recording_is_not_reused(tmp_path) -> None:
    csv = tmp_path / "sea.csv"
    t = np.arange(0, 12.0, 0.01)
    rows = "\n".join(f"{a:.2f},{0.02 * np.sin(a):.6f},0" for a in t)
    csv.write_text("t,h,phi\n" + rows + "\n")
    params = tmp_path / "p.yaml"
    params.write_text(f"sim:\n  episode_duration: 10.0\nwaves:\n  kind: csv\n  csv_path: {csv}\n")
    first = _sweep(tmp_path / "out", str(params))
    csv.write_text("t,h,phi\n" + rows.replace(",0\n", ",0.001\n") + "\n")  # pitch changed
    again = _sweep(tmp_path / "out", str(params))
    assert first[RUNS[0].key]["digest"] != again[RUNS[0].key]["digest"]


def test_damaged_or_foreign_files_are_redone_with_a_warning(tmp_path) -> None:
    first = _sweep(tmp_path)
    run_file = tmp_path / "runs" / f"{RUNS[1].key}.json"
    trace = tmp_path / "traces" / f"{RUNS[0].key}.npy"
    run_file.write_text("[1, 2]")  # JSON, not a run record
    np.save(trace, np.zeros((3, 3)))  # a trace from something else
    with pytest.warns(RuntimeWarning) as caught:
        again = _sweep(tmp_path)
    said = " ".join(str(w.message) for w in caught)
    assert "not a run record" in said and "not the trace its run wrote" in said
    assert {k: v["metrics"] for k, v in again.items()} == {
        k: v["metrics"] for k, v in first.items()
    }
    assert np.load(trace).shape[1] == len(heave_gym.evaluation.TRACE_NAMES)


def test_workers_end_when_their_parent_is_killed(tmp_path) -> None:
    script = tmp_path / "parent.py"
    script.write_text(
        "import multiprocessing, os, sys, time\n"
        "from concurrent.futures import ProcessPoolExecutor\n"
        "from heave_gym.executors import orphan_watch\n"
        "if __name__ == '__main__':\n"
        "    ctx = multiprocessing.get_context('spawn')\n"
        "    pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=orphan_watch,\n"
        "                               initargs=(os.getpid(),))\n"
        "    print(pool.submit(os.getpid).result(), flush=True)\n"
        "    pool.submit(time.sleep, 120)\n"
        "    time.sleep(120)\n"
    )
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    for _ in range(100):
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(worker, signal.SIGKILL)
        pytest.fail("the worker outlived its parent by 10 s")


# --- models and hyperparameters --------------------------------------------------------------


def _model_copy(tmp_path: Path, name: str, meta: str | None = None) -> Path:
    """The committed model in a folder of its own, with ``meta`` as its model.json text."""
    folder = tmp_path / name
    folder.mkdir()
    shutil.copy(MODEL, folder / "model.zip")
    shutil.copy(MODEL.parent / "model.json", folder / "model.json")
    if meta is not None:
        (folder / "model.json").write_text(meta)
    return folder / "model.zip"


def _rewrite_zip(path: Path, entry: str, data: bytes) -> None:
    with zipfile.ZipFile(path) as src:
        items = {n: src.read(n) for n in src.namelist()}
    items[entry] = data
    with zipfile.ZipFile(path, "w") as dst:
        for name, blob in items.items():
            dst.writestr(name, blob)


def test_bad_model_files_give_one_line_errors(tmp_path, capsys) -> None:
    meta = json.loads((MODEL.parent / "model.json").read_text())
    foreign = _model_copy(tmp_path, "foreign")
    with zipfile.ZipFile(foreign, "w") as archive:
        archive.writestr("hello.txt", "not a model")
    truncated = _model_copy(tmp_path, "truncated")
    truncated.write_bytes(MODEL.read_bytes()[: MODEL.stat().st_size // 2])
    garbage = _model_copy(tmp_path, "garbage")
    _rewrite_zip(garbage, "policy.pth", b"\x00" * 1000)
    cases = [
        (foreign, "non-stable-baselines3"),
        (truncated, "not a stable-baselines3 model"),
        (garbage, "policy.pth is not plain weights"),
        (_model_copy(tmp_path, "td3", json.dumps({**meta, "algo": "td3"})), "metadata says td3"),
        (_model_copy(tmp_path, "null", "null"), "not a model's metadata"),
        (_model_copy(tmp_path, "list", "[]"), "not a model's metadata"),
        (_model_copy(tmp_path, "bare", '{"algo": "sac"}'), "not a model's metadata"),
    ]
    for path, message in cases:
        code = main(["evaluate", "--model", str(path), "--seeds", "1", "--duration", "6",
                     "--out", str(tmp_path / "eval")])  # fmt: skip
        lines = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(lines) == 2 and "Traceback" not in lines[-1], lines
        assert str(path.parent) in lines[-1] and message in lines[-1], lines[-1]


def test_policy_kwargs_are_parsed_never_run(tmp_path) -> None:
    import torch

    parse = rl.hyperparameters._policy_kwargs
    zoo = ("dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, "
           "net_arch=dict(pi=[256, 256], vf=[256, 256]))")  # fmt: skip
    assert parse(zoo) == {"log_std_init": -2, "ortho_init": False, "activation_fn": torch.nn.ReLU,
                          "net_arch": {"pi": [256, 256], "vf": [256, 256]}}  # fmt: skip
    assert (
        parse("dict(net_arch=[64, 64], activation_fn=th.nn.Tanh, use_expln=None)")["activation_fn"]
        is torch.nn.Tanh
    )
    marker = tmp_path / "ran"
    attacks = [
        f"__import__('os').system('touch {marker}')",
        f"dict(x=__import__('os').system('touch {marker}'))",
        "dict(x=().__class__.__base__.__subclasses__())",
        "dict(activation_fn=nn.Module)",
        "[c for c in ()]",
        "dict(**{'a': 1})",
    ]
    for text in attacks:
        with pytest.raises(ValueError, match="policy_kwargs"):
            parse(text)
    assert not marker.exists()
    folder = tmp_path / "hp"
    folder.mkdir()
    (folder / "sac.yml").write_text(f'HeaveComp-v0:\n  policy_kwargs: "{attacks[0]}"\n')
    with pytest.raises(ValueError, match=r"sac.yml: policy_kwargs"):
        rl.load_hyperparams("sac", folder)
    assert not marker.exists()


def test_an_episode_that_fails_numerically_is_reported_not_raised() -> None:
    """Oil a thousand times stiffer makes 1 ms RK4 steps unstable (the adaptive steps held
    at 1 ms by ``sim.dt_min``): the evaluation (the benchmark's path) records NaN metrics for
    those episodes instead of stopping, and a healthy episode of another batch is untouched
    by them."""
    from heave_gym.evaluation import Episode, evaluate

    stiff = load_config(overrides={"hydraulics.bulk_modulus": 1.0e12, "sim.dt_min": 1.0e-3})
    episodes = [Episode("moderate", 0), Episode("moderate", 1)]
    failed = evaluate(stiff, episodes, duration=6.0, keep_trace=True)
    assert all(math.isnan(r.metrics["rms_e"]) for r in failed)
    assert all(np.isnan(r.trace[-1]).all() for r in failed)
    healthy = evaluate(load_config(), episodes[:1], duration=6.0)[0].metrics["rms_e"]
    assert math.isfinite(healthy) and 0.0 < healthy < 5.0
