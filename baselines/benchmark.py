"""The classical controller's benchmark and operability map from the checkout.

    python baselines/benchmark.py [options]              # = heave-gym benchmark [options]
    python baselines/benchmark.py operability [options]  # = heave-gym operability [options]

Outputs go to ``results/<command>`` unless ``--out`` says otherwise. The committed results in
``baselines/results/<command>`` were made with ``--out baselines/results/<command>`` and no
other option (their ``summary.json`` records the command).
"""

import sys

from heave_gym.cli import main

if __name__ == "__main__":
    args = sys.argv[1:]
    command = args.pop(0) if args and args[0] == "operability" else "benchmark"
    raise SystemExit(main([command, *args]))
