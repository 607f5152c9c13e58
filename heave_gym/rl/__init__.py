"""Residual reinforcement learning on top of the classical controller (stable-baselines3).

``heave-gym train`` and ``heave-gym evaluate`` run here. Residual practice:

- the policy starts as the classical controller: the actor's last layer is zeroed, so the
  deterministic action is 0 (= the classical command) until learning moves it;
- optional critic warm-up: the actor's learning rate is held at 0 for the first steps while
  the critic learns the classical controller's values;
- the residual sees only what the environment observes; its scale is the env's
  (``env.residual_scale``);
- training uses the training wave seeds (the env draws them from 100000 up), evaluation during
  training the validation split, ``evaluate`` the held-out test split: three disjoint ranges
  (:data:`heave_gym.evaluation.SPLITS`).

Hyperparameters come from ``heave_gym/rl/hyperparams/<algo>.yml`` (package data) in the RL
Baselines3 Zoo layout (:mod:`heave_gym.rl.hyperparameters`).
A trained model is ``<out>/model.zip`` with ``<out>/model.json`` beside it: the algorithm,
the environment arguments and the spaces, which ``evaluate`` checks before it runs anything.
"""

from __future__ import annotations

from heave_gym.rl.evaluation import evaluate
from heave_gym.rl.hyperparameters import ALGOS, load_hyperparams
from heave_gym.rl.models import ModelError, load_model, read_metadata, save_model
from heave_gym.rl.training import policy_fn, train, validation_rms, zero_last_layer

__all__ = [
    "ALGOS",
    "ModelError",
    "evaluate",
    "load_hyperparams",
    "load_model",
    "policy_fn",
    "read_metadata",
    "save_model",
    "train",
    "validation_rms",
    "zero_last_layer",
]
