"""The classical controller's benchmark and operability map, run from this folder.

    python baselines/benchmark.py [options]              # = heave-gym benchmark
    python baselines/benchmark.py operability [options]  # = heave-gym operability

Outputs go to ``baselines/results/<command>`` unless ``--out`` says otherwise; the committed
results there were made by these two commands with no options.
"""

import os
import sys
from pathlib import Path

from heave_gym.cli import main

RESULTS = Path(__file__).resolve().parent / "results"

if __name__ == "__main__":
    args = sys.argv[1:]
    command = args.pop(0) if args and args[0] == "operability" else "benchmark"
    out = [] if "--out" in args else ["--out", os.path.relpath(RESULTS / command)]
    raise SystemExit(main([command, *out, *args]))
