"""Hyperparameters: the RL Baselines3 Zoo files shipped in ``heave_gym/rl/hyperparams``
(package data), read safely, and the algorithms they configure."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym import ENV_ID
from heave_gym.config import parse_yaml, read_text

ALGOS = ("sac", "td3", "ppo")

DEFAULT_HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"  #: package data


#: activation functions a hyperparameter file may name (``nn.ReLU``, ``th.nn.Tanh``, ...)
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
_MODULES = ("nn", "th.nn", "torch.nn")


def _policy_kwargs(text: str | dict) -> dict:
    """The zoo writes policy_kwargs as a string, ``"dict(net_arch=[256, 256])"``. It is parsed,
    never run: ``dict(...)`` with keywords, lists, tuples, numbers, strings, True/False/None
    and the activation functions of :data:`ACTIVATIONS` by name; anything else is refused."""
    if isinstance(text, dict):
        return text
    try:
        tree = ast.parse(str(text), mode="eval")
        value = _literal(tree.body, str(text))
    except SyntaxError:
        raise ValueError(f"policy_kwargs: not a Python expression: {text!r}") from None
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs: expected dict(...), got {text!r}")
    return value


def _literal(node: ast.expr, text: str) -> Any:
    """One node of a policy_kwargs expression (see :func:`_policy_kwargs`)."""
    if isinstance(node, ast.Constant) and (node.value is None or isinstance(
            node.value, int | float | str)):  # fmt: skip
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        value = _literal(node.operand, text)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return -value
    if isinstance(node, ast.List | ast.Tuple):
        items = [_literal(item, text) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if (isinstance(node, ast.Call) and ast.unparse(node.func) == "dict" and not node.args
            and all(k.arg for k in node.keywords)):  # fmt: skip
        return {k.arg: _literal(k.value, text) for k in node.keywords}
    if isinstance(node, ast.Attribute) and node.attr in ACTIVATIONS:
        if ast.unparse(node.value) in _MODULES:
            import torch

            return getattr(torch.nn, node.attr)
    allowed = f"dict(...), lists, numbers, strings and nn.{'/'.join(ACTIVATIONS)}"
    raise ValueError(f"policy_kwargs: {ast.unparse(node)!r} in {text!r} is not allowed "
                     f"(only {allowed})")  # fmt: skip


def load_hyperparams(algo: str, folder: Path | None = None) -> dict[str, Any]:
    """The algorithm's entry for HeaveComp-v0: n_timesteps, policy, n_envs and its kwargs."""
    if algo not in ALGOS:
        raise ValueError(f"algo: {algo!r} is not one of {', '.join(ALGOS)}")
    path = (folder or DEFAULT_HYPERPARAMS) / f"{algo}.yml"
    data = parse_yaml(read_text(path, "the hyperparameter file"), str(path))
    if not isinstance(data, dict) or not isinstance(data.get(ENV_ID), dict):
        raise ValueError(f"{path}: no entry for {ENV_ID}")
    hp = dict(data[ENV_ID])
    if "policy_kwargs" in hp:
        try:
            hp["policy_kwargs"] = _policy_kwargs(hp["policy_kwargs"])
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return hp


def algorithm(algo: str) -> type:
    from stable_baselines3 import PPO, SAC, TD3

    return {"sac": SAC, "td3": TD3, "ppo": PPO}[algo]


def constructor_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Algorithm constructor kwargs from a zoo entry (TD3's noise keys become a noise object)."""
    from stable_baselines3.common.noise import NormalActionNoise

    kw = {k: v for k, v in hp.items() if k not in ("n_timesteps", "policy", "n_envs")}
    if algo == "td3" and kw.pop("noise_type", None) == "normal":
        std = float(kw.pop("noise_std", 0.1))
        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))
    return kw
