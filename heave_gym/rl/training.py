"""Training a residual agent: zero-initialised actor, critic warm-up, validation curve,
checkpoints with the replay buffer, resumption."""

from __future__ import annotations

import csv
import io
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym import __version__, evaluation
from heave_gym.config import Config, load_config
from heave_gym.evaluation import Episode, split_seeds
from heave_gym.io import write_json, write_text
from heave_gym.rl.hyperparameters import ENV_ID, algorithm, constructor_kwargs, load_hyperparams
from heave_gym.rl.models import (
    ModelError,
    load_model,
    load_replay_buffer,
    plain,
    replay_buffer_of,
    save_model,
    save_replay_buffer,
)

#: hyperparameters a campaign may set that an algorithm's file need not name (stable-baselines3
#: constructor arguments with defaults)
HYPERPARAMETERS = ("learning_rate", "gamma", "batch_size", "buffer_size", "learning_starts",
                   "tau", "train_freq", "gradient_steps", "ent_coef", "n_steps", "n_epochs",
                   "gae_lambda", "clip_range", "policy_kwargs", "n_envs")  # fmt: skip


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
    model: Any, out: Path, eval_freq: int, eval_seeds: int, warmup: int, ckpt: int,
    env_kwargs: dict, config: Config, hooks: Hooks,
) -> list:  # fmt: skip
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

    calls: list = [_validation(out, eval_freq, eval_seeds, env_kwargs, config,
                               hooks.on_validation)]
    if warmup > 0 and not hasattr(model, "actor"):
        raise ValueError("warmup: critic warm-up needs an off-policy algorithm (sac, td3)")
    if warmup > 0:
        calls.append(Warmup())
    if ckpt > 0:
        calls.append(_checkpoint(out, ckpt, hooks.on_checkpoint))
    return calls


def _validation(
    out: Path, eval_freq: int, eval_seeds: int, env_kwargs: dict, config: Config,
    hook: Callable[[int, float], None] | None,
) -> Any:  # fmt: skip
    from stable_baselines3.common.callbacks import BaseCallback

    class Validation(BaseCallback):
        """Every ``eval_freq`` steps: RMS‖e‖ on the validation seeds (moderate, no faults),
        logged to TensorBoard and to ``curve.csv``; the best model is kept as
        ``best_model.zip``."""

        def __init__(self) -> None:
            super().__init__()
            self.next, self.best, self.rows = 0, np.inf, []

        def _on_training_start(self) -> None:
            # resumed: the curve so far stays, and best_model.zip is replaced only by a better
            # one; the next evaluation is the one the interrupted run would have made next
            self.rows = [r for r in _read_curve(out / "curve.csv") if r[0] <= self.num_timesteps]
            if self.rows:
                self.best = min(r[1] for r in self.rows)
                self.next = self.rows[-1][0] + eval_freq

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                self.next = self.num_timesteps + eval_freq
                rms = validation_rms(self.model, env_kwargs, eval_seeds, config=config)
                self.logger.record("eval/rms_e_mm", rms)
                self.rows.append((self.num_timesteps, rms, time.time()))
                _write_curve(out / "curve.csv", self.rows)
                if rms < self.best:
                    self.best = rms
                    save_model(self.model, out / "best_model.zip")
                if hook:
                    hook(self.num_timesteps, rms)
            return True

    return Validation()


def _checkpoint(out: Path, ckpt: int, hook: Callable[[Path], None] | None) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        """Every ``ckpt`` steps: ``checkpoints/model_<n>_steps.zip`` and, off-policy, the
        collected part of the replay buffer beside it (``model_replay_buffer_<n>_steps.pkl``,
        the names stable-baselines3's CheckpointCallback uses)."""

        def __init__(self) -> None:
            super().__init__()
            self.next = ckpt

        def _on_training_start(self) -> None:  # resumed: not at once, at the next multiple
            self.next = (self.num_timesteps // ckpt + 1) * ckpt

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                self.next = self.num_timesteps + ckpt
                stem = out / "checkpoints" / f"model_{self.num_timesteps}_steps"
                save_model(self.model, stem.with_suffix(".zip"))
                if hasattr(self.model, "replay_buffer"):
                    name = f"model_replay_buffer_{self.num_timesteps}_steps.pkl"
                    save_replay_buffer(self.model, stem.with_name(name))
                if hook:
                    hook(stem.with_suffix(".zip"))
            return True

    return Checkpoint()


@dataclass(frozen=True)
class Hooks:
    """Calls out of a training (a campaign's trial reports through them):
    ``on_validation(timesteps, rms_e_mm)`` after each validation, ``on_checkpoint(zip)``
    after each checkpoint is written (its replay buffer beside it)."""

    on_validation: Callable[[int, float], None] | None = None
    on_checkpoint: Callable[[Path], None] | None = None


def _read_curve(path: Path) -> list[tuple[int, float, float]]:
    """The rows of a ``curve.csv`` (none if there is no such file)."""
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as handle:
        return [(int(r[0]), float(r[1]), float(r[2])) for r in list(csv.reader(handle))[1:]]


def _write_curve(path: Path, rows: list[tuple[int, float, float]]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["timesteps", "rms_e_mm", "unix_time"])
    writer.writerows(rows)
    write_text(path, buf.getvalue())


def policy_fn(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """Deterministic actions of a model for a batch of observations."""
    return lambda obs: model.predict(obs, deterministic=True)[0]


def validation_rms(
    model: Any, env_kwargs: dict, n_seeds: int, duration: float = 30.0,
    config: Config | None = None,
) -> float:  # fmt: skip
    """Mean RMS‖e‖ (mm) of ``model`` on the first validation seeds, moderate sea, for
    ``config`` (default the parameter file's) without its faults: the healthy plant."""
    config = healthy(config or load_config())
    kwargs = {k: v for k, v in env_kwargs.items() if k != "sea_state"}
    seeds = split_seeds("validation", n_seeds)
    episodes = [Episode("moderate", s) for s in seeds]
    results = evaluation.evaluate(config, episodes, policy_fn(model), duration=duration, **kwargs)
    return float(np.mean([r.metrics["rms_e"] for r in results]))


def healthy(config: Config) -> Config:
    """``config`` without faults (no schedule, no random draws)."""
    return config.replace({"faults.schedule": [], "faults.random.count": 0})


def _note_if_nothing_learned(
    algo: str, hp: dict[str, Any], steps: int, resume: Path | None
) -> None:
    """Say so on stderr when an off-policy run of ``steps`` ends before its first update
    (``learning_starts``): its model is the untrained one."""
    starts = int(hp.get("learning_starts", 0))
    if resume is None and steps <= starts:
        print(f"heave-gym train: note: learning starts after {starts} steps (learning_starts "
              f"in {algo}'s hyperparameters); a run of {steps} collects experience but makes "
              "no update, so its model is the untrained one (for a residual agent, the "
              "classical controller itself)", file=sys.stderr)  # fmt: skip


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
    config_file: Path | None = None,
    overrides: dict[str, Any] | None = None,
    hyperparameters: dict[str, Any] | None = None,
    hooks: Hooks | None = None,
) -> Path:
    """Train ``algo`` on HeaveComp-v0 (residual unless ``env_kwargs["classical"]`` is False);
    writes ``model.zip``, ``model.json``, ``curve.csv``, checkpoints and TensorBoard logs into
    ``out``; returns the model path. ``resume``: a checkpoint zip (its replay buffer beside).
    The environments' parameters: ``config_file`` (None: the defaults) with ``overrides``
    (dotted keys), recorded in ``model.json``; ``faults.random`` there trains with random
    faults, while the validation that picks ``best_model.zip`` runs without them.
    ``hyperparameters``: values over the algorithm's file's (recorded in ``model.json``);
    ``hooks``: :class:`Hooks` called as validations and checkpoints are made."""
    import numba
    import torch
    from stable_baselines3.common.vec_env import VecMonitor

    from heave_gym.sb3 import HeaveCompVecEnv

    # one thread each: torch's and numba's OpenMP pools spin-wait, and oversubscribed they
    # slow each other down several times over (the batch of a few envs needs no threads)
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    hp = load_hyperparams(algo, hyperparams)
    unknown = sorted(set(hyperparameters or {}) - set(hp) - set(HYPERPARAMETERS))
    if unknown:
        raise ValueError(f"hyperparameters: {unknown[0]!r} is not a hyperparameter of {algo} "
                         f"(its file has {', '.join(sorted(hp))})")  # fmt: skip
    hp |= hyperparameters or {}
    steps = int(total_steps or hp["n_timesteps"])
    _note_if_nothing_learned(algo, hp, steps, resume)
    config = load_config(config_file, overrides=overrides or None)
    out.mkdir(parents=True, exist_ok=True)
    env = VecMonitor(HeaveCompVecEnv(int(hp.get("n_envs", 1)), config=config, **env_kwargs))
    env.seed(seed)
    cls = algorithm(algo)
    if resume is not None:
        model = load_model(resume, algo_hint=algo, env=env, trust=True)  # one's own checkpoint
        buffer = replay_buffer_of(resume)
        if hasattr(model, "replay_buffer"):
            if buffer is None:
                raise ModelError(f"{resume}: no replay buffer beside the checkpoint")
            load_replay_buffer(model, buffer)
    else:
        kw = constructor_kwargs(algo, hp, env.action_space.shape[0])
        model = cls(hp["policy"], env, seed=seed, tensorboard_log=str(out / "tb"), **kw)
        zero_last_layer(model)
    calls = _callbacks(model, out, eval_freq, eval_seeds, warmup, checkpoint_freq, env_kwargs,
                       config, hooks or Hooks())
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
            **({"config": {"file": str(config_file) if config_file else None,
                           "overrides": overrides or {}}} if config_file or overrides else {}),
            "timesteps": int(model.num_timesteps), "seed": seed,
            "train_seconds": time.time() - start,
            "observation_shape": list(env.observation_space.shape),
            "action_shape": list(env.action_space.shape), "heave_gym": __version__}  # fmt: skip
    write_json(out / "model.json", plain(meta))
    return out / "model.zip"
