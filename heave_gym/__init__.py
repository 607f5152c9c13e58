"""heave-gym: a heave-compensated redundant hydraulic manipulator on a wave-driven base.

Implements "Tool-Point Control for a Redundant Heave Compensated Hydraulic Manipulator"
(``docs/design.md`` in the repository: the model, its corrections to the paper, the layout).
Importing the package registers the Gymnasium id ``HeaveComp-v0``.
"""

import gymnasium as gym

from heave_gym.config import Config, ConfigError, default_config_path, load_config
from heave_gym.dynamics import Manipulator

__all__ = ["Config", "ConfigError", "Manipulator", "default_config_path", "load_config"]
__version__ = "0.1.0"

ENV_ID = "HeaveComp-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="heave_gym.env:HeaveCompEnv",
        vector_entry_point="heave_gym.vector:HeaveCompVectorEnv",
    )
