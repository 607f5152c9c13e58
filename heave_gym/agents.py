"""Residual reinforcement learning on top of the classical controller (stable-baselines3).

``heave-gym train`` and ``heave-gym evaluate`` run here. Residual practice:

- the policy starts as the classical controller: the actor's last layer is zeroed, so the
  deterministic action is 0 (= the classical command) until learning moves it;
- optional critic warm-up: the actor's learning rate is held at 0 for the first steps while
  the critic learns the classical controller's values;
- the residual sees only what the environment observes; its scale is the env's
  (``env.residual_scale``);
- training uses the training wave seeds (the env draws them from 100000 up), evaluation during
  training the validation split, ``evaluate`` the held-out test split: three disjoint ranges
  (:data:`heave_gym.evaluation.SPLITS`).

Hyperparameters come from ``heave_gym/hyperparams/<algo>.yml`` (package data) in the RL
Baselines3 Zoo layout.
A trained model is ``<out>/model.zip`` with ``<out>/model.json`` beside it: the algorithm,
the environment arguments and the spaces, which ``evaluate`` checks before it runs anything.
"""

from __future__ import annotations

import ast
import csv
import io
import json
import sys
import time
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heave_gym import __version__, evaluation
from heave_gym.config import Config, parse_yaml, read_text
from heave_gym.evaluation import Episode, episode_steps, split_seeds
from heave_gym.io import write_atomic, write_json, write_text
from heave_gym.results import Run, aggregate, summary_markdown, write_summary
from heave_gym.task import N_OBS

__all__ = ["ALGOS", "ModelError", "load_hyperparams", "load_model", "train"]

ALGOS = ("sac", "td3", "ppo")
ENV_ID = "HeaveComp-v0"
DEFAULT_HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"
ENV_ARGS = ("residual_mode", "residual_scale", "classical", "sea_state", "randomize")


class ModelError(ValueError):
    """A model file is missing, unreadable or does not fit the environment."""


# --- hyperparameters -------------------------------------------------------------------------


#: activation functions a hyperparameter file may name (``nn.ReLU``, ``th.nn.Tanh``, ...)
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
_MODULES = ("nn", "th.nn", "torch.nn")


def _policy_kwargs(text: str | dict) -> dict:
    """The zoo writes policy_kwargs as a string, ``"dict(net_arch=[256, 256])"``. It is parsed,
    never run: ``dict(...)`` with keywords, lists, tuples, numbers, strings, True/False/None
    and the activation functions of :data:`ACTIVATIONS` by name; anything else is refused."""
    if isinstance(text, dict):
        return text
    try:
        tree = ast.parse(str(text), mode="eval")
        value = _literal(tree.body, str(text))
    except SyntaxError:
        raise ValueError(f"policy_kwargs: not a Python expression: {text!r}") from None
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs: expected dict(...), got {text!r}")
    return value


def _literal(node: ast.expr, text: str) -> Any:
    """One node of a policy_kwargs expression (see :func:`_policy_kwargs`)."""
    if isinstance(node, ast.Constant) and (node.value is None or isinstance(
            node.value, int | float | str)):  # fmt: skip
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        value = _literal(node.operand, text)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return -value
    if isinstance(node, ast.List | ast.Tuple):
        items = [_literal(item, text) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if (isinstance(node, ast.Call) and ast.unparse(node.func) == "dict" and not node.args
            and all(k.arg for k in node.keywords)):  # fmt: skip
        return {k.arg: _literal(k.value, text) for k in node.keywords}
    if isinstance(node, ast.Attribute) and node.attr in ACTIVATIONS:
        if ast.unparse(node.value) in _MODULES:
            import torch

            return getattr(torch.nn, node.attr)
    allowed = f"dict(...), lists, numbers, strings and nn.{'/'.join(ACTIVATIONS)}"
    raise ValueError(f"policy_kwargs: {ast.unparse(node)!r} in {text!r} is not allowed "
                     f"(only {allowed})")  # fmt: skip


def load_hyperparams(algo: str, folder: Path | None = None) -> dict[str, Any]:
    """The algorithm's entry for HeaveComp-v0: n_timesteps, policy, n_envs and its kwargs."""
    if algo not in ALGOS:
        raise ValueError(f"algo: {algo!r} is not one of {', '.join(ALGOS)}")
    path = (folder or DEFAULT_HYPERPARAMS) / f"{algo}.yml"
    data = parse_yaml(read_text(path, "the hyperparameter file"), str(path))
    if not isinstance(data, dict) or not isinstance(data.get(ENV_ID), dict):
        raise ValueError(f"{path}: no entry for {ENV_ID}")
    hp = dict(data[ENV_ID])
    if "policy_kwargs" in hp:
        try:
            hp["policy_kwargs"] = _policy_kwargs(hp["policy_kwargs"])
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return hp


def _algorithm(algo: str) -> type:
    from stable_baselines3 import PPO, SAC, TD3

    return {"sac": SAC, "td3": TD3, "ppo": PPO}[algo]


def _kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Algorithm constructor kwargs from a zoo entry (TD3's noise keys become a noise object)."""
    from stable_baselines3.common.noise import NormalActionNoise

    kw = {k: v for k, v in hp.items() if k not in ("n_timesteps", "policy", "n_envs")}
    if algo == "td3" and kw.pop("noise_type", None) == "normal":
        std = float(kw.pop("noise_std", 0.1))
        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))
    return kw


# --- residual practice ------------------------------------------------------------------------


def zero_last_layer(model: Any) -> None:
    """Zero the actor's output layer: the initial deterministic action is 0 (classical)."""
    import torch

    def zero(layer: torch.nn.Module) -> None:
        with torch.no_grad():
            layer.weight.zero_()
            layer.bias.zero_()

    if hasattr(model, "actor") and hasattr(model.actor, "mu"):
        actors = [model.actor] + ([model.actor_target] if hasattr(model, "actor_target") else [])
        for actor in actors:
            linears = [m for m in actor.mu.modules() if isinstance(m, torch.nn.Linear)]
            zero(linears[-1])
    else:  # PPO / A2C
        zero(model.policy.action_net)


def _callbacks(
    model: Any, out: Path, eval_freq: int, eval_seeds: int, warmup: int, ckpt: int, env_kwargs: dict
) -> list:
    from stable_baselines3.common.callbacks import BaseCallback

    class Warmup(BaseCallback):
        """Critic warm-up: the actor's optimiser skips its steps for the first ``warmup``
        environment steps (off-policy algorithms, whose actor has its own optimiser)."""

        def _on_training_start(self) -> None:
            self.optimizer = self.model.actor.optimizer
            self.step = self.optimizer.step
            self.optimizer.step = lambda *args, **kwargs: None

        def _on_step(self) -> bool:
            if self.num_timesteps >= warmup and self.optimizer.step is not self.step:
                self.optimizer.step = self.step
            return True

    class Validation(BaseCallback):
        """Every ``eval_freq`` steps: RMS‖e‖ on the validation seeds (moderate), logged to
        TensorBoard and to ``curve.csv``; the best model is kept as ``best_model.zip``."""

        def __init__(self) -> None:
            super().__init__()
            self.next, self.best, self.rows = 0, np.inf, []

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                self.next = self.num_timesteps + eval_freq
                rms = validation_rms(self.model, env_kwargs, eval_seeds)
                self.logger.record("eval/rms_e_mm", rms)
                self.rows.append((self.num_timesteps, rms, time.time()))
                _write_curve(out / "curve.csv", self.rows)
                if rms < self.best:
                    self.best = rms
                    save_model(self.model, out / "best_model.zip")
            return True

    calls: list = [Validation()]
    if warmup > 0 and not hasattr(model, "actor"):
        raise ValueError("warmup: critic warm-up needs an off-policy algorithm (sac, td3)")
    if warmup > 0:
        calls.append(Warmup())
    if ckpt > 0:
        calls.append(_checkpoint(out, ckpt))
    return calls


def _checkpoint(out: Path, ckpt: int) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        """Every ``ckpt`` steps: ``checkpoints/model_<n>_steps.zip`` and, off-policy, the
        collected part of the replay buffer beside it (``model_replay_buffer_<n>_steps.pkl``,
        the names stable-baselines3's CheckpointCallback uses)."""

        def __init__(self) -> None:
            super().__init__()
            self.next = ckpt

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                self.next = self.num_timesteps + ckpt
                stem = out / "checkpoints" / f"model_{self.num_timesteps}_steps"
                save_model(self.model, stem.with_suffix(".zip"))
                if hasattr(self.model, "replay_buffer"):
                    name = f"model_replay_buffer_{self.num_timesteps}_steps.pkl"
                    save_replay_buffer(self.model, stem.with_name(name))
            return True

    return Checkpoint()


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


def _write_curve(path: Path, rows: list[tuple[int, float, float]]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["timesteps", "rms_e_mm", "unix_time"])
    writer.writerows(rows)
    write_text(path, buf.getvalue())


def policy_fn(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """Deterministic actions of a model for a batch of observations."""
    return lambda obs: model.predict(obs, deterministic=True)[0]


def validation_rms(model: Any, env_kwargs: dict, n_seeds: int, duration: float = 30.0) -> float:
    """Mean RMS‖e‖ (mm) of ``model`` on the first validation seeds, moderate sea."""
    from heave_gym.env import make_config

    config = make_config(None, {})
    kwargs = {k: v for k, v in env_kwargs.items() if k != "sea_state"}
    seeds = split_seeds("validation", n_seeds)
    episodes = [Episode("moderate", s) for s in seeds]
    results = evaluation.evaluate(config, episodes, policy_fn(model), duration=duration, **kwargs)
    return float(np.mean([r.metrics["rms_e"] for r in results]))


# --- training ----------------------------------------------------------------------------------


def train(
    algo: str,
    out: Path,
    *,
    env_kwargs: dict[str, Any],
    total_steps: int | None = None,
    seed: int = 0,
    hyperparams: Path | None = None,
    eval_freq: int = 10_000,
    eval_seeds: int = 4,
    warmup: int = 0,
    checkpoint_freq: int = 50_000,
    resume: Path | None = None,
    progress: bool = True,
) -> Path:
    """Train ``algo`` on HeaveComp-v0 (residual unless ``env_kwargs["classical"]`` is False);
    writes ``model.zip``, ``model.json``, ``curve.csv``, checkpoints and TensorBoard logs into
    ``out``; returns the model path. ``resume``: a checkpoint zip (its replay buffer beside)."""
    import numba
    import torch
    from stable_baselines3.common.vec_env import VecMonitor

    from heave_gym.sb3 import HeaveCompVecEnv

    # one thread each: torch's and numba's OpenMP pools spin-wait, and oversubscribed they
    # slow each other down several times over (the batch of a few envs needs no threads)
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    hp = load_hyperparams(algo, hyperparams)
    steps = int(total_steps or hp["n_timesteps"])
    out.mkdir(parents=True, exist_ok=True)
    env = VecMonitor(HeaveCompVecEnv(int(hp.get("n_envs", 1)), **env_kwargs))
    env.seed(seed)
    cls = _algorithm(algo)
    if resume is not None:
        model = load_model(resume, algo_hint=algo, env=env)
        buffer = _replay_buffer_of(resume)
        if hasattr(model, "replay_buffer"):
            if buffer is None:
                raise ModelError(f"{resume}: no replay buffer beside the checkpoint")
            load_replay_buffer(model, buffer)
    else:
        kw = _kwargs(algo, hp, env.action_space.shape[0])
        model = cls(hp["policy"], env, seed=seed, tensorboard_log=str(out / "tb"), **kw)
        zero_last_layer(model)
    calls = _callbacks(model, out, eval_freq, eval_seeds, warmup, checkpoint_freq, env_kwargs)
    start = time.time()
    remaining = max(0, steps - model.num_timesteps)
    with warnings.catch_warnings():  # tqdm calls its rich bar (SB3's) experimental
        warnings.filterwarnings("ignore", message="rich is experimental")
        model.learn(remaining, callback=calls, progress_bar=progress,
                    reset_num_timesteps=resume is None, tb_log_name=algo)  # fmt: skip
    save_model(model, out / "model.zip")
    if hasattr(model, "replay_buffer"):  # resumable from the final model too
        save_replay_buffer(model, out / "replay_buffer.pkl")
    meta = {"algo": algo, "env_id": ENV_ID, "env_kwargs": env_kwargs, "hyperparams": hp,
            "timesteps": int(model.num_timesteps), "seed": seed,
            "train_seconds": time.time() - start,
            "observation_shape": list(env.observation_space.shape),
            "action_shape": list(env.action_space.shape), "heave_gym": __version__}  # fmt: skip
    write_json(out / "model.json", _plain(meta))
    return out / "model.zip"


def _plain(node: Any) -> Any:
    if isinstance(node, dict):
        return {str(k): _plain(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_plain(v) for v in node]
    return node if isinstance(node, str | int | float | bool | type(None)) else repr(node)


def _replay_buffer_of(checkpoint: Path) -> Path | None:
    """The buffer beside a checkpoint (CheckpointCallback's ``model_replay_buffer_<n>_steps``)
    or beside a final ``model.zip`` (``replay_buffer.pkl``)."""
    if checkpoint.name == "model.zip":
        name = "replay_buffer.pkl"
    else:
        name = checkpoint.name.replace("model_", "model_replay_buffer_").replace(".zip", ".pkl")
    path = checkpoint.with_name(name)
    return path if path.exists() else None


# --- loading and checking ----------------------------------------------------------------------


def read_metadata(path: Path) -> dict[str, Any]:
    """``model.json`` beside a model zip (for checkpoints: the run folder's)."""
    for candidate in (path.with_suffix(".json"), path.parent / "model.json",
                      path.parent.parent / "model.json"):  # fmt: skip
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


def load_model(path: Path, *, algo_hint: str | None = None, env: Any = None) -> Any:
    """Load a stable-baselines3 zip with a one-line :class:`ModelError` naming the file when it
    is missing or corrupt."""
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
        return _algorithm(algo).load(str(path), env=env, device="cpu")
    except Exception as exc:  # a damaged zip fails in torch, pickle or zipfile alike
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelError(f"{path}: cannot load as {algo.upper()} ({first})") from None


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

    batch = EnvBatch(config, 1, **{k: v for k, v in env_kwargs.items() if k in ENV_ARGS})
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


# --- evaluation ----------------------------------------------------------------------------------


def evaluate(
    model_path: Path,
    out: Path,
    *,
    presets: list[str],
    n_seeds: int,
    duration: float | None = None,
    pure_path: Path | None = None,
    env_overrides: dict[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Classical, residual agent, pure-RL agent (``pure_path``) and passive side by side on
    the held-out seeds of each sea state, with the benchmark's metrics (mean and 95 % CI);
    writes summary.json, summary.md and plots into ``out``. ``progress``: a bar of
    environment steps on stderr."""
    from heave_gym import plots
    from heave_gym.env import make_config

    config = make_config(None, {})
    seeds = split_seeds("test", n_seeds)
    duration = config.sim.episode_duration if duration is None else duration
    model = load_model(model_path)
    kwargs = _trained_env_kwargs(model_path, env_overrides)
    check_fit(model_path, model, config, kwargs)
    plant = {k: kwargs[k] for k in ("randomize",) if k in kwargs}  # the same plants for all
    agents: dict[str, tuple[Callable[[np.ndarray], np.ndarray] | None, dict[str, Any]]] = {
        "classical": (None, {**plant, "residual_mode": kwargs.get("residual_mode")}),
        "residual": (policy_fn(model), kwargs),
        "passive": (_zeros, {**plant, "residual_mode": "valve", "classical": False}),
    }
    if pure_path is not None:
        pure = load_model(pure_path)
        pure_kwargs = _trained_env_kwargs(pure_path, env_overrides)
        check_fit(pure_path, pure, config, pure_kwargs)
        agents["pure_rl"] = (policy_fn(pure), pure_kwargs)
    records: dict[str, dict[str, Any]] = {}
    traces: dict[str, dict[str, np.ndarray]] = {}
    n_steps = episode_steps(config, duration)
    bar = tqdm(total=len(presets) * len(agents) * len(seeds) * n_steps, unit="env-step",
               unit_scale=True, desc="evaluate", disable=not progress, file=sys.stderr)  # fmt: skip
    with bar:
        for preset in presets:
            traces[preset] = {}
            for name, (policy, kw) in agents.items():
                episodes = [Episode(preset, s) for s in seeds]
                results = evaluation.evaluate(config, episodes, policy, duration=duration,
                                              keep_trace=True, tick=bar.update, **kw)  # fmt: skip
                for res in results:
                    key = Run("eval", preset, name, res.episode.seed).key
                    records[key] = {"metrics": res.metrics}
                traces[preset][name] = results[0].trace
    names = list(agents)
    table = aggregate(records, "eval", presets, names, seeds)
    summary = {"model": str(model_path), "pure_model": str(pure_path) if pure_path else None,
               "env_kwargs": _plain(kwargs), "seeds": seeds, "duration": duration,
               "results": table}  # fmt: skip
    markdown = summary_markdown(table, len(seeds), duration)
    write_summary(out, summary, markdown)
    for preset in presets:
        pick = {k: traces[preset][k] for k in ("classical", "residual")}
        plots.plot_errors(pick, out / f"errors_{preset}.png")
        plots.plot_controllers(summary, out / f"controllers_{preset}.png", preset)
    curve = model_path.parent / "curve.csv"
    if curve.exists():
        plot_learning_curve(curve, out / "learning_curve.png")
    return summary


def _trained_env_kwargs(path: Path, overrides: dict[str, Any] | None) -> dict[str, Any]:
    """The environment arguments a model was trained with (``model.json``), with
    ``overrides`` on top; the training's sea-state mix is left out (evaluation sets it)."""
    kwargs = {**read_metadata(path)["env_kwargs"], **(overrides or {})}
    return {k: v for k, v in kwargs.items() if k in ENV_ARGS and k != "sea_state"}


def _zeros(obs: np.ndarray) -> np.ndarray:
    """Zero actions for a batch of observations (N_OBS entries + the previous action)."""
    return np.zeros((obs.shape[0], obs.shape[1] - N_OBS))


def plot_learning_curve(curve: Path, path: Path) -> Path:
    """Validation RMS‖e‖ against training steps, the classical controller as a line: the first
    evaluation, made before any update, is the zero-initialised residual, i.e. the classical
    controller on the same validation seeds."""
    from matplotlib.figure import Figure

    from heave_gym.io import write_atomic

    rows = np.loadtxt(curve, delimiter=",", skiprows=1, ndmin=2)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.subplots()
    ax.plot(rows[:, 0], rows[:, 1], "o-", color="tab:green", label="residual agent (validation)")
    ax.axhline(rows[0, 1], color="tab:blue", ls="--", label="classical controller (step 0)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("RMS ‖e‖ (mm)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Learning curve: validation seeds, moderate sea, 30 s episodes")
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
