"""``HeaveComp-v0`` vectorized: N environments stepped by one compiled call.

:class:`HeaveCompVectorEnv` is the Gymnasium ``VectorEnv`` registered as the id's
``vector_entry_point``::

    envs = gym.make_vec("HeaveComp-v0", num_envs=16, vectorization_mode="vector_entry_point")

It gives the numbers of N single :class:`~heave_gym.env.HeaveCompEnv` (``reset(seed=s)`` seeds
environment i with s + i, as Gymnasium's ``SyncVectorEnv`` does) and autoresets in Gymnasium's
default ``NEXT_STEP`` mode: the step after an episode ends resets that environment and returns
its first observation with reward 0 and no termination or truncation. The numba threads spread
the batch over every core. For stable-baselines3 use :class:`heave_gym.sb3.HeaveCompVecEnv`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from heave_gym.batch import EnvBatch
from heave_gym.config import Config
from heave_gym.controllers import Controller
from heave_gym.env import make_config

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


class HeaveCompVectorEnv(gym.vector.VectorEnv):
    """N ``HeaveComp-v0`` environments in one batch; arguments as :class:`HeaveCompEnv`'s."""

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
        **overrides: Any,
    ) -> None:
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
        self.dt = self.batch.dt
        self.rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, bool)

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
        self.batch.check_options(options)  # a refused reset changes nothing
        infos: dict[str, Any] = {}
        obs = np.empty((self.num_envs, *self.single_observation_space.shape), np.float32)
        for i, s in enumerate(seed_list(seed, self.num_envs)):
            if s is not None:
                self.rngs[i], _ = seeding.np_random(s)
            obs[i], info = self.batch.reset_env(i, self.rngs[i], options)
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        return obs, infos

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = self.batch.task.check_action(actions, self.num_envs)  # before any change
        resetting = np.flatnonzero(self._autoreset)
        for i in resetting:
            self.batch.discard(i)
        obs, reward, terminated, truncated, arrays = self.batch.step(actions, checked=True)
        for i in resetting:
            obs[i], _ = self.batch.reset_env(i, self.rngs[i])
            reward[i], terminated[i], truncated[i] = 0.0, False, False
        self._autoreset = terminated | truncated
        infos: dict[str, Any] = {}
        live = np.ones(self.num_envs, bool)
        live[resetting] = False
        for key, value in arrays.items():
            mask = live & (value != "") if key == "failure" else live
            infos[key], infos[f"_{key}"] = value, mask.copy()
        return obs, reward, terminated, truncated, infos
