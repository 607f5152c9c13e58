"""``heave-gym train``: a residual (or pure) RL agent with stable-baselines3."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from heave_gym.cli.options import (
    compile_first,
    env_options,
    name_list,
    positive_int,
    require,
    set_option,
    with_config,
    writable,
)
from heave_gym.config import load_config


def add(sub: argparse._SubParsersAction) -> None:
    from heave_gym.rl import ALGOS

    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "train", help="train a residual RL agent on top of the classical controller",
        description="Train SAC (default), TD3 or PPO with stable-baselines3 on HeaveComp-v0; "
        "hyperparameters from heave_gym/rl/hyperparams/<algo>.yml (RL Zoo layout; --hyperparams "
        "for your own). Progress bar, TensorBoard logs (<out>/tb), checkpoints with the "
        "replay buffer, validation-seed evaluation (<out>/curve.csv, best_model.zip); "
        "resumable with --resume. Needs the rl extra: pip install 'heave-gym[rl]'.",
    )  # fmt: skip
    p.add_argument("--algo", choices=ALGOS, default="sac", help="algorithm (default sac)")
    p.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help="environment steps (default: the YAML's n_timesteps)",
    )
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument(
        "--sea-states",
        type=name_list(presets, "sea states"),
        default=["moderate", "rough"],
        help="trained on, one drawn per episode (default moderate,rough)",
    )
    p.add_argument("--hyperparams", type=Path, default=None, help="folder of <algo>.yml files")
    p.add_argument(
        "--eval-freq",
        type=positive_int,
        default=10_000,
        help="steps between validation evaluations (default 10000)",
    )
    p.add_argument(
        "--eval-seeds",
        type=positive_int,
        default=4,
        help="validation seeds per evaluation (default 4)",
    )
    p.add_argument(
        "--warmup",
        type=int,
        default=0,
        help="critic warm-up: steps with the actor frozen (off-policy only)",
    )
    p.add_argument(
        "--checkpoint-freq",
        type=int,
        default=50_000,
        help="steps between checkpoints (0: none; default 50000)",
    )
    p.add_argument("--resume", type=Path, default=None, help="checkpoint zip to continue from")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default results/agents/<algo>_residual, <algo>_pure with --pure)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    env_options(p)  # fmt: skip
    with_config(p)
    set_option(p)  # e.g. --set faults.random.count=1: every training episode has a fault
    p.set_defaults(func=run)


def train_folder(algo: str, pure: bool) -> Path:
    """``train``'s default output folder: one per algorithm and kind (residual or pure)."""
    return Path("results/agents") / f"{algo}_{'pure' if pure else 'residual'}"


def settings_of(args: argparse.Namespace) -> dict[str, object]:
    """The options as a campaign trial's settings (:data:`heave_gym.rl.campaign.SETTINGS`,
    ``set.KEY`` for each ``--set``): a trial and this command train alike from them."""
    from heave_gym.rl.campaign import SETTINGS

    settings = {k: getattr(args, k) for k in SETTINGS}
    settings["randomize"] = args.randomize or "on"
    return settings | {f"set.{k}": v for k, v in args.overrides}


def run(args: argparse.Namespace) -> int:
    require("rl", "stable_baselines3", "torch")
    if not args.no_progress:
        require("rl", "rich", why=" (the progress bar needs it; or --no-progress)")
    from heave_gym.executors import Local
    from heave_gym.rl import ModelError, train
    from heave_gym.rl.campaign import train_arguments

    kwargs = train_arguments(settings_of(args))
    load_config(args.config, overrides=kwargs["overrides"] or None)  # a bad key fails first
    out = args.out or train_folder(args.algo, args.pure)
    writable(out)
    compile_first(Local())  # before the training bar: its clock starts with the steps
    try:
        path = train(args.algo, out, hyperparams=args.hyperparams, resume=args.resume,
                     progress=not args.no_progress, **kwargs)  # fmt: skip
    except (ModelError, ValueError) as exc:
        print(f"heave-gym train: error: {exc}", file=sys.stderr)
        return 2
    beside = [p.name + ("/" if p.is_dir() else "") for p in sorted(out.iterdir()) if p != path]
    print(f"wrote {path} (and {', '.join(beside)} beside it)")
    return 0
