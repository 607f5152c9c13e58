"""Train a residual agent from this folder: ``heave-gym train`` with its options.

    python agents/train.py [options]        # e.g. --algo td3 --steps 100000

Outputs go to ``agents/models/<algo>_residual`` (``<algo>_pure`` with ``--pure``) unless
``--out`` says otherwise; the committed SAC model there was made by this command with
``--warmup 5000`` and otherwise its defaults.
"""

import sys
from pathlib import Path

from heave_gym.cli import main

MODELS = Path(__file__).resolve().parent / "models"

if __name__ == "__main__":
    args = sys.argv[1:]
    algo = args[args.index("--algo") + 1] if "--algo" in args else "sac"
    name = f"{algo}_{'pure' if '--pure' in args else 'residual'}"
    out = [] if "--out" in args else ["--out", str(MODELS / name)]
    raise SystemExit(main(["train", *out, *args]))
