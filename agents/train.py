"""Train a residual agent from the checkout: the same as ``heave-gym train``, options and all.

    python agents/train.py [options]        # e.g. --algo td3 --steps 100000

Outputs go to ``results/agents/<algo>_residual`` (``<algo>_pure`` with ``--pure``) unless
``--out`` says otherwise. The committed models in ``agents/models/`` were made with
``--out agents/models/<name>`` (docs/rl.md gives each command).
"""

import sys

from heave_gym.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["train", *sys.argv[1:]]))
