"""agents/: a quick end-to-end pipeline (train, save, resume, load, evaluate) and bad input.

It checks the pipeline, not the performance (a few hundred steps).
"""

from __future__ import annotations

import contextlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from heave_gym import rl
from heave_gym.cli import main

pytest.importorskip("stable_baselines3")

# progress bar on (the default a user gets): it needs tqdm and rich from the rl extra
FAST = ["--steps", "300", "--eval-freq", "200", "--eval-seeds", "1", "--checkpoint-freq", "200"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sac")
    assert main(["train", *FAST, "--warmup", "100", "--out", str(out)]) == 0
    return out


def test_train_writes_model_metadata_curve_and_checkpoints(trained: Path) -> None:
    meta = json.loads((trained / "model.json").read_text())
    assert meta["algo"] == "sac" and meta["timesteps"] >= 300
    assert meta["env_kwargs"]["randomize"] is True
    assert meta["observation_shape"] == [29] and meta["action_shape"] == [3]
    rows = np.loadtxt(trained / "curve.csv", delimiter=",", skiprows=1, ndmin=2)
    assert rows.shape[0] >= 2 and np.all(rows[:, 1] > 0)
    assert list((trained / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))
    assert list((trained / "tb").iterdir())


def test_train_takes_parameters_records_them_and_refuses_a_bad_key(tmp_path, capsys) -> None:
    out = tmp_path / "faulty"
    sets = ["--set", "faults.random.count=1", "--set", "faults.random.onset=[0.0, 0.1]"]
    assert main(["train", "--steps", "40", "--eval-freq", "40", "--eval-seeds", "1",
                 "--checkpoint-freq", "0", "--no-progress", *sets, "--out", str(out)]) == 0
    starts = rl.hyperparameters.load_hyperparams("sac")["learning_starts"]
    assert f"learning starts after {starts} steps" in capsys.readouterr().err  # 40 learn nothing
    meta = json.loads((out / "model.json").read_text())
    assert meta["config"] == {"file": None, "overrides": {"faults.random.count": 1,
                                                          "faults.random.onset": [0.0, 0.1]}}
    assert "config" not in meta["env_kwargs"]  # evaluation runs on its own parameters
    bad = tmp_path / "bad"
    assert main(["train", "--set", "faults.random.cont=1", "--out", str(bad)]) == 2
    assert "faults.random.cont: unknown key" in capsys.readouterr().err
    assert not bad.exists()  # refused before anything was written


def test_saved_replay_buffers_hold_what_was_collected(trained: Path) -> None:
    """The pickles hold the collected rows only; loading restores the model's capacity."""
    from stable_baselines3.common.save_util import load_from_pkl

    capacity = rl.load_hyperparams("sac")["buffer_size"] // 4  # rows of n_envs = 4
    saved = load_from_pkl(trained / "replay_buffer.pkl")
    assert saved.observations.shape[0] == saved.pos == saved.buffer_size < capacity
    assert saved.pos * 4 >= 300  # every transition of the 300 steps is there
    model = rl.load_model(trained / "model.zip", trust=True)  # the whole model: its buffer
    rl.models.load_replay_buffer(model, trained / "replay_buffer.pkl")
    buf = model.replay_buffer
    assert buf.buffer_size == buf.observations.shape[0] == capacity and buf.pos == saved.pos
    np.testing.assert_array_equal(buf.observations[: saved.pos], saved.observations)
    np.testing.assert_array_equal(buf.observations[saved.pos :], 0.0)


def test_residual_starts_as_the_classical_controller(tmp_path: Path) -> None:
    """Zeroed last layer: the untrained agent's deterministic action is exactly 0."""
    from stable_baselines3 import SAC

    from heave_gym.sb3 import HeaveCompVecEnv

    for algo in ("sac", "td3", "ppo"):
        cls = rl.hyperparameters.algorithm(algo)
        model = cls("MlpPolicy", HeaveCompVecEnv(1), seed=0)
        rl.zero_last_layer(model)
        obs = np.random.default_rng(0).uniform(-1, 1, (8, 29)).astype(np.float32)
        np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], 0.0)
        assert cls is not SAC or model.actor.mu.weight.abs().sum() == 0


def test_resume_keeps_the_replay_buffer(trained: Path, tmp_path: Path) -> None:
    ckpt = sorted((trained / "checkpoints").glob("model_*_steps.zip"))[-1]
    out = tmp_path / "resumed"
    shutil.copytree(trained, out)
    ckpt = out / "checkpoints" / ckpt.name
    assert main(["train", "--steps", "500", "--eval-freq", "1000", "--eval-seeds", "1",
                 "--no-progress", "--checkpoint-freq", "0", "--resume", str(ckpt),
                 "--out", str(out)]) == 0  # fmt: skip
    model = rl.load_model(out / "model.zip", trust=True)
    model.load_replay_buffer(str(out / "replay_buffer.pkl"))
    assert model.num_timesteps >= 500
    rows = model.replay_buffer.size()  # one row per vector step of n_envs transitions
    assert rows * model.n_envs >= 480  # the checkpoint's transitions plus the new ones


def test_evaluate_side_by_side(trained: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "eval"
    code = main(["evaluate", "--model", str(trained / "model.zip"), "--seeds", "2",
                 "--duration", "6", "--sea-states", "moderate", "--out", str(out)])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    table = summary["results"]["moderate"]
    assert set(table) == {"classical", "residual", "passive"}
    assert len(table["residual"]["rms_e"]["values"]) == 2
    assert (out / "errors_moderate.png").exists() and (out / "learning_curve.png").exists()
    assert "| residual |" in capsys.readouterr().out


def test_bad_models_give_one_line_errors(trained: Path, tmp_path: Path, capsys) -> None:
    missing = tmp_path / "nope.zip"
    corrupt = tmp_path / "bad" / "model.zip"
    corrupt.parent.mkdir()
    corrupt.write_bytes(b"not a zip")
    shutil.copy(trained / "model.json", corrupt.parent / "model.json")
    other = tmp_path / "other" / "model.zip"
    other.parent.mkdir()
    shutil.copy(trained / "model.zip", other)
    meta = json.loads((trained / "model.json").read_text())
    meta["env_kwargs"]["residual_mode"] = "task_velocity"
    (other.parent / "model.json").write_text(json.dumps(meta))
    assert main(["evaluate", "--model", str(missing), "--seeds", "1", "--duration", "6"]) == 2
    (error,) = capsys.readouterr().err.strip().splitlines()  # refused before "loading"
    assert str(missing) in error and "no such model file" in error, error
    cases = [(corrupt, "not a stable-baselines3 model"),
             (other, "observation shape (29,) does not fit the env's (28,)")]  # fmt: skip
    for path, message in cases:
        assert main(["evaluate", "--model", str(path), "--seeds", "1", "--duration", "6"]) == 2
        said, error = capsys.readouterr().err.strip().splitlines()  # the files it loads, then
        assert "weights only" in said and str(path) in said
        assert str(path) in error and message in error, error


def test_residual_mode_mismatch_with_equal_spaces(trained: Path) -> None:
    model = rl.load_model(trained / "model.zip")
    from heave_gym.env import make_config

    with pytest.raises(rl.ModelError, match="residual_mode='valve'"):
        rl.models.check_fit(trained / "model.zip", model, make_config(None, {}),
                         {"residual_mode": "joint_velocity"})  # fmt: skip


class _Touch:
    """Unpickling it creates a file: the code a crafted model file would run."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple:
        return (open, (self.path, "w"))


def _crafted(trained: Path, tmp_path: Path, entry: str, payload: bytes) -> Path:
    """The trained zip with ``entry`` replaced by ``payload`` (its model.json beside)."""
    import zipfile

    out = tmp_path / entry.replace(".", "_") / "model.zip"
    out.parent.mkdir()
    shutil.copy(trained / "model.json", out.parent / "model.json")
    with zipfile.ZipFile(trained / "model.zip") as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, payload if item.filename == entry else src.read(item.filename))
    return out


def test_loading_a_crafted_model_runs_no_code_by_default(trained: Path, tmp_path: Path) -> None:
    import base64
    import pickle
    import zipfile

    with zipfile.ZipFile(trained / "model.zip") as archive:
        data = json.loads(archive.read("data"))
    marker = tmp_path / "code_ran"
    evil = base64.b64encode(pickle.dumps(_Touch(marker))).decode()
    data["observation_space"] = {":type:": "<class 'gymnasium.spaces.box.Box'>",
                                 ":serialized:": evil}  # fmt: skip
    crafted = _crafted(trained, tmp_path, "data", json.dumps(data).encode())
    model = rl.load_model(crafted)
    assert not marker.exists()
    obs = np.random.default_rng(0).normal(size=(8, 29)).astype(np.float32)
    saved = rl.load_model(trained / "model.zip", trust=True)
    assert np.array_equal(model.predict(obs, deterministic=True)[0],
                          saved.predict(obs, deterministic=True)[0])  # fmt: skip
    with contextlib.suppress(rl.ModelError):  # what SB3 makes of the object it unpickled
        rl.load_model(crafted, trust=True)
    assert marker.exists()  # the opt-in does unpickle: the test can fail
    marker.unlink()
    weights = _crafted(trained, tmp_path, "policy.pth", pickle.dumps(_Touch(marker)))
    with pytest.raises(rl.ModelError, match=r"policy\.pth is not plain weights"):
        rl.load_model(weights)
    assert not marker.exists()
