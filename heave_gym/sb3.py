"""``HeaveComp-v0`` as a stable-baselines3 ``VecEnv``: N environments in one compiled call.

SB3's conventions: ``reset()`` returns only observations (seeds from :meth:`VecEnv.seed`,
options from :meth:`VecEnv.set_options`); a finished environment is reset within the same
``step_wait``, its last observation in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` telling truncation from termination. Importing this module
needs stable-baselines3 (``pip install stable-baselines3``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv

from heave_gym.batch import EnvBatch
from heave_gym.config import Config, check_arguments
from heave_gym.env import make_config

__all__ = ["HeaveCompVecEnv"]


class HeaveCompVecEnv(VecEnv):
    """N ``HeaveComp-v0`` environments for stable-baselines3; arguments as HeaveCompEnv's."""

    def __init__(
        self,
        num_envs: int,
        config: str | Path | Mapping[str, Any] | Config | None = None,
        **kwargs: Any,
    ) -> None:
        overrides = {k: v for k, v in kwargs.items() if k not in _BATCH_ARGS}
        check_arguments("HeaveCompVecEnv", ("num_envs", "config", *_BATCH_ARGS), overrides)
        self.config = make_config(config, overrides)
        self.batch = EnvBatch(self.config, int(num_envs),
                              **{k: v for k, v in kwargs.items() if k in _BATCH_ARGS})  # fmt: skip
        task = self.batch.task
        self.render_mode = None
        super().__init__(int(num_envs), task.observation_space, task.action_space)
        self.rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        for options in self._options:  # a refused reset changes nothing
            self.batch.check_options(options)
        obs = np.empty((self.num_envs, *self.observation_space.shape), np.float32)
        for i in range(self.num_envs):
            if self._seeds[i] is not None:
                self.rngs[i], _ = seeding.np_random(self._seeds[i])
            obs[i], self.reset_infos[i] = self.batch.reset_env(i, self.rngs[i], self._options[i])
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait: call step_async first")
        obs, reward, terminated, truncated, arrays = self.batch.step(self._actions)
        self._actions = None
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i, info in enumerate(infos):
            for key, value in arrays.items():
                if key != "failure" or value[i]:
                    info[key] = value[i].copy() if key == "tool_error" else value[i]
        done = terminated | truncated
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            obs[i], self.reset_infos[i] = self.batch.reset_env(i, self.rngs[i])
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        """Nothing to release: the batch lives in this process."""

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


_BATCH_ARGS = (
    "residual_mode",
    "residual_scale",
    "classical",
    "sea_state",
    "randomize",
    "controller",
)
