"""Model files: a stable-baselines3 zip with ``model.json`` beside it (the algorithm, the
environment arguments, the spaces), its replay buffer, and the checks before a model runs."""

from __future__ import annotations

import io
import json
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.config import Config, ConfigError
from heave_gym.io import write_atomic
from heave_gym.rl.hyperparameters import ALGOS, algorithm

ENV_ARGS = ("residual_mode", "residual_scale", "classical", "sea_state", "randomize", "controller")


class ModelError(ValueError):
    """A model file is missing, unreadable or does not fit the environment."""


def save_model(model: Any, path: Path) -> Path:
    """``model.save`` to ``path`` atomically."""
    return write_atomic(path, lambda tmp: model.save(tmp))


_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(model: Any, path: Path) -> Path:
    """The replay buffer's collected rows only, atomically (stable-baselines3 pickles the
    whole preallocated buffer: ~77 MB for the SAC defaults however few steps were taken);
    :func:`load_replay_buffer` restores the full capacity."""
    buf = model.replay_buffer
    size, rows = buf.buffer_size, buf.buffer_size if buf.full else max(buf.pos, 1)
    arrays = {n: a for n in _BUFFER_ARRAYS if isinstance(a := getattr(buf, n, None), np.ndarray)}
    try:
        for name, array in arrays.items():
            setattr(buf, name, array[:rows])
        buf.buffer_size = rows
        return write_atomic(path, lambda tmp: model.save_replay_buffer(tmp))
    finally:
        for name, array in arrays.items():
            setattr(buf, name, array)
        buf.buffer_size = size


def load_replay_buffer(model: Any, path: Path) -> None:
    """Load a buffer saved by :func:`save_replay_buffer` into ``model`` at the model's own
    capacity (the rows beyond the collected ones zero, as in a fresh buffer)."""
    size = model.replay_buffer.buffer_size
    model.load_replay_buffer(str(path))
    buf = model.replay_buffer
    if buf.buffer_size < size and not buf.full:
        for name in _BUFFER_ARRAYS:
            array = getattr(buf, name, None)
            if isinstance(array, np.ndarray):
                grown = np.zeros((size, *array.shape[1:]), array.dtype)
                grown[: len(array)] = array
                setattr(buf, name, grown)
        buf.buffer_size = size


def plain(node: Any) -> Any:
    if isinstance(node, dict):
        return {str(k): plain(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [plain(v) for v in node]
    return node if isinstance(node, str | int | float | bool | type(None)) else repr(node)


def replay_buffer_of(checkpoint: Path) -> Path | None:
    """The buffer beside a checkpoint (CheckpointCallback's ``model_replay_buffer_<n>_steps``)
    or beside a final ``model.zip`` (``replay_buffer.pkl``)."""
    if checkpoint.name == "model.zip":
        name = "replay_buffer.pkl"
    else:
        name = checkpoint.name.replace("model_", "model_replay_buffer_").replace(".zip", ".pkl")
    path = checkpoint.with_name(name)
    return path if path.exists() else None


def _metadata_candidates(path: Path) -> tuple[Path, ...]:
    return (path.with_suffix(".json"), path.parent / "model.json",
            path.parent.parent / "model.json")  # fmt: skip


def model_files(path: Path) -> tuple[str, dict[str, bytes]]:
    """A model zip and its metadata by value, for a worker that cannot see this disk: the
    zip's name and {zip name: bytes, "model.json": bytes} (written side by side there with
    :func:`heave_gym.executors.materialize`, they load as the original)."""
    path = Path(path)
    files = {path.name: path.read_bytes()}
    found = [c for c in _metadata_candidates(path) if c.exists()]
    if found:
        files["model.json"] = found[0].read_bytes()
    return path.name, files


def read_metadata(path: Path) -> dict[str, Any]:
    """``model.json`` beside a model zip (for checkpoints: the run folder's)."""
    for candidate in _metadata_candidates(path):
        if candidate.exists():
            try:
                meta = json.loads(candidate.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ModelError(f"{candidate}: not valid JSON ({exc})") from None
            if not isinstance(meta, dict) or not isinstance(meta.get("env_kwargs"), dict):
                raise ModelError(f"{candidate}: not a model's metadata (a JSON object with "
                                 "algo and env_kwargs)")  # fmt: skip
            return meta
    raise ModelError(f"{path}: no model.json beside it (the training's metadata)")


def load_model(
    path: Path, *, algo_hint: str | None = None, env: Any = None, trust: bool = False
) -> Any:
    """Load a stable-baselines3 zip with a one-line :class:`ModelError` naming the file when it
    is missing, corrupt or does not fit its ``model.json``.

    By default nothing in the zip is unpickled: the policy is rebuilt from ``model.json`` (the
    algorithm, its hyperparameters, the spaces) and only its weights are read
    (``policy.pth``, ``torch.load(..., weights_only=True)``), so a crafted file cannot run
    code; the model predicts as the saved one and cannot be trained on. ``trust``: load the
    whole pickled model with stable-baselines3 (resuming a training of one's own)."""
    path = Path(path)
    if not path.exists():
        raise ModelError(f"{path}: no such model file")
    if not zipfile.is_zipfile(path):
        raise ModelError(f"{path}: not a stable-baselines3 model (not a zip archive)")
    algo = algo_hint or read_metadata(path).get("algo")
    if algo not in ALGOS:
        raise ModelError(f"{path}: unknown algorithm {algo!r} in its metadata")
    saved = _saved_algorithm(path)
    if saved != algo:
        raise ModelError(f"{path}: a {saved or 'non-stable-baselines3'} model, its metadata "
                         f"says {algo}")  # fmt: skip
    try:
        if trust:
            return algorithm(algo).load(str(path), env=env, device="cpu")
        return _rebuilt(path, algo, read_metadata(path))
    except ModelError:
        raise
    except Exception as exc:  # a damaged zip fails in torch, pickle or zipfile alike
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelError(f"{path}: cannot load as {algo.upper()} ({first})") from None


def _rebuilt(path: Path, algo: str, meta: dict[str, Any]) -> Any:
    """The model of ``path`` rebuilt from its metadata with only the policy's weights read
    from the zip (no unpickling: see :func:`load_model`)."""
    import gymnasium as gym
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from heave_gym.rl.hyperparameters import constructor_kwargs

    hp, obs, act = meta.get("hyperparams"), meta.get("observation_shape"), meta.get("action_shape")
    if not (isinstance(hp, dict) and isinstance(obs, list) and isinstance(act, list)):
        raise ModelError(f"{path}: its model.json lacks the hyperparameters or the spaces to "
                         "rebuild the policy from (--trust-model loads the pickled model)")
    spaces = (gym.spaces.Box(-np.inf, np.inf, tuple(obs), np.float32),
              gym.spaces.Box(-1.0, 1.0, tuple(act), np.float32))  # fmt: skip
    kw = constructor_kwargs(algo, hp, int(act[0]))
    kw["policy_kwargs"] = _activations(kw.get("policy_kwargs") or {})
    if "buffer_size" in kw or algo in ("sac", "td3"):
        kw["buffer_size"] = 1  # predicts only: no replay buffer to allocate
    env = DummyVecEnv([lambda: _spaces_env(*spaces)])
    model = algorithm(algo)(hp.get("policy", "MlpPolicy"), env, device="cpu", **kw)
    with zipfile.ZipFile(path) as archive:
        blob = archive.read("policy.pth")
    try:
        with warnings.catch_warnings():  # torch's note on a crafted file's pickle protocol
            warnings.simplefilter("ignore", UserWarning)
            weights = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle.UnpicklingError: something other than tensors
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{path}: policy.pth is not plain weights ({first:.200})") from None
    try:
        model.policy.load_state_dict(weights)
    except (RuntimeError, TypeError, AttributeError) as exc:
        first = str(exc).strip().splitlines()[0]
        raise ModelError(f"{path}: its weights do not fit the policy its model.json describes "
                         f"({first:.200})") from None
    return model


def _activations(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``policy_kwargs`` as recorded in model.json, activation functions (written as their
    repr) back as torch classes of :data:`~heave_gym.rl.hyperparameters.ACTIVATIONS`."""
    import torch

    from heave_gym.rl.hyperparameters import ACTIVATIONS

    out = dict(policy_kwargs)
    for key, value in policy_kwargs.items():
        if isinstance(value, str) and value.startswith("<class 'torch.nn."):
            name = value.rstrip("'>").rpartition(".")[2]
            if name not in ACTIVATIONS:
                raise ModelError(f"policy_kwargs.{key}: {value} is not one of {ACTIVATIONS}")
            out[key] = getattr(torch.nn, name)
    return out


def _spaces_env(observation_space: Any, action_space: Any) -> Any:
    """A stand-in environment that has only the spaces (the rebuilt model never steps it)."""
    import gymnasium as gym

    class Spaces(gym.Env):
        def reset(self, *, seed: int | None = None, options: Any = None) -> tuple:
            return np.zeros(self.observation_space.shape, np.float32), {}

        def step(self, action: Any) -> tuple:
            raise RuntimeError("a model loaded without --trust-model predicts only")

    env = Spaces()
    env.observation_space, env.action_space = observation_space, action_space
    return env


_POLICY_MODULES = {"stable_baselines3.sac.policies": "sac", "stable_baselines3.td3.policies":
                   "td3", "stable_baselines3.common.policies": "ppo"}  # fmt: skip


def _saved_algorithm(path: Path) -> str | None:
    """The algorithm a stable-baselines3 zip was saved by, read from its ``data`` entry's
    policy class (plain JSON: nothing is unpickled), or None if it is not such a zip."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        return _POLICY_MODULES.get(data["policy_class"]["__module__"])
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return None


def check_fit(path: Path, model: Any, config: Config, env_kwargs: dict[str, Any]) -> None:
    """The model's spaces and residual mode must be the environment's, or ModelError naming
    the mismatch."""
    from heave_gym.batch import EnvBatch

    defaults = {"residual_mode": config.env.residual_mode, "classical": config.env.classical}
    trained = defaults | read_metadata(path).get("env_kwargs", {})
    for key in defaults:
        if key in env_kwargs and env_kwargs[key] != trained[key]:
            raise ModelError(f"{path}: trained with {key}={trained[key]!r}, asked for "
                             f"{key}={env_kwargs[key]!r}")  # fmt: skip

    try:
        batch = EnvBatch(config, 1, **{k: v for k, v in env_kwargs.items() if k in ENV_ARGS})
    except (ConfigError, ValueError) as exc:
        raise ModelError(f"{path}: its environment arguments (model.json's env_kwargs, with "
                         f"the command's) do not make an environment: {exc}") from None
    task = batch.task
    if model.observation_space.shape != task.observation_space.shape:
        raise ModelError(
            f"{path}: observation shape {model.observation_space.shape} does not fit the env's "
            f"{task.observation_space.shape} (residual_mode {task.mode!r})"
        )
    if model.action_space.shape != task.action_space.shape:
        raise ModelError(
            f"{path}: action shape {model.action_space.shape} does not fit the env's "
            f"{task.action_space.shape} (residual_mode {task.mode!r})"
        )


def trained_env_kwargs(path: Path, overrides: dict[str, Any] | None) -> dict[str, Any]:
    """The environment arguments a model was trained with (``model.json``), with
    ``overrides`` on top; the training's sea-state mix is left out (evaluation sets it)."""
    kwargs = {**read_metadata(path)["env_kwargs"], **(overrides or {})}
    return {k: v for k, v in kwargs.items() if k in ENV_ARGS and k != "sea_state"}
