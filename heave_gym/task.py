"""The task on top of the physics (dm_control's split): action, observation, reward, episode.

:class:`Task` is batched like :class:`heave_gym.simulation.Simulation`: it turns N agent
actions into the compiled loop's residual rows, and the loop's sensor vector, controller
outputs and tick log into N observations and rewards. The single environment
(:mod:`heave_gym.env`) and the vectorized one (:mod:`heave_gym.vector`) share it line for line.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from heave_gym import controller as ctl
from heave_gym import core
from heave_gym._jit import borrow, entry, kernel
from heave_gym.config import Config, ConfigError
from heave_gym.controllers import RP, Controller
from heave_gym.layout import Layout, field
from heave_gym.sensors import MEASUREMENT, N_Y

__all__ = ["MODES", "N_OBS", "OBS", "OBSERVATION", "OBS_CLIP", "REWARD", "RW", "StepOutput",
           "Task", "TaskStep", "advance_step", "observation_names"]  # fmt: skip

#: residual mode → (first index in the residual row, action size)
MODES = {mode: (getattr(ctl.RES, name), ctl.RESIDUAL.field(name).size)
         for mode, name in ctl.LEVELS.items()}  # fmt: skip
OBS_CLIP = 10.0  # the observation space is [-OBS_CLIP, OBS_CLIP]^n; values are clipped to it
#: a step whose reward exceeds this in size ends as a numerical failure: the state is still
#: finite but diverging (a tool error of kilometres), and float32 (SB3's buffers) ends at 3e38
REWARD_LIMIT = 1.0e30

OBSERVATION = Layout("obs", "OBS", "Observation, before the normalisation", [
    *MEASUREMENT.fields,  # the sensor vector, in its order
    field("XERR", "m", "x_ref − x̂ (controller)", size=2, label=("ex_hat", "ey_hat")),
    field("XDREF", "m/s", "ẋ_ref (controller)", size=2, label=("xd_ref", "yd_ref")),
    field("QDREF", "rad/s, rad/s, m/s", "q̇_ref (controller)", size=3, label="qd_ref"),
    field("U", "1", "valve commands, clipped", size=3, label="u"),
], tail="The previous action a_prev follows (its mode's size).")  # fmt: skip
OBS = OBSERVATION.index
N_OBS = OBSERVATION.size  # without the previous action

_R = "env.reward."
REWARD = Layout("rw", "RW", "Reward and episode parameters", [
    field("INV_E2", "1/m²", "1/e_scale² of the tracking term", _R + "error_scale",
          value=lambda c: 1.0 / c.env.reward.error_scale**2),
    field("ACTION_W", "1", "action weight w_a", _R + "action_weight"),
    field("MARGIN_W", "1", "joint-limit weight w_m", _R + "margin_weight"),
    field("MARGIN_0", "1", "joint-limit margin m_0 below which the term acts",
          _R + "margin_threshold"),
    field("Q_MIN", "rad, rad, m", "joint limits y^L", "manipulator.q_min", size=3),
    field("Q_MAX", "rad, rad, m", "joint limits y^U", "manipulator.q_max", size=3),
    field("PENALTY", "1", "failure penalty", _R + "failure_penalty"),
    field("MAX_STEPS", "steps", "agent steps of an episode", "sim.episode_duration",
          "sim.dt_agent", value=lambda c: round(c.sim.episode_duration / float(c.sim.dt_agent))),
    field("DT", "s", "agent step dt_agent", "sim.dt_agent"),
])  # fmt: skip
RW = REWARD.index


def observation_names(n_action: int) -> list[str]:
    """Names of the observation entries (the env docstring's table, in order)."""
    return [*OBSERVATION.labels(), *(f"a_prev{i + 1}" for i in range(n_action))]


class Task:
    """Action, observation and reward of N environments for one residual ``mode``.

    ``scale`` overrides the action scale (a float or one value per action entry); by default
    it is ``env.residual_scale.<mode>`` (residual) or ``env.pure_scale.<mode>`` (pure RL), for
    the modes of :data:`MODES`: valve, joint_velocity, task_velocity.
    """

    def __init__(
        self,
        config: Config,
        mode: str,
        classical: bool,
        scale: float | Sequence[float] | None = None,
    ) -> None:
        if mode not in MODES:
            raise ConfigError(f"env.residual_mode: {mode!r} is not one of {', '.join(MODES)}")
        self.config, self.mode, self.classical = config, mode, bool(classical)
        self.offset, self.size = MODES[mode]
        section = config.env.residual_scale if classical else config.env.pure_scale
        raw = section[mode] if scale is None else scale
        try:
            s = np.broadcast_to(np.asarray(raw, dtype=np.float64), (self.size,)).copy()
        except (TypeError, ValueError):  # not numbers, or not one per action entry
            s = np.full(self.size, np.nan)
        if not np.all(np.isfinite(s) & (s > 0.0)):
            raise ValueError(f"residual_scale: expected a positive finite number or "
                             f"{self.size} of them (residual_mode {mode!r}), got {raw!r:.60}")
        self.scale = s
        self.action_space = spaces.Box(-1.0, 1.0, (self.size,), np.float32)
        n_obs = len(observation_names(self.size))
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (n_obs,), np.float32)
        offset, inv_scale = self._normalisation(n_obs)
        self.params = TaskParams(offset, inv_scale, REWARD.pack(config))
        self._param_args = tuple(self.params)  # what the kernels take (heave_gym._jit)

    def _normalisation(self, n_obs: int) -> tuple[np.ndarray, np.ndarray]:
        """(offset, 1/scale) per observation entry: (raw − offset) / scale is O(1)."""
        c = self.config
        man, plat = c.manipulator, c.platform
        q_lo, q_hi = np.asarray(man.q_min), np.asarray(man.q_max)
        qd = np.asarray(man.qd_max)
        p_s = c.hydraulics.supply_pressure
        offset, scale = np.zeros(n_obs), np.ones(n_obs)
        o = OBS
        offset[o.Q : o.Q + 3], scale[o.Q : o.Q + 3] = 0.5 * (q_lo + q_hi), 0.5 * (q_hi - q_lo)
        scale[o.QD : o.QD + 3] = qd
        offset[o.PA : o.PB + 3], scale[o.PA : o.PB + 3] = 0.5 * p_s, 0.5 * p_s
        scale[o.H : o.PHID + 1] = (plat.heave_max, plat.heave_rate_max, plat.pitch_max,
                                   plat.pitch_rate_max)  # fmt: skip
        scale[o.XERR : o.XERR + 2] = c.env.reward.error_scale
        scale[o.XDREF : o.XDREF + 2] = plat.heave_rate_max
        scale[o.QDREF : o.QDREF + 3] = qd
        scale[o.U :] = 1.0  # valve commands and previous actions are already in [-1, 1]
        return offset, 1.0 / scale

    # --- control ---------------------------------------------------------------------------

    def check_controller(self, controller: Controller) -> None:
        """A ConfigError when ``controller`` does not support the residual mode, or has no
        switch for pure RL (``classical=False``)."""
        if self.mode not in controller.residual_modes:
            raise ConfigError(f"env.residual_mode: controller {controller.name!r} takes the "
                              f"residual modes {', '.join(controller.residual_modes)}, "
                              f"not {self.mode!r}")  # fmt: skip
        if not self.classical and controller.pure is None:
            raise ConfigError(f"env.classical: False (pure RL) needs a controller that can "
                              f"switch its {self.mode} level off; "
                              f"{controller.name!r} cannot")  # fmt: skip

    def controller_rows(self, cp: np.ndarray, controller: Controller) -> np.ndarray:
        """Controller rows with the controller's part of the action's level switched off when
        ``classical`` is False (pure RL)."""
        self.check_controller(controller)
        return cp.copy() if self.classical else controller.pure(cp, self.mode)

    def check_action(self, action: np.ndarray, n_envs: int | None) -> np.ndarray:
        """float64 actions of shape (size,) or (N, size), clipped to [-1, 1], or ValueError."""
        want = (self.size,) if n_envs is None else (n_envs, self.size)
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action: expected real numbers of shape {want}, got "
                             f"{type(action).__name__} {str(action)[:80]}") from None  # fmt: skip
        if a.shape != want:
            raise ValueError(f"action: expected shape {want} ({self.mode} mode), got {a.shape}")
        if _in_range(a):  # the common case
            return a
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action: non-finite values {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def residual_entries(self, res: np.ndarray) -> np.ndarray:
        """The mode's entries (N, size) of the residual rows ``res`` (N, N_RES): a view, where
        :meth:`residual` writes the actions (the other levels' entries stay zero)."""
        return res[:, self.offset : self.offset + self.size]

    def residual(self, actions: np.ndarray, entries: np.ndarray) -> None:
        """Write scaled actions (N, size) into ``entries`` (:meth:`residual_entries`)."""
        np.multiply(actions, self.scale, out=entries)

    # --- observation and reward ------------------------------------------------------------

    def observe(self, y: np.ndarray, cs: np.ndarray, prev_action: np.ndarray) -> np.ndarray:
        """Observations (N, n_obs) float32 from sensors ``y``, controller state ``cs`` and the
        previous actions: a fresh array, finite, clipped into the observation space."""
        obs = np.empty((y.shape[0], self.params.offset.size), np.float32)
        _observe(y, cs, prev_action, self._param_args, obs)
        return obs

    def finish(
        self, log: np.ndarray, actions: np.ndarray, state: core.LoopState, out: StepOutput
    ) -> bool:
        """After a period: the step's results into ``out`` in one compiled call, from the
        tick ``log``, the ``actions`` and the loop's ``state`` after the period (its plant
        state ``x``, sensors ``y`` and controller state ``cs``); True when no environment
        failed (every plant state finite, every reward within :data:`REWARD_LIMIT`).

        Per environment: the reward's terms (rows of ``out.terms`` (3, N): tracking −mean over
        the period's ticks of (‖e‖/e_scale)², action −w_a mean(a²), joint limit
        −w_m Σ_i max(0, 1 − m_i/m_0)² with m_i the joint's margin to its nearer limit over its
        range at the step's end) and their sum; the step count and time; ``prev`` = actions;
        and, where the state is finite, the observation (into ``out.obs``, from ``y``, ``cs``
        and the new ``prev``), the true tool error (``log``'s last tick) and truncation at
        ``max_steps``. Where it is not: terminated, reward −``failure_penalty``, terms 0, the
        previous observation and tool error kept.
        """
        return _finish(log, actions, tuple(state), self._param_args, tuple(out))

    def advance(self, loop: tuple, actions: np.ndarray, out: StepOutput) -> bool:
        """:meth:`residual`, the closed loop and :meth:`finish` in one compiled call: the same
        numbers as the three in turn, for a batch stepped serially (one environment: each
        compiled call costs the unboxing of its arrays). ``loop``: the closed loop's arguments
        (:meth:`heave_gym.simulation.Simulation.loop_args`), its log last; the residual rows
        are its ``drive.res``. Returns :meth:`finish`'s flag."""
        step = (actions, self.scale, self.offset, self._param_args, tuple(out))
        return advance_step(*loop, step)


class TaskParams(NamedTuple):
    """The observation's normalisation and the reward's parameters (a kernel bundle)."""

    offset: np.ndarray  # (n_obs,) subtracted from the raw observation
    inv_scale: np.ndarray  # (n_obs,) then multiplied
    rw: np.ndarray  # (REWARD.size,) REWARD


class TaskStep(NamedTuple):
    """What :meth:`Task.advance` adds to the closed loop's arguments (a kernel bundle)."""

    actions: np.ndarray  # (N, size) checked actions
    scale: np.ndarray  # (size,) the action scale
    offset: int  # the mode's first entry in the residual row
    params: tuple  # a TaskParams
    out: tuple  # a StepOutput


class StepOutput(NamedTuple):
    """The arrays :meth:`Task.finish` writes, one row or entry per environment."""

    prev: np.ndarray  # (N, size) the last action
    obs: np.ndarray  # (N, n_obs) float32
    terms: np.ndarray  # (3, N) tracking, action, joint_limit
    reward: np.ndarray  # (N,)
    tool_error: np.ndarray  # (N, 2) m
    steps: np.ndarray  # (N,) int64 agent steps in the episode
    time: np.ndarray  # (N,) s
    terminated: np.ndarray  # (N,) bool
    truncated: np.ndarray  # (N,) bool

    @classmethod
    def zeros(cls, n_envs: int, task: Task) -> StepOutput:
        n_obs = task.observation_space.shape[0]
        return cls(np.zeros((n_envs, task.size)), np.zeros((n_envs, n_obs), np.float32),
                   np.zeros((3, n_envs)), np.zeros(n_envs), np.zeros((n_envs, 2)),
                   np.zeros(n_envs, np.int64), np.zeros(n_envs), np.zeros(n_envs, bool),
                   np.zeros(n_envs, bool))  # fmt: skip


@entry
def _in_range(a: np.ndarray) -> bool:
    """Every entry of ``a`` in [-1, 1] (False for NaN)."""
    for v in a.flat:
        if not -1.0 <= v <= 1.0:
            return False
    return True


@kernel
def _observe_row(
    y: np.ndarray,
    cs: np.ndarray,
    prev: np.ndarray,
    params: TaskParams,
    raw: np.ndarray,
    obs: np.ndarray,
) -> None:
    """One observation row (table of :mod:`heave_gym.env`): normalised, finite, clipped."""
    for i in range(N_Y):  # the observation starts with the sensor vector, in its order
        raw[OBS.Q + i] = y[i]
    for i in range(2):  # the controller's report (heave_gym.controllers.REPORT)
        raw[OBS.XERR + i] = cs[RP.XERR + i]
        raw[OBS.XDREF + i] = cs[RP.XDREF + i]
    for i in range(3):
        raw[OBS.QDREF + i] = cs[RP.QDREF + i]
        raw[OBS.U + i] = min(max(cs[RP.U + i], -1.0), 1.0)
    for i in range(prev.size):
        raw[N_OBS + i] = prev[i]
    offset, inv_scale = params.offset, params.inv_scale
    for i in range(raw.size):
        v = (raw[i] - offset[i]) * inv_scale[i]
        if not np.isfinite(v):
            v = 0.0 if np.isnan(v) else OBS_CLIP * np.sign(v)
        obs[i] = min(max(v, -OBS_CLIP), OBS_CLIP)


@entry
def _observe(
    y: np.ndarray, cs: np.ndarray, prev: np.ndarray, params: tuple, obs: np.ndarray
) -> None:
    """Observation rows of N environments (``params``: a :class:`TaskParams`)."""
    p = TaskParams(*params)
    raw = np.empty(N_OBS + prev.shape[1])
    for e in range(y.shape[0]):
        _observe_row(y[e], cs[e], prev[e], p, raw, obs[e])


@kernel
def _reward_row(log: np.ndarray, a: np.ndarray, rw: np.ndarray) -> tuple[float, float, float]:
    """Tracking, action and joint-limit terms of one environment's period; ``rw``:
    :data:`REWARD`."""
    n_ticks = log.shape[0]
    acc = 0.0
    for k in range(n_ticks):
        acc += log[k, core.LOG.E] ** 2 + log[k, core.LOG.E + 1] ** 2
    tracking = -acc / n_ticks * rw[RW.INV_E2]
    acc = 0.0
    for i in range(a.size):
        acc += a[i] ** 2
    action = -rw[RW.ACTION_W] * acc / a.size
    acc = 0.0
    for i in range(3):
        q = log[n_ticks - 1, core.LOG.Q + i]
        lo, hi = rw[RW.Q_MIN + i], rw[RW.Q_MAX + i]
        margin = min(q - lo, hi - q) / (hi - lo)
        acc += max(0.0, 1.0 - margin / rw[RW.MARGIN_0]) ** 2
    return tracking, action, -rw[RW.MARGIN_W] * acc


@entry
def _finish(log: np.ndarray, a: np.ndarray, state: tuple, params: tuple, out: tuple) -> bool:
    """:meth:`Task.finish` for N environments (bundles: a :class:`heave_gym.core.LoopState`, a
    :class:`TaskParams` and a :class:`StepOutput`)."""
    loop, p, o = borrow((core.LoopState(*state), TaskParams(*params), StepOutput(*out)))
    x, y, cs, rw = loop.x, loop.y, loop.cs, p.rw
    prev, obs, terms, reward, tool_error = o.prev, o.obs, o.terms, o.reward, o.tool_error
    steps, time, terminated, truncated = o.steps, o.time, o.terminated, o.truncated
    raw = np.empty(N_OBS + prev.shape[1])
    n_ticks = log.shape[1]
    all_ok = True
    for e in range(x.shape[0]):
        ok = core.finite(x[e])
        all_ok &= ok
        steps[e] += 1
        time[e] = steps[e] * rw[RW.DT]
        for i in range(a.shape[1]):
            prev[e, i] = a[e, i]
        if ok:
            tracking, action, margin = _reward_row(log[e], a[e], rw)
            ok = abs(tracking + action + margin) <= REWARD_LIMIT  # else diverging: finite, huge
            all_ok &= ok
        terminated[e] = not ok
        if ok:
            terms[0, e], terms[1, e], terms[2, e] = tracking, action, margin
            reward[e] = tracking + action + margin
            _observe_row(y[e], cs[e], prev[e], p, raw, obs[e])
            tool_error[e, 0] = log[e, n_ticks - 1, core.LOG.E]
            tool_error[e, 1] = log[e, n_ticks - 1, core.LOG.E + 1]
            truncated[e] = steps[e] >= rw[RW.MAX_STEPS]
        else:
            terms[0, e] = terms[1, e] = terms[2, e] = 0.0
            reward[e] = -rw[RW.PENALTY]
            truncated[e] = False
    return all_ok


@entry
def advance_step(
    state: tuple, params: tuple, drive: tuple, waves: tuple | None, log: np.ndarray, step: tuple
) -> bool:
    """:meth:`Task.advance`: the closed loop's arguments (those of
    :func:`heave_gym.core.advance_closed_loop`) and a :class:`TaskStep`. The scaled actions
    into the residual rows, each environment's ticks in turn
    (:func:`heave_gym.core.closed_loop_member`), then :func:`_finish`."""
    task = TaskStep(*step)
    a, scale, res = task.actions, task.scale, core.LoopInput(*drive).res
    for e in range(a.shape[0]):
        for i in range(a.shape[1]):
            res[e, task.offset + i] = a[e, i] * scale[i]
    for e in range(log.shape[0]):
        core.closed_loop_member(e, state, params, drive, waves, log)
    return _finish(log, a, state, task.params, task.out)
