"""The classical controller's response to a pure sinusoidal heave: gain, lead and delay.

``python scripts/heave_response.py [--frequency 0.5] [--latency 0 5 10] [--set KEY=VALUE ...]``
runs the closed loop on the sinusoid source (``waves.kind=sinusoid``, no pitch, 50 mm) for
each motion-reference-unit latency (ticks), fits the vertical tool-point error over 10-30 s
with :func:`heave_gym.evaluation.sinusoid_response` and prints, per latency: RMS e_y, the
fit's in-phase and quadrature parts, the lead τ of e_y ≈ τ ḣ, what the fit leaves, and the
actuator chain's gain g and delay d identified under the task-space loop (d < 0: the pistons
run ahead of their command). ``--set controller.ff_flow_scale=[1,1,1]`` (the ``nominal_ff``
ablation) shows the uncalibrated feed-forward's over-drive (g > 1) and the lead it causes.
It writes nothing.
"""

from __future__ import annotations

import argparse

import heave_gym
from heave_gym.cli import assignment
from heave_gym.evaluation import sinusoid_response

HEAVE = {"waves.kind": "sinusoid", "waves.sinusoid.pitch_amplitude": 0.0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frequency", type=float, default=0.5, help="heave frequency, Hz")
    parser.add_argument("--latency", type=int, nargs="+", default=[0, 5, 10],
                        help="MRU latencies to run, ticks (default 0 5 10)")  # fmt: skip
    parser.add_argument("--set", type=assignment, action="append", default=[],
                        metavar="KEY=VALUE", help="parameter override (repeatable)")  # fmt: skip
    args = parser.parse_args(argv)
    base = {**HEAVE, "waves.sinusoid.heave_frequency": args.frequency, **dict(args.set)}
    print("| MRU latency (ms) | RMS e_y (mm) | in-phase (mm) | quadrature (mm) | lead τ (ms) "
          "| fit residual (mm) | actuator gain g | actuator delay d (ms) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for latency in args.latency:
        config = heave_gym.load_config(overrides={**base, "sensors.mru_latency": latency})
        rms, r = sinusoid_response(config)
        print(f"| {latency * config.sim.dt_ctrl * 1e3:g} | {rms:.3f} | {r.in_phase:+.3f} | "
              f"{r.quadrature:+.3f} | {r.lead * 1e3:+.2f} | {r.residual:.3f} | {r.gain:.4f} | "
              f"{r.delay * 1e3:.2f} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
