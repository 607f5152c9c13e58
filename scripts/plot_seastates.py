"""Regenerate docs/seastates.png, the README's sea-state figure.

Same as ``heave-gym seastates --out docs``; extra arguments (``--seed``, ``--duration``,
``--config``, ``--out``) are passed on: ``python scripts/plot_seastates.py --seed 3``.
"""

import sys
from pathlib import Path

from heave_gym.cli import main

DOCS = Path(__file__).resolve().parents[1] / "docs"

if __name__ == "__main__":
    raise SystemExit(main(["seastates", "--out", str(DOCS), *sys.argv[1:]]))
