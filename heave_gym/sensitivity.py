"""Which assumptions matter: global sensitivity of the controllers over the plausible box, and
the robustness map over random plants of a box.

Most of the plant's parameters are assumptions (their ``source`` says so); each uncertain one
carries a plausible range (``plausible`` in the parameter file, the factors of
:func:`heave_gym.randomize.plausible_box`). Every sample here is a plant drawn from those
ranges that the controllers run on *unchanged*: their nominal model and gains stay the
parameter file's (model mismatch, as in domain randomisation), on held-out wave seeds, with the
passive case (valves closed) on the same plant and waves for the ratio.

Per sample and controller the outputs are means over the seeds of

- ``rms_e``: RMS‖e‖ in mm after the ramp-in, and ``log_rms_e`` its decimal logarithm (a
  factor of error: the few plants where a controller fails do not drown the rest);
- ``ratio``: the compensation ratio 1 − RMS‖e‖ / RMS‖e_passive‖;
- ``stable``: the fraction of seeds whose episode is stable: it did not fail numerically and
  the RMS of its error over the last :data:`TAIL` seconds (after the ramp-in) stays below
  :data:`UNSTABLE` times the passive case's over the same seconds.

A failed episode counts as no compensation (its error the passive one's, ratio 0).

The study (:func:`run_study`, ``heave-gym sensitivity``) has three stages, each a sweep of the
benchmark's engine (:func:`heave_gym.benchmark.run_sweep`: resumable, local pool or Ray):

1. the tornado: each factor alone at the low and the high end of its range;
2. Morris elementary effects (SALib) over every factor: μ*, its confidence interval and σ;
3. Sobol indices (SALib, Saltelli's scheme): first order S1 and total ST with 95 %
   intervals, per controller over its most influential factors by Morris μ* of ``rms_e``
   (the others at their nominal values).

The robustness map (:func:`run_robustness`, ``heave-gym robustness``): each controller's
fraction of stable samples and the distribution of its ratio (median, 5th percentile, worst)
over uniform random samples of the plausible box or of the randomisation box.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from heave_gym.benchmark import run_sweep
from heave_gym.config import Config
from heave_gym.executors import Local, RayTasks
from heave_gym.randomize import Draw, Factor, box_overrides, plausible_box
from heave_gym.results import Run

__all__ = ["OUTPUTS", "TAIL", "UNSTABLE", "Study", "outputs", "randomization_overrides",
           "ranking", "robustness_markdown", "run_robustness", "run_study",
           "study_markdown"]  # fmt: skip

TAIL = 5.0  #: s: the end of an episode whose error decides its stability
UNSTABLE = 0.5  #: an episode ending above this fraction of the passive error is unstable
OUTPUTS = ("rms_e", "log_rms_e", "ratio", "stable")
CHUNK = 32  #: runs per work unit: a batch of one controller over several plants


@dataclass
class Study:
    """What every stage shares: the parameter file and overrides (both the plant's and the
    controllers' model), the controllers, the sea state, held-out seeds, the duration, the
    output folder, the executor and a progress factory (label → (update, close))."""

    config: Config
    config_path: str | None
    overrides: dict[str, Any]
    controllers: list[str]
    preset: str
    seeds: list[int]
    duration: float
    out: Any
    executor: Local | RayTasks
    progress: Callable[[str], tuple[Callable[[int, int], None], Callable[[], None]]] | None = None
    seconds: dict[str, dict[str, float]] = field(default_factory=dict)  # stage → timing

    def run(self, stage: str, plants: dict[str, dict[str, Any]], controllers: Sequence[str]
            ) -> dict[str, dict[str, dict[str, float]]]:  # fmt: skip
        """The runs of ``plants`` (cell → plant overrides) for ``controllers`` and the
        passive case; cell → controller → :func:`outputs`."""
        names = list(dict.fromkeys([*controllers, "passive"]))
        runs = [Run(cell, self.preset, c, s) for c in names for cell in plants for s in self.seeds]
        bar, close = self.progress(stage) if self.progress else (None, lambda: None)
        found: list[int] = []  # the runs found on disk: the first report

        def update(done: int, total: int) -> None:
            if not found:
                found.append(done)
            if bar:
                bar(done, total)

        start = time.perf_counter()
        try:
            records = run_sweep(self.config_path, dict.fromkeys(plants, self.overrides), runs,
                                self.duration, self.out, executor=self.executor,
                                progress=update, plants=plants, chunk=CHUNK,
                                tail=TAIL)  # fmt: skip
        finally:
            close()
        self.seconds[stage] = {"wall_s": time.perf_counter() - start,
                               "episodes": len(runs) - found[0]}  # fmt: skip
        return {cell: {c: outputs(records, cell, self.preset, c, self.seeds)
                       for c in controllers} for cell in plants}  # fmt: skip


def outputs(
    records: dict[str, dict[str, Any]], cell: str, preset: str, controller: str,
    seeds: Sequence[int],
) -> dict[str, float]:  # fmt: skip
    """A sample's outputs (:data:`OUTPUTS`) for ``controller``: means over ``seeds``."""
    rms, ratio, stable = [], [], []
    for seed in seeds:
        mine = records[Run(cell, preset, controller, seed).key]["metrics"]
        passive = records[Run(cell, preset, "passive", seed).key]["metrics"]
        ok = math.isfinite(mine["rms_e"])
        e = mine["rms_e"] if ok else passive["rms_e"]
        rms.append(e)
        ratio.append(1.0 - e / passive["rms_e"])
        stable.append(ok and mine["rms_e_tail"] < UNSTABLE * passive["rms_e_tail"])
    return {"rms_e": float(np.mean(rms)), "log_rms_e": math.log10(float(np.mean(rms))),
            "ratio": float(np.mean(ratio)), "stable": float(np.mean(stable))}  # fmt: skip


def _problem(factors: Sequence[Factor]) -> dict[str, Any]:
    """SALib's problem on the unit cube: each factor's range is mapped by :meth:`Factor.at`."""
    return {"num_vars": len(factors), "names": [f.key for f in factors],
            "bounds": [[0.0, 1.0]] * len(factors)}  # fmt: skip


def _cells(prefix: str, factors: Sequence[Factor], x: np.ndarray) -> dict[str, dict[str, Any]]:
    return {f"{prefix}/{i:05d}": box_overrides(factors, row) for i, row in enumerate(x)}


def _column(results: dict[str, dict[str, dict[str, float]]], controller: str, output: str
            ) -> np.ndarray:  # fmt: skip
    return np.array([results[cell][controller][output] for cell in results])


def tornado(study: Study, factors: Sequence[Factor]) -> dict[str, Any]:
    """Each factor alone at its low and high end (the others nominal), and the nominal plant:
    controller → {"nominal": outputs, "factors": key → {"low", "high": outputs}}."""
    plants = {"tornado/nominal": {}}
    for f in factors:
        plants[f"tornado/{f.key}/low"] = {f.key: f.at(0.0)}
        plants[f"tornado/{f.key}/high"] = {f.key: f.at(1.0)}
    res = study.run("tornado", plants, study.controllers)
    return {c: {"nominal": res["tornado/nominal"][c],
                "factors": {f.key: {end: res[f"tornado/{f.key}/{end}"][c]
                                    for end in ("low", "high")} for f in factors}}
            for c in study.controllers}  # fmt: skip


def morris(study: Study, factors: Sequence[Factor], trajectories: int, levels: int,
           seed: int) -> dict[str, Any]:  # fmt: skip
    """Morris elementary effects over every factor: controller → output → key → {mu_star,
    mu_star_conf, mu, sigma}, with the samples' count."""
    from SALib.analyze import morris as analyze
    from SALib.sample import morris as sample

    problem = _problem(factors)
    x = sample.sample(problem, trajectories, num_levels=levels, seed=seed)
    res = study.run("morris", _cells("morris", factors, x), study.controllers)
    out: dict[str, Any] = {"samples": len(x), "trajectories": trajectories, "levels": levels}
    for c in study.controllers:
        out[c] = {}
        for name in OUTPUTS:
            y = _column(res, c, name)
            si = analyze.analyze(problem, x, y, num_levels=levels, conf_level=0.95,
                                 num_resamples=1000, seed=_bootstrap(seed))  # fmt: skip
            out[c][name] = {f.key: {k: _finite(si[k][i]) for k in
                                    ("mu_star", "mu_star_conf", "mu", "sigma")}
                            for i, f in enumerate(factors)}  # fmt: skip
        out[c]["unstable_samples"] = float(np.mean(_column(res, c, "stable") < 1.0))
    return out


def ranking(morris_result: dict[str, Any], controller: str, output: str = "rms_e") -> list[str]:
    """The factors by Morris μ* of ``output``, largest first."""
    table = morris_result[controller][output]
    return sorted(table, key=lambda k: -(table[k]["mu_star"] or 0.0))


def sobol(study: Study, factors: Sequence[Factor], morris_result: dict[str, Any],
          n_factors: int, n_base: int, seed: int) -> dict[str, Any]:  # fmt: skip
    """Sobol first-order and total indices per controller over its ``n_factors`` top factors
    by Morris μ* (the others nominal), Saltelli's scheme with ``n_base`` base samples
    (``n_base`` (d + 2) runs of the controller and the passive case)."""
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    by_key = {f.key: f for f in factors}
    out: dict[str, Any] = {"base_samples": n_base}
    for c in study.controllers:
        top = [by_key[k] for k in ranking(morris_result, c)[:n_factors]]
        problem = _problem(top)
        x = sample.sample(problem, n_base, calc_second_order=False, seed=seed)
        res = study.run(f"sobol {c}", _cells(f"sobol-{c.replace(':', '.')}", top, x), [c])
        out[c] = {"factors": [f.key for f in top], "samples": len(x)}
        for name in OUTPUTS:
            y = _column(res, c, name)
            if np.ptp(y) == 0.0:  # a constant output: nothing to apportion
                out[c][name] = {"constant": float(y[0])}
                continue
            si = analyze.analyze(problem, y, calc_second_order=False, conf_level=0.95,
                                 num_resamples=1000, seed=_bootstrap(seed))  # fmt: skip
            out[c][name] = {f.key: {k: _finite(si[k][i]) for k in ("S1", "S1_conf", "ST",
                                                                   "ST_conf")}
                            for i, f in enumerate(top)}  # fmt: skip
    return out


def _bootstrap(seed: int) -> np.random.Generator:
    """The confidence intervals' bootstrap generator: a Generator, since SALib's Sobol
    analysis leaves a seed of 0 unseeded."""
    return np.random.default_rng(seed)


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def run_study(study: Study, trajectories: int, levels: int, n_factors: int, n_base: int,
              sample_seed: int) -> dict[str, Any]:  # fmt: skip
    """The three stages; the summary (factors, settings, results, cost)."""
    factors = plausible_box(study.config)
    if not factors:
        raise ValueError("the parameter file gives no plausible range: nothing to vary")
    result = {
        "factors": [_factor_entry(f) for f in factors],
        "tornado": tornado(study, factors),
    }
    result["morris"] = morris(study, factors, trajectories, levels, sample_seed)
    result["sobol"] = sobol(study, factors, result["morris"], min(n_factors, len(factors)),
                            n_base, sample_seed)  # fmt: skip
    return result


def _factor_entry(f: Factor) -> dict[str, Any]:
    plain = lambda v: list(v) if isinstance(v, tuple) else v  # noqa: E731
    return {"key": f.key, "low": plain(f.low), "high": plain(f.high), "why": f.why}


# --- the robustness map -------------------------------------------------------------------


def randomization_overrides(config: Config, u: Sequence[float]) -> dict[str, Any]:
    """The plant overrides of the randomisation box ``env.randomize`` at the point ``u``
    (five numbers in [0, 1]: payload, friction, bulk modulus, valve gain, sensor noise), the
    factors applied as :func:`heave_gym.randomize.apply_draw` applies them."""
    r = config.env.randomize
    names = Draw._fields
    d = Draw(*(r[n][0] + float(x) * (r[n][1] - r[n][0]) for n, x in zip(names, u, strict=True)))
    h, s = config.hydraulics, config.sensors
    scale = lambda values, f: [float(v) * f for v in values]  # noqa: E731
    noise = ("potentiometer_noise", "pressure_noise", "mru_heave_noise", "mru_heave_rate_noise",
             "mru_pitch_noise", "mru_pitch_rate_noise")  # fmt: skip
    return {
        "manipulator.m_payload": d.payload,
        **{f"hydraulics.friction.{k}": scale(h.friction[k], d.friction_scale)
           for k in ("coulomb", "static", "viscous")},
        "hydraulics.bulk_modulus": h.bulk_modulus * d.bulk_modulus_scale,
        "hydraulics.valve.nominal_flow": scale(h.valve.nominal_flow, d.valve_gain_scale),
        **{f"sensors.{k}": s[k] * d.sensor_noise_scale for k in noise},
    }  # fmt: skip


def run_robustness(study: Study, box: str, n_samples: int, sample_seed: int) -> dict[str, Any]:
    """Each controller over ``n_samples`` uniform random plants of ``box`` (plausible or
    randomization) and the nominal plant: stable fraction, ratio's median, 5th percentile
    and worst, RMS‖e‖'s median and worst, and every sample's outputs."""
    rng = np.random.default_rng(sample_seed)
    if box == "plausible":
        factors = plausible_box(study.config)
        x = rng.random((n_samples, len(factors)))
        plants = _cells("plausible", factors, x)
    elif box == "randomization":
        x = rng.random((n_samples, len(Draw._fields)))
        plants = {f"randomization/{i:05d}": randomization_overrides(study.config, row)
                  for i, row in enumerate(x)}  # fmt: skip
    else:
        raise ValueError(f"box: {box!r} is not one of plausible, randomization")
    res = study.run(f"robustness {box}", {"nominal": {}, **plants}, study.controllers)
    out: dict[str, Any] = {"box": box, "samples": n_samples, "sample_seed": sample_seed}
    for c in study.controllers:
        ratio = _column({k: res[k] for k in plants}, c, "ratio")
        rms = _column({k: res[k] for k in plants}, c, "rms_e")
        stable = _column({k: res[k] for k in plants}, c, "stable")
        out[c] = {"nominal": res["nominal"][c],
                  "stable_fraction": float(np.mean(stable == 1.0)),
                  "ratio": {"median": float(np.median(ratio)),
                            "p5": float(np.percentile(ratio, 5.0)),
                            "worst": float(ratio.min())},
                  "rms_e": {"median": float(np.median(rms)),
                            "p95": float(np.percentile(rms, 95.0)), "worst": float(rms.max())},
                  "samples": {"ratio": ratio.tolist(), "rms_e": rms.tolist(),
                              "stable": stable.tolist()}}  # fmt: skip
    out["plants"] = plants
    return out


# --- tables -------------------------------------------------------------------------------


def _fmt(value: float | None, spec: str = "{:.3f}") -> str:
    return "–" if value is None else spec.format(value)


def study_markdown(summary: dict[str, Any], top: int = 12) -> str:
    """The study's tables: the tornado's widest factors, Morris μ* and Sobol indices."""
    cs, seeds = summary["controllers"], len(summary["seeds"])
    st = summary["stability"]
    lines = [f"Sensitivity over the plausible box ({len(summary['factors'])} factors), "
             f"{summary['sea_state']} sea, {_seeds(seeds)}, {summary['duration']:g} s "
             f"episodes; the controllers keep their nominal model. Unstable: failed, or the "
             f"error's RMS over the last {st['tail_s']:g} s above {st['fraction_of_passive']:g}"
             " of the passive case's.", ""]  # fmt: skip
    for c in cs:
        tor = summary["tornado"][c]
        nom = tor["nominal"]
        lines += [f"### {c}: one factor at an end of its range", "",
                  f"Nominal plant: RMS‖e‖ {nom['rms_e']:.2f} mm, ratio {nom['ratio']:.3f}.", "",
                  "| factor | low | RMS‖e‖ low (mm) | high | RMS‖e‖ high (mm) | stable low/high |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        ends = tor["factors"]
        width = {k: max(abs(v[e]["rms_e"] - nom["rms_e"]) for e in ("low", "high"))
                 for k, v in ends.items()}  # fmt: skip
        by_key = {f["key"]: f for f in summary["factors"]}
        for k in sorted(width, key=lambda k: -width[k])[:top]:
            f, v = by_key[k], ends[k]
            lines.append(f"| {k} | {_value(f['low'])} | {v['low']['rms_e']:.2f} | "
                         f"{_value(f['high'])} | {v['high']['rms_e']:.2f} | "
                         f"{v['low']['stable']:.2f} / {v['high']['stable']:.2f} |")  # fmt: skip
        lines.append("")
    mor = summary["morris"]
    lines += [f"### Morris elementary effects ({mor['samples']} plants, {mor['trajectories']} "
              f"trajectories, {mor['levels']} levels): μ* ± 95 % CI of RMS‖e‖ (mm) and of "
              "log10 RMS‖e‖", "",
              "| factor | " + " | ".join(f"{c} RMS‖e‖ | {c} log" for c in cs) + " |",
              "|---|" + "---|---|" * len(cs)]  # fmt: skip
    order = ranking(mor, cs[0])
    for k in order[:top]:
        cells = [f"{_fmt(mor[c][name][k]['mu_star'], '{:.3g}')} ± "
                 f"{_fmt(mor[c][name][k]['mu_star_conf'], '{:.2g}')}"
                 for c in cs for name in ("rms_e", "log_rms_e")]  # fmt: skip
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    lines += ["", "Samples with an unstable seed: " + ", ".join(
        f"{c} {100 * mor[c]['unstable_samples']:.0f} %" for c in cs) + ".", ""]  # fmt: skip
    sob = summary["sobol"]
    for c in cs:
        entry = sob[c]
        lines += [f"### Sobol indices, {c} ({entry['samples']} plants, N = "
                  f"{sob['base_samples']}): S1 / ST ± 95 % CI", "",
                  "| factor | RMS‖e‖ S1 | RMS‖e‖ ST | log RMS‖e‖ S1 | log RMS‖e‖ ST | "
                  "stable S1 | stable ST |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for k in entry["factors"]:
            row = [k]
            for name in ("rms_e", "log_rms_e", "stable"):
                table = entry[name]
                if "constant" in table:
                    row += [f"constant {table['constant']:g}", "–"]
                    continue
                row += [f"{_fmt(table[k]['S1'], '{:.2f}')} ± {_fmt(table[k]['S1_conf'], '{:.2f}')}",
                        f"{_fmt(table[k]['ST'], '{:.2f}')} ± {_fmt(table[k]['ST_conf'], '{:.2f}')}"]
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _seeds(n: int) -> str:
    return f"{n} held-out seed{'' if n == 1 else 's'}"


def _value(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    return f"{v:.3g}"


def robustness_markdown(summary: dict[str, Any]) -> str:
    """The robustness map as a table: per controller, nominal and over the box."""
    cs = summary["controllers"]
    lines = [f"{summary['samples']} uniform random plants of the {summary['box']} box, "
             f"{summary['sea_state']} sea, {_seeds(len(summary['seeds']))} each, "
             f"{summary['duration']:g} s episodes; the controllers keep their nominal model.",
             "", "| controller | nominal ratio | stable plants | ratio median | ratio p5 | "
             "ratio worst | RMS‖e‖ median (mm) | RMS‖e‖ p95 (mm) |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in cs:
        r = summary[c]
        lines.append(f"| {c} | {r['nominal']['ratio']:.3f} | {100 * r['stable_fraction']:.1f} % "
                     f"| {r['ratio']['median']:.3f} | {r['ratio']['p5']:.3f} | "
                     f"{r['ratio']['worst']:.3f} | {r['rms_e']['median']:.2f} | "
                     f"{r['rms_e']['p95']:.2f} |")  # fmt: skip
    return "\n".join(lines) + "\n"
