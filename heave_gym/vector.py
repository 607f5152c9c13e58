"""``HeaveComp-v0`` vectorized: N environments stepped by one compiled call.

:class:`HeaveCompVectorEnv` is the Gymnasium ``VectorEnv`` registered as the id's
``vector_entry_point``::

    envs = gym.make_vec("HeaveComp-v0", num_envs=16, vectorization_mode="vector_entry_point")

It gives the numbers of N single :class:`~heave_gym.env.HeaveCompEnv` (``reset(seed=s)`` seeds
environment i with s + i, as Gymnasium's ``SyncVectorEnv`` does). It autoresets in any of
Gymnasium's modes (``autoreset_mode``, also the attribute and ``metadata["autoreset_mode"]``),
with the same physics in each:

- ``NEXT_STEP`` (the default): the step after an episode ends resets that environment and
  returns its first observation with reward 0 and no termination or truncation.
- ``SAME_STEP``: the step that ends an episode resets the environment at once and returns its
  first observation; the last one is ``info["final_obs"][i]`` and that step's info
  ``info["final_info"]`` (masks ``_final_obs``, ``_final_info``), the reset's info the
  top-level keys for it.
- ``DISABLED``: no reset but ``reset(options={"reset_mask": mask})`` (a boolean array of N),
  which resets the masked environments only; stepping one whose episode ended raises
  ``ResetNeeded``.

A ``reset_mask`` is taken in every mode. The numba threads spread the batch over every core.
For stable-baselines3 use :class:`heave_gym.sb3.HeaveCompVecEnv`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from heave_gym.batch import EnvBatch
from heave_gym.config import Config, check_arguments
from heave_gym.controllers import Controller
from heave_gym.env import ARGUMENTS, make_config

__all__ = ["HeaveCompVectorEnv", "seed_list"]


def seed_list(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Per-environment seeds: None for all, s + i from an int, or a list of n."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed: expected {n} seeds, got {len(seeds)}")
    return seeds


def _autoreset_mode(mode: str | AutoresetMode) -> AutoresetMode:
    """Gymnasium's autoreset mode by member, value ("SameStep") or name ("SAME_STEP")."""
    by_name = {m.name: m for m in AutoresetMode}
    if isinstance(mode, str) and mode.upper() in by_name:
        return by_name[mode.upper()]
    try:
        return AutoresetMode(mode)
    except ValueError:
        modes = ", ".join(f"{m.name} ({m.value!r})" for m in AutoresetMode)
        raise ValueError(f"autoreset_mode: {mode!r} is not one of {modes}") from None


class HeaveCompVectorEnv(gym.vector.VectorEnv):
    """N ``HeaveComp-v0`` environments in one batch; arguments as :class:`HeaveCompEnv`'s,
    and ``autoreset_mode`` (a Gymnasium ``AutoresetMode``, its value or its name; the module
    docstring)."""

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": [],
    }  # fmt: skip

    def __init__(
        self,
        num_envs: int,
        config: str | Path | Mapping[str, Any] | Config | None = None,
        *,
        residual_mode: str | None = None,
        residual_scale: float | Sequence[float] | None = None,
        classical: bool | None = None,
        sea_state: str | Sequence[str] | None = None,
        randomize: bool | str | None = None,
        controller: str | Controller = "classical",
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **overrides: Any,
    ) -> None:
        check_arguments("HeaveCompVectorEnv", ("num_envs", *ARGUMENTS, "autoreset_mode"),
                        overrides)  # fmt: skip
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        if render_mode is not None:
            raise ValueError("render_mode: the vectorized env does not render; use HeaveCompEnv")
        if int(num_envs) < 1:
            raise ValueError(f"num_envs: expected at least 1, got {num_envs}")
        self.config = make_config(config, overrides)
        self.num_envs = int(num_envs)
        self.batch = EnvBatch(
            self.config, self.num_envs, residual_mode=residual_mode,
            residual_scale=residual_scale, classical=classical, sea_state=sea_state,
            randomize=randomize, controller=controller,
        )  # fmt: skip
        self.single_action_space = self.batch.task.action_space
        self.single_observation_space = self.batch.task.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = None
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.dt = self.batch.dt
        self.rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, bool)
        self._obs = np.zeros((self.num_envs, *self.single_observation_space.shape), np.float32)

    @property
    def step_counts(self) -> dict[str, np.ndarray]:
        """Each environment's physics steps since its episode began, (N,) int arrays:
        ``steps``, ``rejected``, ``cuts`` (:attr:`heave_gym.env.HeaveCompEnv.step_counts`)."""
        return self.batch.step_counts()

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        options = dict(options or {})
        mask = self._reset_mask(options.pop("reset_mask", None))
        self.batch.check_options(options)  # a refused reset changes nothing
        infos: dict[str, Any] = {}
        obs = self._obs.copy()  # a masked reset: the others keep their last observation
        for i, s in enumerate(seed_list(seed, self.num_envs)):
            if mask is not None and not mask[i]:
                continue
            if s is not None:
                self.rngs[i], _ = seeding.np_random(s)
            obs[i], info = self.batch.reset_env(i, self.rngs[i], options)
            infos = self._add_info(infos, info, i)
        self._autoreset[slice(None) if mask is None else mask] = False
        self._obs = obs.copy()
        return obs, infos

    def _reset_mask(self, mask: Any) -> np.ndarray | None:
        """Gymnasium's ``options["reset_mask"]``: a boolean array of N, one True at least."""
        if mask is None:
            return None
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
            got = f"{type(mask).__name__} {getattr(mask, 'dtype', '')}".rstrip()
            raise TypeError(f"options['reset_mask']: expected a numpy array of booleans, got {got}")
        if mask.shape != (self.num_envs,) or not mask.any():
            raise ValueError(f"options['reset_mask']: expected shape ({self.num_envs},) with "
                             f"one True at least, got shape {mask.shape}")  # fmt: skip
        return mask

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = self.batch.task.check_action(actions, self.num_envs)  # before any change
        ended = np.flatnonzero(self._autoreset)
        if self.autoreset_mode == AutoresetMode.DISABLED and len(ended):
            raise ResetNeeded(f"environments {ended.tolist()} ended their episodes: reset them "
                              "with reset(options={'reset_mask': mask}) (autoreset_mode "
                              "DISABLED)")  # fmt: skip
        for i in ended:  # NEXT_STEP: reset after this step
            self.batch.discard(i)
        obs, reward, terminated, truncated, arrays = self.batch.step(actions, checked=True)
        for i in ended:
            obs[i], _ = self.batch.reset_env(i, self.rngs[i])
            reward[i], terminated[i], truncated[i] = 0.0, False, False
        self._autoreset = terminated | truncated
        live = np.ones(self.num_envs, bool)
        live[ended] = False
        if self.autoreset_mode != AutoresetMode.SAME_STEP or not self._autoreset.any():
            self._obs = obs.copy()
            return obs, reward, terminated, truncated, self._step_info(arrays, live)
        done, self._autoreset = self._autoreset, np.zeros(self.num_envs, bool)
        infos = self._step_info(arrays, ~done)  # the step's info; the reset's for the done
        final_obs = np.full(self.num_envs, None, object)
        for i in np.flatnonzero(done):
            final_obs[i] = obs[i].copy()
            obs[i], info = self.batch.reset_env(i, self.rngs[i])
            infos = self._add_info(infos, info, i)
        infos |= {"final_obs": final_obs, "_final_obs": done, "final_info":
                  self._step_info(arrays, done), "_final_info": done.copy()}  # fmt: skip
        self._obs = obs.copy()
        return obs, reward, terminated, truncated, infos

    @staticmethod
    def _step_info(arrays: dict[str, np.ndarray], live: np.ndarray) -> dict[str, Any]:
        """A step's info arrays with their masks: ``live`` environments (a failure's where
        there is one)."""
        infos: dict[str, Any] = {}
        for key, value in arrays.items():
            mask = live & (value != "") if key == "failure" else live
            infos[key], infos[f"_{key}"] = value, mask.copy()
        return infos
