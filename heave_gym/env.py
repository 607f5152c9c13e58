"""``HeaveComp-v0``: the Gymnasium environment (docs/design.md "The environment")."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from heave_gym.batch import FAILURE, EnvBatch
from heave_gym.config import Config, ConfigError, check_arguments, load_config
from heave_gym.controllers import Controller

__all__ = ["ARGUMENTS", "HeaveCompEnv", "make_config"]

#: the env's own keyword arguments; any other names a parameter (``section__leaf=value``)
ARGUMENTS = ("config", "residual_mode", "residual_scale", "classical", "sea_state",
             "randomize", "controller", "render_mode")  # fmt: skip


def make_config(
    config: str | Path | Mapping[str, Any] | Config | None, overrides: Mapping[str, Any]
) -> Config:
    """A Config from a parameter-file path, a (nested or dotted) dict, a Config or None
    (the defaults), with ``overrides`` (dotted keys; ``__`` also separates levels) on top."""
    dotted = {key.replace("__", "."): value for key, value in overrides.items()}
    if config is not None and not isinstance(config, str | Path | Mapping | Config):
        raise ConfigError(f"config: expected a parameter file's path, a dict of parameters or "
                          f"a Config, got {type(config).__name__} {config!r:.60}")  # fmt: skip
    if isinstance(config, Config):
        return config.replace(dotted) if dotted else config
    if isinstance(config, Mapping):
        base = load_config(overrides=config)
        return base.replace(dotted) if dotted else base
    return load_config(config, overrides=dotted or None)


class HeaveCompEnv(gym.Env[np.ndarray, np.ndarray]):
    """Tool-point heave compensation of a redundant hydraulic manipulator on a wave-driven base.

    ## Description

    The system of "Tool-Point Control for a Redundant Heave Compensated Hydraulic Manipulator":
    a manipulator with two revolute joints and a telescope, each driven by a servo-valve
    controlled double-acting cylinder (chamber pressures, spool dynamics, orifice flow,
    friction, end stops), on a Stewart platform that heaves and pitches like a vessel in an
    irregular sea. The task is global fixation: keep the tool point where it was in the global
    frame when the episode started. The paper's classical controller (weighted pseudo-inverse,
    null-space joint-limit avoidance, valve feed-forward and PI, at 1 kHz on sensor values)
    runs underneath by default; the agent's action is a residual on top of it. ``controller``
    runs another one instead: an ablation of the paper's (``"pi_only"``, ...), a registered
    name, or a controller of one's own by import path (``"my_pkg.module:MyController"``,
    ``"path/to/file.py:MyController"``; :mod:`heave_gym.controllers`). A controller other than
    the paper's takes the residual modes it declares (the example's: ``"valve"``). Each
    ``step`` advances one agent period (``sim.dt_agent``, 20 ms: 20 controller ticks) in one
    compiled call; within each tick the plant takes RK4 steps sized by an error estimate
    (one a tick in normal operation, more at end-stop impacts and hard valve reversals;
    ``env.unwrapped.step_counts`` counts them; ``sim.stepping: fixed`` forces steps of
    ``sim.dt_phys``).

    ## Action Space

    ``Box(-1, 1, (n,), float32)``; out-of-range values are clipped, non-finite values or a
    wrong shape raise ``ValueError``. The action is held for one agent period and scaled by
    ``residual_scale`` (defaults in ``env.residual_scale``; ``env.pure_scale`` when
    ``classical=False``):

    | residual_mode    | n | adds to                               | default scale at a = 1 |
    |------------------|---|---------------------------------------|------------------------|
    | "valve"          | 3 | the valve commands u (before the clip) | 0.2                   |
    | "joint_velocity" | 3 | the joint-velocity reference q̇_ref    | 0.1, 0.1 rad/s, 0.05 m/s |
    | "task_velocity"  | 2 | the task-space velocity command ẋ_cmd | 0.05 m/s               |

    A zero action gives exactly the classical controller. With ``classical=False`` the
    classical part of that level is switched off and the action is the whole signal there
    (valve: u = a; joint_velocity: q̇_ref = scale·a, actuator controllers kept;
    task_velocity: ẋ_cmd = scale·a, pseudo-inverse and actuator controllers kept).

    ## Observation Space

    ``Box(-10, 10, (26 + n,), float32)``, built only from sensor values and the controller's
    report of the last controller tick (:data:`heave_gym.controllers.REPORT`), normalised to
    O(1) and clipped to ±10:

    | index    | observation                                      | normalisation             |
    |----------|--------------------------------------------------|---------------------------|
    | 0-2      | q1, q2 (encoders, rad), q3 (potentiometer, m)    | (q − a_i)/half joint range |
    | 3-5      | joint velocity estimates (rad/s, m/s)            | / qd_max                  |
    | 6-8      | piston-side pressures p_A of cylinders 1-3 (Pa)  | (p − p_S/2)/(p_S/2)       |
    | 9-11     | rod-side pressures p_B (Pa)                      | (p − p_S/2)/(p_S/2)       |
    | 12, 13   | MRU heave h (m), heave rate ḣ (m/s)              | / platform heave, rate max |
    | 14, 15   | MRU pitch φ (rad), pitch rate φ̇ (rad/s)          | / platform pitch, rate max |
    | 16, 17   | estimated tool error x_ref − x̂ in {b} (m)        | / reward.error_scale      |
    | 18, 19   | reference velocity ẋ_ref in {b} (m/s)            | / platform heave rate max |
    | 20-22    | joint-velocity reference q̇_ref                   | / qd_max                  |
    | 23-25    | valve commands u applied (clipped)               | 1                         |
    | 26-      | previous action                                  | 1                         |

    ## Rewards

    r = tracking + action + joint_limit, each term in ``info`` (``reward_tracking``,
    ``reward_action``, ``reward_joint_limit``):

    - tracking = −mean over the period's ticks of (‖e‖/e_scale)², e the true global
      tool-point error (the paper's laser tracker), e_scale = ``env.reward.error_scale``;
    - action = −w_a mean(a²) (``env.reward.action_weight``);
    - joint_limit = −w_m Σ_i max(0, 1 − m_i/m_0)², m_i the joint's distance to its nearer
      limit over its range (``margin_weight``, ``margin_threshold``).

    ``info["tool_error"]`` is the true global tool-point error (2-vector, m) at the step's end.

    ## Starting State

    At rest at ``sim.start_pose`` (the centres of the joint ranges) on a level base, valves
    closed, chamber pressures holding the static load; the target is the tool point's global
    position there. The waves ramp in over ``waves.ramp_time`` (5 s).

    ## Episode End

    Truncation after ``sim.episode_duration`` (60 s, 3000 steps). Termination only on a
    numerical failure (a non-finite state, or a reward beyond ±1e30 from a diverging one):
    ``info["failure"]`` says what, the reward is −``env.reward.failure_penalty`` and the
    observation is the last finite one. Rewards and observations are finite in every step.

    ## Arguments

    | argument       | default | meaning (None: the parameter file's value)                |
    |----------------|---------|-----------------------------------------------------------|
    | config         | None    | parameter file path, dict (nested or dotted keys), Config |
    | residual_mode  | None    | "valve", "joint_velocity", "task_velocity"                |
    | residual_scale | None    | action scale, a float or one per action entry             |
    | classical      | None    | False: the action is the whole command (pure RL)          |
    | sea_state      | None    | "calm", "moderate", "rough", or a list: one per episode   |
    | randomize      | None    | domain randomisation: False, True (the ``env.randomize``  |
    |                |         | box) or "plausible" (every plant leaf's plausible range)  |
    | controller     | classical | the controller under the action, by name or import path   |
    | render_mode    | None    | "rgb_array" or "human" (a side view, below)               |
    | **overrides    |         | parameters by key, ``__`` for dots: ``sim__dt_agent=0.04`` |

    A keyword that is neither an argument nor a section of the parameter file raises a
    ``TypeError`` naming the nearest argument or parameter, as Python does for an unexpected
    argument (:class:`heave_gym.config.UnexpectedArgument`, also a ``ConfigError``).

    ``reset(seed=s)`` seeds ``self.np_random``, from which each episode draws its wave seed
    (from 100000 up: held-out evaluation seeds lie below). ``options``: ``{"wave_seed": k}``
    fixes the episode seed (waves, sensor noise, randomisation and random faults),
    ``{"sea_state": name}`` the sea state of that episode, ``{"faults": [...]}`` its faults.
    ``env.unwrapped.dt`` is the agent period in seconds. With randomisation, ``reset``'s
    ``info["randomization"]`` gives the episode's draw (the box's factors, or with
    "plausible" the drawn value of every ranged leaf); the controller keeps the nominal model.

    ## Faults

    Sensors, valves, hydraulics and the load can go wrong during an episode
    (:mod:`heave_gym.faults`: 21 kinds, each with a target, an onset, a duration or none, and
    a magnitude): the parameter file's ``faults.schedule`` and ``faults.random`` (faults
    drawn per episode from its seed), or for one episode ``reset(options={"faults": [{"kind":
    "spool_stuck", "target": "2", "onset": 10.0, "duration": 5.0}]})``, which replaces both.
    When the episode has faults, ``reset``'s info lists them (``info["faults"]``) and each
    step's ``info["faults"]`` lists those active on its last tick. A bad specification
    raises ConfigError naming the field, before anything changes.

    ## Rendering

    One frame per agent step: ``metadata["render_fps"]`` is 1 / ``sim.dt_agent`` for each
    instance (50 by default), and ``"human"`` mode shows the frames in a matplotlib window at
    that rate, i.e. in real time (a no-op with one warning where no window can be opened).

    ## Version History

    - v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        config: str | Path | Mapping[str, Any] | Config | None = None,
        *,
        residual_mode: str | None = None,
        residual_scale: float | Sequence[float] | None = None,
        classical: bool | None = None,
        sea_state: str | Sequence[str] | None = None,
        randomize: bool | str | None = None,
        controller: str | Controller = "classical",
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of rgb_array, human")
        check_arguments("HeaveCompEnv", ARGUMENTS, overrides)
        self.config = make_config(config, overrides)
        self.batch = EnvBatch(
            self.config, 1, residual_mode=residual_mode, residual_scale=residual_scale,
            classical=classical, sea_state=sea_state, randomize=randomize, controller=controller,
        )  # fmt: skip
        self.render_mode = render_mode
        self.action_space = self.batch.task.action_space
        self.observation_space = self.batch.task.observation_space
        self.dt = self.batch.dt
        # one frame per agent step: real time in human mode, the rate a video of it plays at
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        self._next_frame = 0.0  # perf_counter time at which human mode shows the next frame
        trace = max(1, round(self.config.env.render_trace / self.dt))
        self._trace: deque[np.ndarray] = deque(maxlen=trace)
        self._renderer: Any = None

    @property
    def step_counts(self) -> dict[str, int]:
        """The physics steps of the episode so far: ``steps`` taken, ``rejected`` (tried and
        rejected by the error estimate) and ``cuts`` (shortened to land on an end-stop
        contact or release); with ``sim.stepping`` fixed, dt_ctrl/dt_phys steps a tick and no
        others. ``steps`` over the ticks (``info["time"]`` / ``sim.dt_ctrl``) is the mean
        number of steps a tick."""
        return {name: int(v[0]) for name, v in self.batch.step_counts().items()}

    @property
    def episode_seed(self) -> int:
        """The current episode's wave seed (−1 before the first reset)."""
        return int(self.batch.episode_seed[0])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self.batch.check_options(options)  # a refused reset changes nothing, the seed included
        super().reset(seed=seed)
        obs, info = self.batch.reset_env(0, self.np_random, options)
        self._trace.clear()
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        batch = self.batch
        ok = batch.advance(batch.task.check_action(action, None)[None])
        out = batch.out
        tracking, action_term, joint_limit = out.terms.ravel().tolist()  # (3, 1)
        info: dict[str, Any] = {
            "tool_error": out.tool_error[0].copy(),
            "reward_tracking": tracking,
            "reward_action": action_term,
            "reward_joint_limit": joint_limit,
            "time": out.time.item(0),
        }
        if not ok:
            info["failure"] = FAILURE
        active = batch.active_faults(0)
        if active is not None:
            info["faults"] = active
        self._trace.append(info["tool_error"])
        if self.render_mode == "human":
            self.render()
        reward, done, cut = out.reward.item(0), out.terminated.item(0), out.truncated.item(0)
        return out.obs[0].copy(), reward, done, cut, info

    # --- rendering -------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode; make the env with render_mode=...")
            return None
        from heave_gym.render import Renderer

        if not self.batch.sim.started[0]:
            raise ResetNeeded("render() before reset(): call reset() first")
        if self._renderer is None:
            self._renderer = Renderer(self.config)
        sim = self.batch.sim
        t = float(self.batch.steps[0] * self.dt)
        frame = self._renderer.frame(
            sim.plant.joint_positions()[0], sim.motions[0](t), sim.target[0],
            np.array(self._trace).reshape(-1, 2), t,
        )  # fmt: skip
        if self.render_mode == "human":
            self._pace()
            self._renderer.show(frame)
            return None
        return frame

    def _pace(self) -> None:
        """Hold human mode to ``render_fps`` frames per wall-clock second (real time): wait
        for this frame's slot while a window shows the frames."""
        now = time.perf_counter()
        if self._renderer.showing and now < self._next_frame:
            time.sleep(self._next_frame - now)
            now = self._next_frame
        self._next_frame = now + 1.0 / self.metadata["render_fps"]

    def __getstate__(self) -> dict[str, Any]:
        """Copies and pickles leave the renderer behind (a matplotlib canvas is neither);
        the copy draws its own on its first render()."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
