"""N episodes of the task stepped together: the engine under every environment class.

:class:`EnvBatch` owns a :class:`~heave_gym.simulation.Simulation` of N environments and a
:class:`~heave_gym.task.Task`; :class:`heave_gym.env.HeaveCompEnv` is a batch of one, and the
vectorized environments of :mod:`heave_gym.vector` adapt it to Gymnasium's and
stable-baselines3's vector APIs. So the single and the vectorized environments share every
line of physics, control, observation, reward and seeding.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from heave_gym import core, faults
from heave_gym._jit import compile_notice
from heave_gym.config import Config, ConfigError
from heave_gym.controllers import Controller, Selection, resolve
from heave_gym.randomize import check_ranges, extreme_plants, plant_rows, randomize_mode
from heave_gym.simulation import Simulation, start_episode
from heave_gym.task import StepOutput, Task

__all__ = ["DRAWN_SEEDS", "EnvBatch"]

#: wave seeds an environment draws by itself: the training split of
#: :data:`heave_gym.evaluation.SPLITS` and above (held-out seeds lie below)
DRAWN_SEEDS = (100_000, 2**31 - 1)
OPTIONS = ("sea_state", "wave_seed", "faults")
FAILURE = "the integrator diverged (a non-finite plant state or a reward beyond ±1e30)"


class EnvBatch:
    """N environments of one configuration, residual mode and action scale."""

    def __init__(
        self,
        config: Config,
        n_envs: int,
        *,
        residual_mode: str | None = None,
        residual_scale: float | Sequence[float] | None = None,
        classical: bool | None = None,
        sea_state: str | Sequence[str] | None = None,
        randomize: bool | str | None = None,
        controller: str | Controller | Selection = "classical",
        controller_rows: np.ndarray | None = None,
        plant: Config | Sequence[Config] | None = None,
    ) -> None:
        """Arguments as :class:`heave_gym.env.HeaveCompEnv`'s, and for evaluations:
        ``controller_rows`` (N, controller parameters) per-environment controller parameters
        (ablations side by side; default the configuration's) and ``plant`` the plant's
        parameters when they differ from the controller's nominal model ``config``
        (mechanics, hydraulics and sensors): one configuration for every environment or one
        per environment."""
        check_ranges(config)
        if sea_state is not None and not isinstance(sea_state, str | Sequence):
            raise ConfigError(f"sea_state: expected a preset name or a list of them, got "
                              f"{type(sea_state).__name__} {sea_state!r}")  # fmt: skip
        states = [sea_state] if isinstance(sea_state, str) else list(sea_state or [])
        presets = list(config.waves.presets)
        for name in states:
            if not isinstance(name, str) or name not in presets:
                raise ConfigError(f"sea_state: {name!r} is not one of {', '.join(presets)}")
        self.sea_states = states
        self.config = config
        mode = config.env.residual_mode if residual_mode is None else residual_mode
        classic = config.env.classical if classical is None else bool(classical)
        self.task = Task(config, mode, classic, residual_scale)
        self.task.check_controller(resolve(controller).controller)  # before the compile notice
        self.randomize = randomize_mode(
            config.env.randomize.enabled if randomize is None else randomize
        )
        self.n = n_envs
        rows = {}
        if plant is not None:
            plants = [plant] * n_envs if isinstance(plant, Config) else list(plant)
            if len(plants) != n_envs:
                raise ValueError(f"plant: expected {n_envs} configurations, got {len(plants)}")
            made = [plant_rows(p, {}) for p in plants]
            rows = {name: np.stack([m[k] for m in made])
                    for k, name in enumerate(("plant_mech", "plant_hyd", "sp"))}  # fmt: skip
        self.sim = Simulation(config, n_envs, cp=controller_rows, controller=controller,
                              notice=False, **rows)  # fmt: skip
        sim = self.sim  # the parameter file's faults hold on every plant an episode can draw
        envs = range(n_envs) if plant is not None else range(1)  # rows differ only if given
        faults.check_plants(config, lambda: [p for e in envs for p in extreme_plants(
            config, self.randomize, sim.base_mech[e], sim.base_hyd[e], sim.base_sp[e])])
        self.sim.entry = "step" if n_envs == 1 else "threaded"  # what advance() calls
        compile_notice(self.sim.entry)
        self.sim.cp[:] = self.task.controller_rows(self.sim.cp, self.sim.controller)
        self._residual = self.task.residual_entries(self.sim.res)  # where the actions go
        self.dt = float(config.sim.dt_agent)
        self.out = StepOutput.zeros(n_envs, self.task)  # the last step's results, per env
        self.failed = np.zeros(n_envs, bool)  # episodes ended by a numerical failure
        self._any_failed = False  # failed.any(), kept up to date (checked every step)
        self.episode_seed = np.full(n_envs, -1, np.int64)
        self.last_log = np.zeros((n_envs, 0, core.N_LOG))

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled or deep-copied: the residual entries are a view of the simulation's
        residual rows again (a pickled view arrives as a copy of its own)."""
        self.__dict__.update(state)
        self._residual = self.task.residual_entries(self.sim.res)

    @property
    def steps(self) -> np.ndarray:
        """Agent steps taken in each environment's episode (N,)."""
        return self.out.steps

    @property
    def obs(self) -> np.ndarray:
        """Each environment's latest observation (N, n_obs)."""
        return self.out.obs

    def reset_env(
        self, i: int, rng: np.random.Generator, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode in environment ``i``; its wave seed is ``options["wave_seed"]``
        or drawn from ``rng``. Returns the first observation (a copy) and the info."""
        options = self.check_options(options)
        before = rng.bit_generator.state  # a refused episode leaves the generator as it was
        try:
            seed = options.get("wave_seed")
            if seed is None:
                seed = int(rng.integers(*DRAWN_SEEDS))
            preset = options.get("sea_state") or self._pick_sea_state(rng)
            draw = start_episode(self.sim, i, int(seed), preset, self.randomize,
                                 options.get("faults"))  # fmt: skip
        except Exception:
            rng.bit_generator.state = before
            raise
        self.episode_seed[i] = int(seed)
        out = self.out
        out.prev[i], out.steps[i], out.time[i], out.tool_error[i] = 0.0, 0, 0.0, 0.0
        self._clear_failure(i)
        out.obs[i] = self.task.observe(
            self.sim.y[i : i + 1], self.sim.cs[i : i + 1], out.prev[i : i + 1]
        )[0]
        info: dict[str, Any] = {
            "wave_seed": int(seed),
            "sea_state": preset or self.config.waves.preset,
        }
        if draw is not None:
            info["randomization"] = draw
        if self.sim.faults[i]:
            info["faults"] = [f.as_dict() for f in self.sim.faults[i]]
        return self.obs[i].copy(), info

    def active_faults(self, i: int) -> list[dict[str, Any]] | None:
        """The faults active in environment ``i`` on the last step's last tick (their
        specifications), or None when its episode has none."""
        if not self.sim.faults[i]:
            return None
        return [f.as_dict() for f in self.sim.active_faults(i)]

    def check_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        """``reset``'s options, checked before anything changes: a ValueError names the key."""
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options: expected a dict of {', '.join(OPTIONS)}, got "
                             f"{type(options).__name__} {options!r:.60}")  # fmt: skip
        options = dict(options or {})
        unknown = sorted(repr(k) if not isinstance(k, str) else k
                         for k in set(options) - set(OPTIONS))  # fmt: skip
        if unknown:
            raise ValueError(f"options: unknown keys {unknown}; known: {', '.join(OPTIONS)}")
        seed = options.get("wave_seed")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
                raise ValueError(f"options['wave_seed']: expected an integer, got {seed!r}")
            if not 0 <= int(seed) < 2**63:
                raise ValueError(f"options['wave_seed']: expected 0 <= seed < 2**63, got {seed}")
        preset = options.get("sea_state")
        if preset is not None and preset not in self.config.waves.presets:
            known = ", ".join(self.config.waves.presets)
            raise ValueError(f"options['sea_state']: {preset!r} is not one of {known}")
        if options.get("faults") is not None:
            where = "options['faults']"
            given = faults.episode_faults(self.config, None, options["faults"], where)
            sim = self.sim  # the nominal plant here; start_episode checks the drawn one too
            faults.check_plant(given, sim.base_mech[0], sim.base_hyd[0], self.config, where)
            options["faults"] = given
        return options

    def _pick_sea_state(self, rng: np.random.Generator) -> str | None:
        """The episode's sea state: the one given, one of several drawn from ``rng``, or
        None (``waves.preset``)."""
        if len(self.sea_states) > 1:
            return self.sea_states[int(rng.integers(len(self.sea_states)))]
        return self.sea_states[0] if self.sea_states else None

    def step_counts(self) -> dict[str, np.ndarray]:
        """Each environment's physics steps since its reset, (N,) each: ``steps`` taken,
        ``rejected`` by the error estimate, ``cuts`` (steps shortened to land on an end-stop
        contact or release); :meth:`heave_gym.plant.Plant.step_counts`."""
        counts = self.sim.plant.step_counts().astype(np.int64)
        return {"steps": counts[:, 0], "rejected": counts[:, 1], "cuts": counts[:, 2]}

    def discard(self, i: int) -> None:
        """Let environment ``i`` be stepped once more although its episode ended (its result
        is thrown away by the caller, who resets it next): a failed state is replaced by the
        rest state so the compiled step stays finite."""
        if self.failed[i]:
            self.sim.plant.reset(self.config.sim.start_pose, i)
            self._clear_failure(i)

    def _clear_failure(self, i: int) -> None:
        self.failed[i] = False
        self._any_failed = bool(self.failed.any())

    def advance(self, actions: np.ndarray) -> bool:
        """Advance every environment one agent period with checked ``actions`` (N, size) (see
        :meth:`Task.check_action`); the results are in :attr:`out` (:meth:`Task.finish`).
        Returns False when some environment failed (its state is no longer finite)."""
        if not self.sim.ready:
            raise RuntimeError("step: call reset() first")
        if self._any_failed:
            raise RuntimeError("step: an episode ended with a numerical failure; reset it first")
        if self.n == 1:  # one compiled call (the threaded loop's batches: three)
            loop = self.sim.loop_args()
            ok = self.task.advance(loop, actions, self.out)
            log = loop[-1]
        else:
            self.task.residual(actions, self._residual)
            log = self.sim.run()
            ok = self.task.finish(log, actions, self.sim.loop, self.out)
        self.last_log = log  # the period's tick log (N, ticks, N_LOG): evaluation reads it
        if not ok:
            self.failed |= self.out.terminated
            self._any_failed = True
        return ok

    def step(
        self, actions: np.ndarray, checked: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """:meth:`advance` with ``actions`` (N, size), checked unless ``checked``; returns
        fresh arrays: observations (N, n_obs), rewards, terminated, truncated (N,) and info
        arrays: tool_error (N, 2), reward_tracking, reward_action, reward_joint_limit, time
        (N,), and failure (N,) strings ("" when none) when some environment failed.
        """
        a = actions if checked else self.task.check_action(actions, self.n)
        ok = self.advance(a)
        out = self.out
        info = {"reward_tracking": out.terms[0].copy(), "reward_action": out.terms[1].copy(),
                "reward_joint_limit": out.terms[2].copy(), "time": out.time.copy(),
                "tool_error": out.tool_error.copy()}  # fmt: skip
        if not ok:
            info["failure"] = np.where(out.terminated, FAILURE, "")
        if any(self.sim.faults):
            info["faults"] = np.empty(self.n, object)
            for i in range(self.n):
                info["faults"][i] = self.active_faults(i) or []
        return (out.obs.copy(), out.reward.copy(), out.terminated.copy(), out.truncated.copy(),
                info)  # fmt: skip
