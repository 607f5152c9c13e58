"""The plausible box (every assumed plant leaf's range), plants drawn from it, the sensitivity
study and the robustness map."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from heave_gym import benchmark
from heave_gym.batch import EnvBatch
from heave_gym.cli.options import assignment
from heave_gym.config import ConfigError, default_config_path, load_config
from heave_gym.evaluation import Episode, evaluate
from heave_gym.randomize import box_overrides, plant_rows, plausible_box, randomize_mode
from heave_gym.results import Run
from heave_gym.sensitivity import UNSTABLE, outputs, randomization_overrides

PHYSICAL = ("manipulator", "hydraulics", "sensors", "platform")
HEAVE_GYM = str(Path(sys.executable).parent / "heave-gym")  # the console script users type


def _leaves(node: dict, path: str = "") -> dict[str, dict]:
    """The raw YAML file's leaves by dotted path (read independently of heave_gym.config)."""
    out = {}
    for key, child in node.items():
        sub = f"{path}.{key}" if path else key
        if isinstance(child, dict) and "value" in child:
            out[sub] = child
        elif isinstance(child, dict):
            out |= _leaves(child, sub)
    return out


RAW = _leaves(yaml.safe_load(default_config_path().read_text(encoding="utf-8")))


def test_every_assumed_physical_leaf_has_a_range_or_a_reason() -> None:
    assumed = {k: v for k, v in RAW.items()
               if k.partition(".")[0] in PHYSICAL and str(v["source"]).startswith("assumed")}
    assert len(assumed) > 50
    for key, leaf in assumed.items():
        spec = leaf.get("plausible")
        assert isinstance(spec, dict), f"{key}: no plausible entry"
        why = spec.get("fixed", spec.get("why"))
        assert isinstance(why, str) and len(why) > 10, f"{key}: no reason"
    ranged = [k for k, v in assumed.items() if "fixed" not in v["plausible"]]
    for must in ("hydraulics.bulk_modulus", "hydraulics.cylinder.dead_volume_a",
                 "hydraulics.friction.coulomb", "hydraulics.friction.viscous",
                 "hydraulics.cylinder.leakage_coefficient", "hydraulics.valve.nominal_flow",
                 "hydraulics.valve.bandwidth", "hydraulics.valve.damping",
                 "hydraulics.supply_pressure", "manipulator.m_inner", "manipulator.m_payload",
                 "sensors.pressure_noise", "sensors.mru_heave_noise", "sensors.mru_latency"):
        assert must in ranged, must
    bulk = RAW["hydraulics.bulk_modulus"]["plausible"]["range"]
    assert bulk[0] <= 4.0e8 and bulk[1] >= 1.5e9  # a few hundred MPa to ~1.6 GPa
    for key in ("hydraulics.friction.coulomb", "hydraulics.friction.viscous"):
        assert RAW[key]["plausible"]["scale"][0] == 0.0  # down to none


def test_each_range_contains_its_default_within_the_leafs_bounds() -> None:
    for key, leaf in RAW.items():
        spec = leaf.get("plausible", {})
        value = leaf["value"]
        if "range" in spec:
            low, high = spec["range"]
            assert low <= value <= high, key
            ends = [low, high]
        elif "scale" in spec:
            low, high = spec["scale"]
            assert 0.0 <= low <= 1.0 <= high, key
            ends = [v * f for v in value for f in (low, high)] if isinstance(value, list) \
                else [value * low, value * high]
        else:
            continue
        for end in ends:
            assert end >= leaf.get("min", -math.inf) and end <= leaf.get("max", math.inf), key
            assert end > leaf.get("gt", -math.inf) and end < leaf.get("lt", math.inf), key


def test_each_factor_alone_at_either_end_makes_a_plant() -> None:
    """The ends are consistent with the other parameters' checks (e.g. the tank pressure
    above the anti-cavitation floor), and map to the ranges' ends."""
    config = load_config()
    box = plausible_box(config)
    assert len(box) >= 20
    for f in box:
        for u, end in ((0.0, f.low), (1.0, f.high)):
            value = f.at(u)
            assert np.allclose(end, value, rtol=1e-12, atol=0.0)
            mech, hyd, sp = plant_rows(config, {f.key: value})
            assert np.all(np.isfinite(mech)) and np.all(np.isfinite(hyd))
            assert np.all(np.isfinite(sp))


def test_the_randomisation_box_lies_inside_the_plausible_box() -> None:
    config = load_config()
    ranges = {f.key: f for f in plausible_box(config)}
    for corner in ([0.0] * 5, [1.0] * 5):
        for key, value in randomization_overrides(config, corner).items():
            if key not in ranges:
                assert key == "hydraulics.friction.static"  # fixed: Stribeck is off
                continue
            f = ranges[key]
            lo, hi, v = (np.atleast_1d(x) for x in (f.low, f.high, value))
            assert np.all(lo <= v * (1 + 1e-12)) and np.all(v <= hi * (1 + 1e-12)), key


@pytest.mark.parametrize(
    ("plausible", "needle"),
    [
        ({"range": [9.0e8, 1.0e9], "why": "x"}, "does not contain the value"),
        ({"range": [9.0e8, 1.0e9]}, "got keys ['range']"),
        ({"range": [-1.0, 1.0e9], "why": "x"}, "out of range"),
        ({"range": [1.0e9, 3.0e8], "why": "x"}, "low <= high"),
        ({"scale": [1.5, 2.0], "why": "x"}, "does not contain the value"),
        ({"range": [3.0e8, 1.6e9], "why": ""}, "non-empty string"),
        ({"range": [3.0e8, 1.6e9], "why": "x", "extra": 1}, "got keys"),
        ({"fixed": "x", "range": [1, 2]}, "got keys"),
        ({"range": ["a", 2], "why": "x"}, "expected [low, high]"),
    ],
)
def test_a_bad_range_names_the_leaf(tmp_path: Path, plausible: dict, needle: str) -> None:
    spec = {"value": 8.0e8, "plausible": plausible}
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({"hydraulics": {"bulk_modulus": spec}}))
    with pytest.raises(ConfigError, match=r"hydraulics\.bulk_modulus\.plausible") as info:
        load_config(f)
    assert needle in str(info.value)


def test_a_user_file_narrows_a_range_and_a_range_outside_the_plant_is_refused(tmp_path) -> None:
    f = tmp_path / "measured.yaml"
    f.write_text("hydraulics:\n  bulk_modulus: {value: 1.1e+9, plausible: "
                 "{range: [1.0e+9, 1.2e+9], why: measured}}\n")
    mine = load_config(f)
    assert dict(mine.plausible("hydraulics.bulk_modulus")) == {"range": [1.0e9, 1.2e9],
                                                               "why": "measured"}
    bulk = {x.key: x for x in plausible_box(mine)}["hydraulics.bulk_modulus"]
    assert (bulk.low, bulk.high) == (1.0e9, 1.2e9)
    assert load_config().plausible("hydraulics.bulk_modulus")["range"][0] == 3.0e8  # untouched
    g = tmp_path / "waves.yaml"
    g.write_text("waves:\n  ramp_time: {value: 5.0, plausible: {range: [4.0, 6.0], why: x}}\n")
    with pytest.raises(ConfigError, match=r"waves\.ramp_time\.plausible: a range is for the plant"):
        load_config(g)


def test_numbers_take_what_float_takes() -> None:
    """YAML 1.1 reads 4.0e8 and 1e-4 as strings: a number leaf takes them as float() does."""
    key, value = assignment("hydraulics.bulk_modulus=4.0e8")
    assert value == "4.0e8"  # what YAML gives
    assert load_config(overrides={key: value}).hydraulics.bulk_modulus == 4.0e8
    assert load_config(overrides={"sim.dt_phys": "1e-4"}).sim.dt_phys == 1.0e-4
    assert load_config(overrides={"sensors.mru_latency": "7"}).sensors.mru_latency == 7
    for bad, needle in (("nan", "must be finite"), ("fast", "expected a number"),
                        ("7.5", "expected an integer")):
        key = "sensors.mru_latency" if bad == "7.5" else "sim.dt_phys"
        with pytest.raises(ConfigError, match=needle):
            load_config(overrides={key: bad})


def test_a_plausible_draw_is_the_episodes_own_and_the_controller_keeps_its_model() -> None:
    config = load_config()
    box = plausible_box(config)
    batch = EnvBatch(config, 2, randomize="plausible")
    rng = np.random.default_rng(0)
    _, info = batch.reset_env(0, rng, {"wave_seed": 7})
    _, again = batch.reset_env(1, rng, {"wave_seed": 7})
    drawn = info["randomization"]
    assert drawn == again["randomization"]  # the episode's seed alone decides it
    assert list(drawn) == [f.key for f in box]
    for f in box:
        lo, hi, v = (np.atleast_1d(x) for x in (f.low, f.high, drawn[f.key]))
        assert np.all(lo <= v) and np.all(v <= hi)
    mech, hyd, sp = plant_rows(config, drawn)
    assert np.array_equal(batch.sim.plant.mech[0], mech) and np.array_equal(batch.sim.sp[0], sp)
    assert np.array_equal(batch.sim.plant.hyd[0], hyd)
    nominal = EnvBatch(config, 1)
    assert np.array_equal(batch.sim.cp[0], nominal.sim.cp[0])  # the controller's model
    _, other = batch.reset_env(0, rng, {"wave_seed": 8})
    assert other["randomization"] != drawn
    with pytest.raises(ValueError, match="randomize: expected True, False or 'plausible'"):
        randomize_mode("sometimes")


def test_the_env_on_a_drawn_plant_is_an_evaluation_on_that_plant() -> None:
    """Two paths to one plant give the same episode bit for bit: the env drawing it at reset
    (its MRU latency may exceed the rows it was built with) and an evaluation given the
    draw as the episode's plant overrides."""
    config = load_config()
    env = EnvBatch(config, 1, randomize="plausible")
    seed = next(s for s in range(100) if box_overrides(
        plausible_box(config), _u(config, s))["sensors.mru_latency"] > 6)
    _, info = env.reset_env(0, np.random.default_rng(0), {"wave_seed": seed})
    errors = []
    for _ in range(300):
        env.step(np.zeros((1, env.task.size)))
        errors.append(env.out.tool_error[0].copy())
    res = evaluate(config, [Episode("moderate", seed, plant=info["randomization"])],
                   duration=6.0, keep_trace=True)[0]
    assert np.array_equal(res.trace[:, 1:3], np.array(errors))


def _u(config, seed: int) -> np.ndarray:
    from heave_gym.simulation import episode_rngs

    return episode_rngs(seed)[2].random(len(plausible_box(config)))


def test_stability_is_the_tail_against_the_passive_and_a_failure_counts_as_no_compensation(
) -> None:  # fmt: skip
    def rec(rms: float, tail: float) -> dict:
        return {"metrics": {"rms_e": rms, "rms_e_tail": tail}}

    records = {Run("c", "moderate", "passive", s).key: rec(30.0, 40.0) for s in range(3)}
    records[Run("c", "moderate", "x", 0).key] = rec(1.0, 1.0)
    records[Run("c", "moderate", "x", 1).key] = rec(12.0, UNSTABLE * 40.0 + 1e-9)  # ends high
    records[Run("c", "moderate", "x", 2).key] = rec(math.nan, math.nan)  # failed
    out = outputs(records, "c", "moderate", "x", range(3))
    assert out["stable"] == pytest.approx(1 / 3)
    assert out["rms_e"] == pytest.approx((1.0 + 12.0 + 30.0) / 3)
    assert out["ratio"] == pytest.approx(((1 - 1 / 30) + (1 - 12 / 30) + 0.0) / 3)


def test_a_failed_run_is_recorded_and_read_back_as_nan(tmp_path: Path) -> None:
    run = Run("c", "moderate", "classical", 0)
    metrics = {"rms_e": math.nan, "min_margin": 0.4}
    record = {"run": run.__dict__, "metrics": benchmark._json_metrics(metrics), "digest": "d",
              "failure": "diverged"}
    path = tmp_path / "runs" / f"{run.key}.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(record, allow_nan=False))
    back = benchmark._load(tmp_path, run, "d", frozenset(metrics))
    assert math.isnan(back["metrics"]["rms_e"]) and back["metrics"]["min_margin"] == 0.4


def test_runs_on_drawn_plants_batch_across_cells_and_resume(tmp_path: Path) -> None:
    """Cells that differ only in their plant share work units; their runs are the runs of
    each plant alone, and a second sweep finds them all."""
    config = load_config()
    box = plausible_box(config)
    rng = np.random.default_rng(1)
    plants = {f"p{i}": box_overrides(box, rng.random(len(box))) for i in range(3)}
    runs = [Run(c, "moderate", k, 0) for k in ("classical", "passive") for c in plants]
    together = benchmark.run_sweep(None, {c: {} for c in plants}, runs, 6.0, tmp_path / "a",
                                   plants=plants, chunk=8, tail=1.0)  # fmt: skip
    for c in ("p0", "p2"):
        alone = benchmark.run_sweep(None, {c: {}}, [r for r in runs if r.cell == c], 6.0,
                                    tmp_path / c, plants={c: plants[c]}, chunk=1, tail=1.0)
        for key, record in alone.items():
            assert record["metrics"] == together[key]["metrics"]
            assert record["digest"] == together[key]["digest"]
    calls = []
    again = benchmark.run_sweep(None, {c: {} for c in plants}, runs, 6.0, tmp_path / "a",
                                plants=plants, tail=1.0,
                                progress=lambda d, t: calls.append((d, t)))  # fmt: skip
    assert calls == [(len(runs), len(runs))] and again.keys() == together.keys()
    nominal = benchmark.run_sweep(None, {"p0": {}}, runs[:1], 6.0, tmp_path / "n")
    assert nominal[runs[0].key]["digest"] != together[runs[0].key]["digest"]


@pytest.mark.slow(seconds=25)
def test_the_sensitivity_command_runs_a_small_study_and_resumes(tmp_path: Path) -> None:
    """As a user types it (progress bars on), at a tiny resolution; the second time every
    run is found on disk and the files come back byte for byte."""
    out = tmp_path / "study"
    argv = [HEAVE_GYM, "sensitivity", "--trajectories", "1",
            "--sobol-factors", "2", "--sobol-samples", "2", "--seeds", "1", "--duration", "8",
            "--out", str(out)]  # fmt: skip
    first = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "tornado" in first.stderr and "morris" in first.stderr  # the bars
    summary = json.loads((out / "summary.json").read_text())
    assert {"tornado", "morris", "sobol", "factors"} <= set(summary)
    assert len(summary["factors"]) == len(plausible_box(load_config()))
    for c in ("classical", "enhanced"):
        assert len(summary["sobol"][c]["factors"]) == 2
        assert summary["sobol"][c]["factors"][0] == max(
            summary["morris"][c]["rms_e"],
            key=lambda k: summary["morris"][c]["rms_e"][k]["mu_star"])
    for name in ("tornado", "morris", "morris_log", "sobol", "sobol_log"):
        assert (out / "plots" / f"{name}.png").stat().st_size > 1000
    before = {p: p.read_bytes() for p in (out / "summary.json", out / "summary.md")}
    second = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert "tornado 0 episodes" in second.stdout and "morris 0 episodes" in second.stdout
    assert all(p.read_bytes() == b for p, b in before.items())
    bad = subprocess.run([*argv[:2], "--sobol-samples", "3"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--sobol-samples: 3 is not a power of two" in bad.stderr


def test_the_robustness_command_maps_both_boxes(tmp_path: Path) -> None:
    for box in ("plausible", "randomization"):
        out = tmp_path / box
        done = subprocess.run(
            [HEAVE_GYM, "robustness", "--box", box, "--samples", "3",
             "--seeds", "1", "--duration", "8", "--controllers", "classical", "--out", str(out)],
            capture_output=True, text=True, timeout=600)  # fmt: skip
        assert done.returncode == 0, done.stderr
        summary = json.loads((out / "summary.json").read_text())
        entry = summary["classical"]
        ratios = entry["samples"]["ratio"]
        assert len(ratios) == 3 and entry["ratio"]["worst"] == min(ratios)
        assert entry["ratio"]["median"] == float(np.median(ratios))
        assert 0.0 <= entry["stable_fraction"] <= 1.0
        assert (out / "robustness.png").stat().st_size > 1000


def test_the_docs_count_the_ranged_leaves() -> None:
    page = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"
    count = re.search(r"(\d+) leaves\s+carry a range", page.read_text(encoding="utf-8"))
    assert count and int(count.group(1)) == len(plausible_box(load_config()))


def test_the_randomisation_box_as_overrides_is_the_box_the_envs_draw() -> None:
    """The robustness map's randomisation box (plant overrides) and the envs' (factors on the
    packed rows, :func:`heave_gym.randomize.apply_draw`) give the same plant rows."""
    from heave_gym.randomize import Draw, apply_draw

    config = load_config()
    r = config.env.randomize
    nominal = plant_rows(config, {})
    for u in ([0.0] * 5, [1.0] * 5, [0.3, 0.9, 0.1, 0.6, 0.5]):
        d = Draw(*(r[n][0] + x * (r[n][1] - r[n][0]) for n, x in zip(Draw._fields, u,
                                                                       strict=True)))
        drawn = apply_draw(d, *nominal)
        for a, b in zip(plant_rows(config, randomization_overrides(config, u)), drawn,
                        strict=True):  # fmt: skip
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)
