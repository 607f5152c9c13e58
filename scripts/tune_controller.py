"""Repeatable gain search of the classical controllers, on training wave seeds only.

Coordinate search over a fixed grid, in three stages. A candidate's score is its mean RMS‖e‖
(mm) over the training seeds of the moderate and rough sea states (30 s episodes), taken on
the nominal plant and on two corners of the domain-randomisation box ``env.randomize``
(heaviest payload, softest oil, fastest valves, least friction; and the opposite corner), the
controller keeping its nominal model, whichever is worst: gains on the edge of a hydraulic
resonance score badly, so the winner keeps its stability margin over the plants an agent is
later compared on. With ``--calibrate-ff``, first the feed-forward's valve flow is calibrated
(``controller.ff_flow_scale``; without it the parameter file's value is kept): under the
feed-forward of the base motion alone (K_p = 0, no PI, no null-space motion, so that no gain
of the parameter file enters) on the training seeds of both sea states, nominal plant, the
least-squares gain of each piston's true speed on its commanded one, applied and measured
again (what is left), and reported at the winner's gains too (where the null-space motion
adds larger openings, the telescope's most). At the
few-% openings of heave compensation the chambers' compliance adds to the orifice flow, so the
pistons run faster than the steady-state inversion (22) expects (docs/limitations.md).
Then the stages, with that calibration:

1. task-space gains K_p, K_d and the null-space gain k_0, valve PI at the starting guess;
2. the valve PI, parametrised per joint as k_p,i = g · s_i (s_i the feed-forward slope
   A_A/(K_v √(p_S/2)) of (22) at half supply) and k_i,i = k_p,i / T_i;
3. K_p and k_0 again around the stage-2 optimum.

``--controller enhanced`` searches the stronger baseline (:mod:`heave_gym.enhanced`) the same
way, keeping the paper's controller's valve PI, null-space gain and flow calibration from the
parameter file: stage 1 its task-space gain K_p × the dynamic pressure feedback g × the lead τ
of its prediction horizon, stage 2 K_p and g again at 0.7, 1 and 1.4 times the stage-1 winner,
stage 3 τ again, 0.5 ms either side (default output ``results/tuning_enhanced``; the committed
table was made with ``--controller enhanced --out baselines/results/tuning_enhanced``).

Candidates whose smallest joint margin falls below ``--margin`` (fraction of the joint range)
are infeasible. The script writes ``tuning.json`` and ``tuning.md`` (every candidate's score)
into ``--out`` (default ``results/tuning``) and prints the winner as parameter-file lines; the
default ``params.yaml`` carries them, and ``tests/test_controller.py`` checks that it does. The
committed table was made with ``--calibrate-ff --out baselines/results/tuning``.

    python scripts/tune_controller.py --calibrate-ff     # ~2-3 min on 2 cores
    python scripts/tune_controller.py --controller enhanced
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

import heave_gym
from heave_gym import core
from heave_gym.controller import CS
from heave_gym.controllers import resolve
from heave_gym.evaluation import Episode, evaluate, split_seeds
from heave_gym.hydraulics import HYD
from heave_gym.io import write_json, write_text
from heave_gym.plant import Plant
from heave_gym.simulation import Simulation, start_episode

OUT = Path("results/tuning")
PRESETS = ("moderate", "rough")
STAGE1 = {"kp": [2.0, 3.0, 5.0, 8.0], "kd": [0.0, 0.3], "k0": [0.25, 0.5, 1.0]}
STAGE2 = {"g": [0.0, 0.03, 0.1, 0.2, 0.4], "T": [0.05, 0.2, 1.0]}
#: the stronger baseline's stage 1: K_p (1/s), pressure feedback g (m/(s Pa)), lead τ (s)
ENHANCED_STAGE1 = {"kp": [10.0, 20.0, 30.0, 45.0], "g": [3.0e-9, 1.0e-8, 2.0e-8],
                   "lead": [-0.002, 0.0, 0.002]}  # fmt: skip


def corner(
    config: heave_gym.Config, payload: float, beta: float, valve: float, friction: float
) -> dict:
    """Overrides of a plant at a corner of the ``env.randomize`` box (factors on nominal)."""
    h = config.hydraulics
    scale = lambda values, f: [float(v) * f for v in values]  # noqa: E731
    return {
        "manipulator.m_payload": payload,
        "hydraulics.bulk_modulus": h.bulk_modulus * beta,
        "hydraulics.valve.nominal_flow": scale(h.valve.nominal_flow, valve),
        "hydraulics.friction.coulomb": scale(h.friction.coulomb, friction),
        "hydraulics.friction.static": scale(h.friction.static, friction),
        "hydraulics.friction.viscous": scale(h.friction.viscous, friction),
    }


def perturbed_plants(config: heave_gym.Config) -> dict[str, dict]:
    """Two corners of the randomisation box: heavy, soft, fast valves, worn seals (the least
    damped, highest loop gain) and light, stiff, slow valves, new seals."""
    r = config.env.randomize
    return {
        "heavy_soft_fast": corner(config, r.payload[1], r.bulk_modulus_scale[0],
                                  r.valve_gain_scale[1], r.friction_scale[0]),
        "light_stiff_slow": corner(config, r.payload[0], r.bulk_modulus_scale[1],
                                   r.valve_gain_scale[0], r.friction_scale[1]),
    }  # fmt: skip


def piston_gain(
    config: heave_gym.Config, seeds: list[int], duration: float, k0: float = 0.0
) -> np.ndarray:
    """Per cylinder, the least-squares gain of the true piston speed C(q) q̇ on the commanded
    v_ref under the feed-forward of the base motion alone (K_p, K_d and the PI off, the
    null-space gain ``k0``, 0 by default: no gain of the parameter file enters), pooled over
    PRESETS × ``seeds`` after the ramp-in, sampled at the agent rate."""
    config = config.replace({"controller.kp": 0.0, "controller.kd": 0.0, "controller.k0": k0,
                             "controller.feedback": False})  # fmt: skip
    runs = [(p, s) for p in PRESETS for s in seeds]
    sim = Simulation(config, len(runs))
    for i, (preset, seed) in enumerate(runs):
        start_episode(sim, i, seed, preset)
    arm = heave_gym.Manipulator(config)
    num, den = np.zeros(3), np.zeros(3)
    for k in range(round(duration / config.sim.dt_agent)):
        sim.run()
        if (k + 1) * config.sim.dt_agent <= config.waves.ramp_time:
            continue
        x = sim.plant.state
        for i in range(len(runs)):
            q, qd = x[i, core.X.Q : core.X.Q + 3], x[i, core.X.QD : core.X.QD + 3]
            v = np.diag(arm.cylinder_jacobian(q)) * qd
            v_ref = sim.cs[i, CS.VREF : CS.VREF + 3]
            num += v * v_ref
            den += v_ref * v_ref
    return num / den


def calibrate(config: heave_gym.Config, seeds: list[int], duration: float) -> tuple[list, list]:
    """``controller.ff_flow_scale``: the piston gain at scale 1, then the gain left with it."""
    gain = piston_gain(config.replace({"controller.ff_flow_scale": [1.0, 1.0, 1.0]}), seeds,
                       duration)  # fmt: skip
    scale = [float(v) for v in np.round(gain, 3)]
    left = piston_gain(config.replace({"controller.ff_flow_scale": scale}), seeds, duration)
    return scale, [float(v) for v in left]


def ff_slopes(config: heave_gym.Config) -> np.ndarray:
    """s_i = A_A / (K_v √(p_S/2)): valve opening per piston speed of (22), s/m."""
    hyd = Plant(config, 1).hyd[0]
    return hyd[:, HYD.AREA_A] / (hyd[:, HYD.K_VALVE] * np.sqrt(0.5 * hyd[:, HYD.P_SUPPLY]))


def overrides(c: dict[str, float], slopes: np.ndarray) -> dict[str, object]:
    """Parameter-file overrides of a candidate: the paper's controller's (kp, kd, k0, g, T),
    or the stronger baseline's (kp, g, lead)."""
    if "lead" in c:
        return {"enhanced.kp": c["kp"], "enhanced.pressure_feedback": c["g"],
                "enhanced.lead": c["lead"]}  # fmt: skip
    kpv = c["g"] * slopes
    return {
        "controller.kp": c["kp"],
        "controller.kd": c["kd"],
        "controller.k0": c["k0"],
        "controller.valve_kp": [float(v) for v in np.round(kpv, 4)],
        "controller.valve_ki": [float(v) for v in np.round(kpv / c["T"], 4)],
    }


def score(
    config: heave_gym.Config,
    cands: list[dict[str, float]],
    seeds: list[int],
    duration: float,
    margin: float,
    controller: str = "classical",
) -> list[dict[str, float]]:
    """Every candidate's mean RMS‖e‖, worst margin and saturation over presets × seeds."""
    slopes = ff_slopes(config)  # config carries the feed-forward flow scale, if calibrated
    pack = resolve(controller).controller.pack
    cps = [pack(config.replace(overrides(c, slopes))) for c in cands]
    episodes = [Episode(p, s, cps[i], str(i), controller)
                for i, c in enumerate(cands) for p in PRESETS for s in seeds]  # fmt: skip
    plants = [
        None,
        *(heave_gym.load_config(overrides=o) for o in perturbed_plants(config).values()),
    ]
    fmt = "{l_bar}{bar}| {n:.0f}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}]"  # whole episodes
    with tqdm(total=len(plants) * len(episodes), unit="episode", leave=False,
              bar_format=fmt) as bar:  # fmt: skip
        tick = _ticker(bar, config, duration)
        per_plant = [
            evaluate(config, episodes, duration=duration, plant=p, tick=tick) for p in plants
        ]
    rows = []
    for i, c in enumerate(cands):
        mine = [[r.metrics for r in res if r.episode.label == str(i)] for res in per_plant]
        rms = max(float(np.mean([m["rms_e"] for m in ms])) for ms in mine)
        worst = min(m["min_margin"] for ms in mine for m in ms)
        sat = max(float(np.mean([m["saturation"] for m in ms])) for ms in mine)
        ok = worst >= margin and math.isfinite(rms)
        rows.append(c | {"rms_e": rms, "min_margin": worst, "saturation": sat, "feasible": ok})
    return rows


def _ticker(bar: tqdm, config: heave_gym.Config, duration: float) -> Callable[[int], None]:
    """Advance ``bar`` by episodes: a batch of n reports n / n_steps per agent step."""
    n_steps = round(duration / config.sim.dt_agent)
    return lambda n: bar.update(n / n_steps)


def best(rows: list[dict[str, float]]) -> dict[str, float]:
    feasible = [r for r in rows if r["feasible"]]
    if not feasible:
        raise SystemExit("tune: no feasible candidate (every one hits a joint margin)")
    return min(feasible, key=lambda r: r["rms_e"])


def refine(c: dict[str, float], names: tuple[str, ...] = ("kp", "k0")) -> dict[str, list[float]]:
    """The last stage: ``names`` (K_p and k_0) at 0.7, 1 and 1.4 times their current values
    (to 4 decimals, or 4 significant digits below 0.001)."""
    near = lambda v: round(v, 4) if abs(v) >= 1e-3 else float(f"{v:.4g}")  # noqa: E731
    return {name: [near(c[name] * f) for f in (0.7, 1.0, 1.4)] for name in names}


def grid(base: dict[str, float], axes: dict[str, list[float]]) -> list[dict[str, float]]:
    keys = list(axes)
    return [base | dict(zip(keys, vals, strict=True)) for vals in itertools.product(*axes.values())]


def markdown(
    stages: list[list[dict[str, float]]], calibration: dict[str, object], controller: str
) -> str:
    cols = [*stages[0][0], "rms_e", "min_margin", "saturation", "feasible"]
    cols = list(dict.fromkeys(c for c in cols if c not in ("rms_e", "min_margin", "saturation",
                                                            "feasible"))) + cols[-4:]  # fmt: skip
    command = "python scripts/tune_controller.py" + (" --calibrate-ff" if calibration else "")
    if controller != "classical":
        command += f" --controller {controller}"
    who = "classical controller" if controller == "classical" else f"{controller} controller"
    lines = [f"# Gain search of the {who}", ""]
    lines += [
        f"Score: mean RMS‖e‖ (mm) over {', '.join(PRESETS)} × the training seeds, the worse "
        "of the nominal plant and two corners of the randomisation box (env.randomize: heavy, "
        "soft, fast valves, worn seals; light, stiff, slow valves, new seals); min_margin and "
        f"saturation are the worst over the three. Produced by `{command}`.",
        "",
    ]
    if calibration:
        left = [round(float(v), 4) for v in calibration["piston_gain_left"]]
        at = [round(float(v), 4) for v in calibration["piston_gain_at_winner"]]
        lines += [
            f"Feed-forward flow scale (controller.ff_flow_scale): {calibration['ff_flow_scale']}, "
            "measured under the feed-forward of the base motion alone (K_p, k_0 and the PI "
            f"off); the pistons' speed per commanded speed left with it: {left}; at the "
            f"winner's gains (the null-space motion included): {at}.",
            "",
        ]
    for k, rows in enumerate(stages, 1):
        lines += [f"## Stage {k}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for r in sorted(rows, key=lambda r: r["rms_e"]):
            cells = [f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=4, help="training seeds per sea state")
    parser.add_argument("--duration", type=float, default=30.0, help="episode length, s")
    parser.add_argument("--margin", type=float, default=0.05, help="smallest joint margin")
    parser.add_argument("--out", type=Path, default=None,
                        help=f"output folder (default {OUT}, {OUT}_enhanced)")  # fmt: skip
    parser.add_argument(
        "--calibrate-ff", action="store_true", help="calibrate controller.ff_flow_scale first"
    )
    parser.add_argument("--controller", choices=["classical", "enhanced"], default="classical",
                        help="whose gains (default classical, the paper's)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.controller == "enhanced" and args.calibrate_ff:
        parser.error("--calibrate-ff: the enhanced controller keeps the paper's calibration")
    out = args.out or (OUT if args.controller == "classical" else Path(f"{OUT}_enhanced"))
    config = heave_gym.load_config()
    seeds = split_seeds("train", args.seeds)
    if args.controller == "enhanced":
        return search_enhanced(config, seeds, args, out)
    start = {"kp": 5.0, "kd": 0.0, "k0": 0.5, "g": 0.1, "T": 0.2}
    t0 = time.perf_counter()
    calibration: dict[str, Any] = {}
    if args.calibrate_ff:
        scale, left = calibrate(config, seeds, args.duration)
        print(f"feed-forward flow scale {scale} (gain left {np.round(left, 3).tolist()})",
              file=sys.stderr)  # fmt: skip
        config = config.replace({"controller.ff_flow_scale": scale})
        calibration = {"ff_flow_scale": scale, "piston_gain_left": left}
    stages: list[list[dict[str, float]]] = []
    for k in (1, 2, 3):
        axes = STAGE1 if k == 1 else STAGE2 if k == 2 else refine(start)
        print(f"stage {k}: {math.prod(map(len, axes.values()))} candidates", file=sys.stderr)
        rows = score(config, grid(start, axes), seeds, args.duration, args.margin)
        stages.append(rows)
        start = {key: best(rows)[key] for key in start}
    win = best(stages[-1])
    chosen = overrides(win, ff_slopes(config))
    if calibration:
        chosen = {"controller.ff_flow_scale": calibration["ff_flow_scale"], **chosen}
        at_winner = piston_gain(config.replace(chosen), seeds, args.duration, win["k0"])
        calibration["piston_gain_at_winner"] = [float(v) for v in at_winner]
    finish(out, seeds, args, calibration, win, chosen, stages, "classical", t0)
    return 0


def search_enhanced(
    config: heave_gym.Config, seeds: list[int], args: argparse.Namespace, out: Path
) -> int:
    """The stronger baseline's three stages (module docstring)."""
    t0 = time.perf_counter()
    stages: list[list[dict[str, float]]] = []
    start = {"kp": 30.0, "g": 1.0e-8, "lead": 0.0}
    for k in (1, 2, 3):
        axes = (
            ENHANCED_STAGE1
            if k == 1
            else refine(start, ("kp", "g"))
            if k == 2
            else {"lead": [round(start["lead"] + d, 4) for d in (-5e-4, 0.0, 5e-4)]}
        )
        print(f"stage {k}: {math.prod(map(len, axes.values()))} candidates", file=sys.stderr)
        rows = score(config, grid(start, axes), seeds, args.duration, args.margin, "enhanced")
        stages.append(rows)
        start = {key: best(rows)[key] for key in start}
    win = best(stages[-1])
    finish(out, seeds, args, {}, win, overrides(win, ff_slopes(config)), stages, "enhanced", t0)
    return 0


def finish(
    out: Path,
    seeds: list[int],
    args: argparse.Namespace,
    calibration: dict[str, Any],
    win: dict[str, float],
    chosen: dict[str, object],
    stages: list[list[dict[str, float]]],
    controller: str,
    t0: float,
) -> None:
    """Write tuning.json and tuning.md, print the winner as parameter-file lines."""
    extra = {} if controller == "classical" else {"controller": controller}
    write_json(out / "tuning.json", {**extra, "score": "mean rms_e, mm",
               "presets": list(PRESETS), "seeds": seeds, "duration": args.duration,
               "margin": args.margin, **calibration, "best": win, "overrides": chosen,
               "stages": stages})  # fmt: skip
    write_text(out / "tuning.md", markdown(stages, calibration, controller))
    print(f"best: RMS {win['rms_e']:.3f} mm after {time.perf_counter() - t0:.0f} s; params.yaml:")
    for key, value in chosen.items():
        print(f"  {key}: {value}")


if __name__ == "__main__":
    raise SystemExit(main())
