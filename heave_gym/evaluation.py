"""The one evaluation path: policies on seeded episodes over the batched engine, with metrics.

:func:`evaluate` runs every evaluation of the project: the benchmark's controllers and
ablations, the passive case, the gain search (scripts/tune_controller.py) and any
stable-baselines3 model (:mod:`heave_gym.rl`). A policy maps a batch of observations to
actions on top of a controller; ``None`` is the controller alone (a zero residual). An
episode is fixed by its sea-state preset, its wave seed and its controller rows:
:func:`heave_gym.simulation.episode_rngs` derives the wave and sensor-noise generators from
the seed alone, so an episode gives the same numbers in any batch, any worker and any
process.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from heave_gym import core
from heave_gym.batch import EnvBatch
from heave_gym.config import Config
from heave_gym.controllers import Controller, Selection, resolve
from heave_gym.faults import Fault
from heave_gym.metrics import (
    HeaveResponse,
    alarm_metrics,
    error_metrics,
    fault_metrics,
    heave_response,
    joint_margin,
)
from heave_gym.randomize import check_plant_overrides
from heave_gym.simulation import Simulation, start_episode

__all__ = [
    "SPLITS",
    "Episode",
    "EpisodeResult",
    "Recorder",
    "episode_steps",
    "evaluate",
    "fault_window",
    "sinusoid_response",
    "split_seeds",
]

#: Disjoint wave-seed ranges: held-out evaluation (benchmark, agents' evaluation), validation
#: (evaluation during training) and training (gain search, RL training).
SPLITS = {"test": 0, "validation": 10_000, "train": 100_000}
MAX_SEEDS = 10_000  #: the most seeds one split gives (the gap from test to validation)

#: columns of an agent-rate trace: time, the tick log's last row, chamber pressures, base
TRACE_NAMES = ("t", *core.LOG_NAMES, "pA1", "pA2", "pA3", "pB1", "pB2", "pB3", "h", "phi")
_LOG = slice(1, 1 + core.N_LOG)
_PRESSURES = slice(_LOG.stop, _LOG.stop + 6)


def split_seeds(split: str, n: int) -> list[int]:
    """The first ``n`` wave seeds of ``split`` (test, validation or train)."""
    if split not in SPLITS:
        raise ValueError(f"split: {split!r} is not one of {', '.join(SPLITS)}")
    if not 0 < n <= MAX_SEEDS:
        raise ValueError(f"n: expected 1..{MAX_SEEDS} seeds, got {n}")
    return list(range(SPLITS[split], SPLITS[split] + n))


def episode_steps(config: Config, duration: float | None) -> int:
    """Agent steps in an episode of ``duration`` s (default ``sim.episode_duration``); a
    ValueError naming ``duration`` when nothing is left after the ramp-in to measure."""
    duration = config.sim.episode_duration if duration is None else duration
    longest = config.bound("sim.episode_duration", "max")
    if not duration <= longest:  # also NaN
        raise ValueError(f"duration: {duration:g} s is longer than the longest episode, "
                         f"{longest:g} s (sim.episode_duration's bound)")  # fmt: skip
    n_steps = round(duration / config.sim.dt_agent)
    if n_steps * config.sim.dt_agent <= config.waves.ramp_time:
        raise ValueError(
            f"duration: {duration:g} s leaves nothing after the ramp-in "
            f"(waves.ramp_time = {config.waves.ramp_time:g} s)"
        )
    return n_steps


@dataclass(frozen=True)
class Episode:
    """One run: sea-state ``preset``, wave ``seed``, the ``controller`` (a name or import
    path, :func:`heave_gym.controllers.resolve`), its packed parameters ``cp`` (None: from
    the configuration, with the selection's overrides), its ``faults`` (fault mappings,
    :mod:`heave_gym.faults`; None: the configuration's) and its ``plant``: overrides of the
    plant's parameters (keys of :data:`heave_gym.config.PLANT_SECTIONS`) that the controller's
    nominal model does not see (None: the plant is the model)."""

    preset: str
    seed: int
    cp: np.ndarray | None = None
    label: str = ""
    controller: str | Controller | Selection = "classical"
    faults: tuple[dict, ...] | None = None  # the episode's faults (None: the configuration's)
    plant: dict[str, Any] | None = None  # the episode's plant overrides (None: the model's)


@dataclass
class EpisodeResult:
    """Metrics (:mod:`heave_gym.metrics`, without the ratio) and the agent-rate trace."""

    episode: Episode
    metrics: dict[str, float]
    trace: np.ndarray = field(repr=False)  # (n_steps, len(TRACE_NAMES))


class Recorder:
    """Metrics of N episodes accumulated agent step by agent step from the tick log, exact at
    the controller rate (1 kHz) after the ramp-in, plus optional agent-rate traces. With
    fault ``windows`` (per episode (onset, end) s, or None) the metrics of those episodes
    add :func:`heave_gym.metrics.fault_metrics` (joint limits per tick, pressure limits
    sampled at the agent rate). ``alarms``: the offset of a fault-detecting controller's
    :data:`~heave_gym.controllers.ALARM_REPORT` in its state, which adds
    :func:`heave_gym.metrics.alarm_metrics` (the time of the last alarm raised within an agent
    step stands for all raised in it). ``tail`` (s): the metrics add ``rms_e_tail``, the RMS
    of ‖e‖ (mm) over the episode's last ``tail`` seconds after the ramp-in (how its error
    ends)."""

    def __init__(
        self, config: Config, n: int, n_steps: int, ticks: int, keep_trace: bool,
        windows: Sequence[tuple[float, float] | None] = (), alarms: int | None = None,
        tail: float | None = None,
    ) -> None:  # fmt: skip
        self.m, self.dt_ctrl = ticks, config.sim.dt_ctrl
        self.t = (np.arange(n_steps * ticks) + 1) * self.dt_ctrl
        self.keep = self.t > config.waves.ramp_time + 1e-12
        self.e = np.zeros((n, n_steps * ticks, 2), np.float32)
        self.sat = np.zeros(n, np.int64)
        self.margin = np.full(n, np.inf)
        self.q_min, self.q_max = config.manipulator.q_min, config.manipulator.q_max
        self.trace = np.zeros((n, n_steps if keep_trace else 0, len(TRACE_NAMES)))
        self.windows, self.ramp = list(windows) or [None] * n, config.waves.ramp_time
        faulty = any(w is not None for w in self.windows)
        self.out = np.zeros((2, n, n_steps * ticks if faulty else 0), bool)  # joints, pressures
        hyd = config.hydraulics.limits
        self.p_limits = (hyd.floor_pressure, hyd.relief_pressure)
        self.alarm, self.raised = alarms, np.zeros(n)
        self.alarm_times: list[list[float]] = [[] for _ in range(n)]
        self.duration = n_steps * ticks * self.dt_ctrl
        # the last ``tail`` s, after the ramp-in (the whole measured window when shorter)
        self.tail = None if tail is None else self.t > max(self.duration - tail,
                                                           self.ramp) + 1e-12  # fmt: skip

    def record(self, k: int, log: np.ndarray, sim: Simulation) -> None:
        """Agent step ``k``'s tick log (N, ticks, N_LOG) and the state after it."""
        m = self.m
        self.e[:, k * m : (k + 1) * m] = log[:, :, core.LOG.E : core.LOG.E + 2]
        after = self.keep[k * m : (k + 1) * m]
        if after.any():
            u = log[:, after, core.LOG.U : core.LOG.U + 3]
            self.sat += np.count_nonzero(np.any(np.abs(u) >= 1.0, axis=-1), axis=1)
            q = log[:, after, core.LOG.Q : core.LOG.Q + 3]
            self.margin = np.minimum(self.margin, joint_margin(q, self.q_min, self.q_max).min(1))
        if self.out.shape[2]:
            span = slice(k * m, (k + 1) * m)
            q = log[:, :, core.LOG.Q : core.LOG.Q + 3]
            self.out[0, :, span] = joint_margin(q, self.q_min, self.q_max) < 0.0
            p = sim.plant.state[:, core.X.PA : core.X.PB + 3]
            low, high = self.p_limits
            self.out[1, :, span] = np.any((p < low) | (p > high), axis=1)[:, None]
        if self.alarm is not None:
            raised, last = sim.cs[:, self.alarm], sim.cs[:, self.alarm + 1]
            for i in np.flatnonzero(raised > self.raised):
                self.alarm_times[i] += [float(last[i])] * int(raised[i] - self.raised[i])
            self.raised = raised.copy()  # an episode stepped on from rest starts again at 0
        if self.trace.shape[1]:
            row = self.trace[:, k]
            row[:, 0] = (k + 1) * m * self.dt_ctrl
            row[:, _LOG] = log[:, -1, :]
            row[:, _PRESSURES] = sim.plant.state[:, core.X.PA : core.X.PB + 3]
            base = [sim.motions[i](row[i, 0])[[0, 3]] for i in range(row.shape[0])]
            row[:, _PRESSURES.stop :] = base  # h, φ

    def metrics(self, i: int) -> dict[str, float]:
        """Episode i's metrics (:mod:`heave_gym.metrics`, without the ratio)."""
        out = error_metrics(self.e[i, self.keep].astype(np.float64))
        out["min_margin"] = float(self.margin[i])
        out["saturation"] = float(self.sat[i]) / max(int(self.keep.sum()), 1)
        if self.tail is not None:
            out["rms_e_tail"] = error_metrics(self.e[i, self.tail].astype(np.float64))["rms_e"]
        if self.windows[i] is not None:
            onset, end = self.windows[i]
            out |= fault_metrics(self.t, self.e[i], self.out[0, i], self.out[1, i], onset, end,
                                 self.ramp)  # fmt: skip
        if self.alarm is not None:
            onset, end = self.windows[i] or (None, None)
            out |= alarm_metrics(self.alarm_times[i], onset, end, self.duration)
        return out


Policy = Callable[[np.ndarray], np.ndarray]  #: observations (N, n_obs) → actions (N, n_act)


def _batch(
    config: Config,
    episodes: Sequence[Episode],
    policy: Policy | None,
    n_steps: int,
    keep_trace: bool,
    tick: Callable[[int], None] | None,
    env_kwargs: dict[str, Any],
    tail: float | None = None,
) -> list[EpisodeResult]:
    """One batch of ``episodes`` in one :class:`~heave_gym.batch.EnvBatch`."""
    n = len(episodes)
    selection = resolve(episodes[0].controller)
    cps = [ep.cp for ep in episodes]
    cp = (
        None
        if all(c is None for c in cps)
        else np.stack([selection.pack(config) if c is None else c for c in cps])
    )
    if any(ep.plant for ep in episodes):  # each episode its own plant, over the given one
        base = env_kwargs.get("plant") or config
        for ep in episodes:
            check_plant_overrides(ep.plant or {})
        env_kwargs = {**env_kwargs,
                      "plant": [base.replace(ep.plant) if ep.plant else base for ep in episodes]}
    batch = EnvBatch(config, n, controller=selection, controller_rows=cp, **env_kwargs)
    unused = np.random.default_rng(0)  # the options fix every episode
    for i, ep in enumerate(episodes):
        options = {"wave_seed": int(ep.seed), "sea_state": ep.preset}
        if ep.faults is not None:
            options["faults"] = list(ep.faults)
        batch.reset_env(i, unused, options)
    windows = [fault_window(batch.sim.faults[i]) for i in range(n)]
    rec = Recorder(config, n, n_steps, batch.sim.ticks_per_agent, keep_trace, windows,
                   selection.controller.alarms, tail)  # fmt: skip
    zero = np.zeros((n, batch.task.size))
    obs = batch.obs.copy()
    failed = np.zeros(n, bool)  # episodes ended by a numerical failure: NaN from there on
    for k in range(n_steps):
        actions = zero if policy is None else np.asarray(policy(obs), dtype=np.float64)
        obs, _, terminated, _, _ = batch.step(actions.reshape(n, -1))
        log = batch.last_log
        log[failed] = np.nan  # stepped on from rest after the failure, not the episode's
        rec.record(k, log, batch.sim)
        if keep_trace:
            rec.trace[failed, k] = np.nan
        for i in np.flatnonzero(terminated):
            batch.discard(i)  # stepped on from rest so the others go on; its metrics are NaN
        failed |= terminated
        if tick is not None:
            tick(n)
    return [EpisodeResult(ep if ep.cp is not None else replace(ep, cp=batch.sim.cp[i]),
                          rec.metrics(i), rec.trace[i])
            for i, ep in enumerate(episodes)]  # fmt: skip


def fault_window(episode_faults: Sequence[Fault]) -> tuple[float, float] | None:
    """The span of an episode's faults, from the first onset to the last end (inf: one is
    permanent), or None without faults."""
    if not episode_faults:
        return None
    ends = [math.inf if f.duration is None else f.onset + f.duration for f in episode_faults]
    return min(f.onset for f in episode_faults), max(ends)


def evaluate(
    config: Config,
    episodes: Sequence[Episode],
    policy: Policy | None = None,
    *,
    duration: float | None = None,
    batch: int = 64,
    keep_trace: bool = False,
    tick: Callable[[int], None] | None = None,
    plant: Config | None = None,
    randomize: bool | str = False,
    tail: float | None = None,
    **env_kwargs: Any,
) -> list[EpisodeResult]:
    """Run ``episodes`` under ``policy`` (None: the controller alone, a zero residual), in
    batches of ``batch`` environments, for ``duration`` s (default ``sim.episode_duration``);
    metrics after the ramp-in (``waves.ramp_time``), in the episodes' order. Episodes of
    different controllers run in separate batches (a batch has one controller).

    ``env_kwargs`` are the environment's (residual_mode, residual_scale, classical,
    controller: then every episode runs that controller); with no
    policy the controller runs alone (``classical`` True). ``randomize``: domain
    randomisation of each episode's plant (seeded by the episode; True the ``env.randomize``
    box, "plausible" the plausible box). ``plant``: the plant's parameters when they differ
    from the controller's nominal model ``config`` (mechanics, hydraulics and sensors; waves
    and rates come from ``config``); an episode's own ``plant`` overrides apply on top.
    ``tick(n)`` is called after every agent step of a batch of n environments (progress).
    ``tail`` (s): each episode's metrics add ``rms_e_tail`` (:class:`Recorder`).
    """
    n_steps = episode_steps(config, duration)
    controller = env_kwargs.pop("controller", None)
    if controller is not None:  # the environment's controller: every episode runs it
        episodes = [replace(ep, controller=controller) for ep in episodes]
    if policy is None:
        env_kwargs = {**env_kwargs, "classical": True}
    if plant is not None:
        env_kwargs["plant"] = plant
    groups: dict[Any, list[int]] = {}
    for i, ep in enumerate(episodes):
        key = ep.controller if isinstance(ep.controller, str) else id(ep.controller)
        groups.setdefault(key, []).append(i)
    results: list[EpisodeResult | None] = [None] * len(episodes)
    for members in groups.values():
        for start in range(0, len(members), batch):
            chunk = members[start : start + batch]
            done = _batch(config, [episodes[i] for i in chunk], policy, n_steps, keep_trace,
                          tick, {**env_kwargs, "randomize": randomize}, tail)  # fmt: skip
            for i, result in zip(chunk, done, strict=True):
                results[i] = result
    return results  # type: ignore[return-value]


#: the window :func:`sinusoid_response` fits, s: after the 5 s ramp-in and the loop's transient
SINUSOID_FIT = (10.0, 30.0)


def sinusoid_response(config: Config) -> tuple[float, HeaveResponse]:
    """One episode of ``config`` (its ``waves`` the sinusoid source): the RMS of the vertical
    tool-point error (mm) over :data:`SINUSOID_FIT` and its
    :func:`heave_gym.metrics.heave_response` for the heave of ``waves.sinusoid``."""
    if config.waves.kind != "sinusoid":
        raise ValueError(f"waves.kind: sinusoid_response needs sinusoid, not {config.waves.kind}")
    sim = Simulation(config, 1)
    start_episode(sim, 0, 0)
    n = round(SINUSOID_FIT[1] / config.sim.dt_agent)
    log = np.concatenate([sim.run() for _ in range(n)], axis=1)[0]
    t = config.sim.dt_ctrl * np.arange(1, log.shape[0] + 1)  # row k: the error at t_{k+1}
    keep = t > SINUSOID_FIT[0]
    e_y, sine = log[keep, core.LOG.E + 1], config.waves.sinusoid
    fit = heave_response(
        t[keep], e_y, sine.heave_amplitude, 2.0 * np.pi * sine.heave_frequency,
        sine.heave_phase, config.controller.kp, config.sensors.mru_latency * config.sim.dt_ctrl,
    )  # fmt: skip
    return 1e3 * float(np.sqrt(np.mean(e_y**2))), fit
