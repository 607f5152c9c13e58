"""Evaluation of trained agents beside the classical controller, pure RL and the passive
case, on held-out seeds, through :func:`heave_gym.evaluation.evaluate`."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heave_gym import evaluation
from heave_gym.config import Config
from heave_gym.evaluation import Episode, episode_steps, split_seeds
from heave_gym.executors import Local, RayTasks, materialize
from heave_gym.results import Run, aggregate, summary_markdown, write_summary
from heave_gym.rl.models import check_fit, load_model, model_files, plain, trained_env_kwargs
from heave_gym.rl.training import policy_fn


def evaluate(
    model_path: Path,
    out: Path,
    *,
    presets: list[str],
    n_seeds: int,
    duration: float | None = None,
    pure_path: Path | None = None,
    env_overrides: dict[str, Any] | None = None,
    controllers: Sequence[str] = (),
    progress: bool = False,
    executor: Local | RayTasks | None = None,
    trust: bool = False,
) -> dict[str, Any]:
    """The controller the agent was trained on (row ``classical`` for the paper's, else the
    controller's name), the residual agent, a pure-RL agent (``pure_path``), any other
    ``controllers`` alone and the passive case side by side on the held-out seeds of each sea
    state, with the benchmark's metrics (mean and 95 % CI); writes summary.json, summary.md
    and plots into ``out``. ``progress``: a bar of environment steps on stderr. ``executor``:
    a :class:`~heave_gym.executors.RayTasks` runs each sea state's agent as one Ray task
    (default: all in this process); the numbers are the same. ``trust``: load the models'
    pickled objects in full (:func:`heave_gym.rl.models.load_model`; by default only their
    weights)."""
    from heave_gym import plots
    from heave_gym.env import make_config

    config = make_config(None, {})
    seeds = split_seeds("test", n_seeds)
    duration = config.sim.episode_duration if duration is None else duration
    model = load_model(model_path, trust=trust)
    kwargs = trained_env_kwargs(model_path, env_overrides)
    check_fit(model_path, model, config, kwargs)
    plant = {k: kwargs[k] for k in ("randomize",) if k in kwargs}  # the same plants for all
    base = kwargs.get("controller", "classical")
    agents: dict[str, tuple[Callable[[np.ndarray], np.ndarray] | None, dict[str, Any]]] = {
        _row(base): (None, {**plant, "controller": base}),
        "residual": (policy_fn(model), kwargs),
    }
    models = {"residual": model_path}  # the agents' model files (a remote worker loads them)
    for name in controllers:
        agents.setdefault(_row(name), (None, {**plant, "controller": name}))
    agents["passive"] = (None, {**plant, "controller": "passive"})
    if pure_path is not None:
        pure = load_model(pure_path, trust=trust)
        pure_kwargs = trained_env_kwargs(pure_path, env_overrides)
        check_fit(pure_path, pure, config, pure_kwargs)
        agents["pure_rl"] = (policy_fn(pure), pure_kwargs)
        models["pure_rl"] = pure_path
    records: dict[str, dict[str, Any]] = {}
    traces: dict[str, dict[str, np.ndarray]] = {p: {} for p in presets}
    n_steps = episode_steps(config, duration)
    bar = tqdm(total=len(presets) * len(agents) * len(seeds) * n_steps, unit="env-step",
               unit_scale=True, desc="evaluate", disable=not progress, file=sys.stderr)  # fmt: skip
    with bar:
        if executor is not None and executor.remote:
            files = {name: model_files(path) for name, path in models.items()}
            calls = [(preset, name, files.get(name), agents[name][1], seeds, duration, trust)
                     for preset in presets for name in agents]  # fmt: skip
            groups = executor.run(_remote_group, calls)
        else:
            groups = ((preset, name, _group(config, preset, policy, kw, seeds, duration,
                                            bar.update))
                      for preset in presets for name, (policy, kw) in agents.items())  # fmt: skip
        for preset, name, (rows, trace) in groups:
            for seed, metrics in rows:
                records[Run("eval", preset, name, seed).key] = {"metrics": metrics}
            traces[preset][name] = trace
            if executor is not None and executor.remote:
                bar.update(len(seeds) * n_steps)
    names = list(agents)
    table = aggregate(records, "eval", presets, names, seeds)
    summary = {"model": str(model_path), "pure_model": str(pure_path) if pure_path else None,
               "env_kwargs": plain(kwargs), "seeds": seeds, "duration": duration,
               "results": table}  # fmt: skip
    markdown = summary_markdown(table, len(seeds), duration)
    write_summary(out, summary, markdown)
    for preset in presets:
        pick = {k: traces[preset][k] for k in (_row(base), "residual")}
        plots.plot_errors(pick, out / f"errors_{preset}.png")
        plots.plot_controllers(summary, out / f"controllers_{preset}.png", preset)
    curve = model_path.parent / "curve.csv"
    if curve.exists():
        plots.plot_learning_curve(curve, out / "learning_curve.png")
    return summary


def _group(
    config: Config, preset: str, policy: Callable[[np.ndarray], np.ndarray] | None,
    kw: dict[str, Any], seeds: list[int], duration: float,
    tick: Callable[[int], object] | None = None,
) -> tuple[list[tuple[int, dict[str, float]]], np.ndarray]:  # fmt: skip
    """One agent's episodes on the seeds of one sea state, in one batch: (seed, metrics)
    per episode and the first seed's trace."""
    episodes = [Episode(preset, s) for s in seeds]
    results = evaluation.evaluate(config, episodes, policy, duration=duration, keep_trace=True,
                                  tick=tick, **kw)  # fmt: skip
    return [(r.episode.seed, r.metrics) for r in results], results[0].trace


def _remote_group(
    preset: str, name: str, model: tuple[str, dict[str, bytes]] | None, kw: dict[str, Any],
    seeds: list[int], duration: float, trust: bool = False,
) -> tuple[str, str, tuple[list[tuple[int, dict[str, float]]], np.ndarray]]:  # fmt: skip
    """:func:`_group` on a remote worker, the agent's model written there from ``model``."""
    from heave_gym.env import make_config

    policy = None
    if model is not None:
        zip_name, files = model
        policy = policy_fn(load_model(materialize(files) / zip_name, trust=trust))
    return preset, name, _group(make_config(None, {}), preset, policy, kw, seeds, duration)


def _row(controller: str) -> str:
    """A controller's row name: ``classical`` for the paper's, else its name (an import
    path's attribute)."""
    return controller.rpartition(":")[2] if ":" in controller else controller
