"""Faults: each kind's physical effect against an independent expectation, and their seams.

Sensor faults are checked against the reading the fault's definition implies (the true
state, the unfaulted twin's reading of the same seed, the MRU's noise the twin saw); valve
and hydraulic faults against the orifice law (the supply pressure and the valve gain the
steady piston speed implies, :func:`heave_gym.hydraulics.steady_motion`), the spool's
second-order step response, the square-root law of the oil spring's frequency, the static
holding force of a changed payload, and a plant built with the faulted parameters. With no
fault active the loop is the unfaulted one bit for bit.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import heave_gym
from heave_gym import faults
from heave_gym.config import ConfigError
from heave_gym.core import X
from heave_gym.hydraulics import HYD, steady_motion
from heave_gym.plant import Plant
from heave_gym.sensors import Y
from heave_gym.simulation import Simulation, start_episode

CFG = heave_gym.load_config()
STILL = {"waves.kind": "sinusoid", "waves.sinusoid.heave_amplitude": 0.0,
         "waves.sinusoid.pitch_amplitude": 0.0}  # fmt: skip
CLEAN = {"sensors.clean": True}
ON, OFF = 500, 1000  # the fault window in ticks: 0.5 s to 1.0 s
WINDOW = {"onset": ON * 1e-3, "duration": (OFF - ON) * 1e-3}
MRU = slice(Y.H, Y.PHID + 1)


def run(cfg=CFG, spec=(), ticks=1200, controller="classical", seed=3, **rows):
    """Per tick k: the measurement y[k], the true state x[k] at the tick's start and the
    controller state after it."""
    sim = Simulation(cfg, 1, controller=controller, **rows)
    start_episode(sim, 0, seed, episode_faults=list(spec))
    ys, xs, cs = [], [], []
    for _ in range(ticks):
        xs.append(sim.plant.x[0].copy())
        sim.run(1)
        ys.append(sim.y[0].copy())
        cs.append(sim.cs[0].copy())
    return np.array(ys), np.array(xs), np.array(cs)


def fault(kind: str, **kw) -> dict:
    return {"kind": kind, **WINDOW, **kw}


# --- the seam: nothing changes without an active fault ---------------------------------------


def test_a_fault_that_never_starts_changes_nothing_bit_for_bit() -> None:
    ref = run(ticks=300)
    late = run(spec=[fault("spool_stuck", target="1", onset=100.0),
                     fault("mru_latency", magnitude=7, onset=100.0)], ticks=300)  # fmt: skip
    for a, b in zip(ref, late, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_batch_that_has_had_faults_runs_an_episode_without_them_as_a_fresh_one() -> None:
    """The loop compiled with the fault hooks (once a batch has had faults) and the one
    without them (:attr:`heave_gym.core.LoopParams.hooks`) give the same episode."""
    sim = Simulation(CFG, 1)
    assert sim.params.hooks is None
    start_episode(sim, 0, 5, episode_faults=[fault("valve_null_bias", target="1", magnitude=0.05)])
    sim.run(OFF + 10)
    assert sim.params.hooks is True
    start_episode(sim, 0, 3)
    ys, xs = [], []
    for _ in range(300):
        xs.append(sim.plant.x[0].copy())
        sim.run(1)
        ys.append(sim.y[0].copy())
    ref = run(ticks=300)
    np.testing.assert_array_equal(np.array(ys), ref[0])
    np.testing.assert_array_equal(np.array(xs), ref[1])


# --- sensors ---------------------------------------------------------------------------------


def test_a_frozen_mru_holds_its_readings_and_the_reference_stops() -> None:
    ref_y, _, _ = run()
    y, _, cs = run(spec=[fault("mru_frozen")])
    np.testing.assert_array_equal(y[ON:OFF, MRU], np.repeat(y[ON : ON + 1, MRU], OFF - ON, 0))
    assert not np.array_equal(y[ON - 1, MRU], y[ON, MRU])
    np.testing.assert_array_equal(y[OFF:, MRU], ref_y[OFF:, MRU])  # the MRU is back
    xref = heave_gym.controller.CS.XREF
    drift = np.abs(np.diff(cs[ON + 1 : OFF, xref : xref + 2], axis=0)).max()
    moving = np.abs(np.diff(cs[ON - 400 : ON, xref : xref + 2], axis=0)).max()
    assert drift < 1e-3 * moving, "the task-space reference moves with a frozen MRU"


def test_a_dropped_mru_reads_zero() -> None:
    y, _, _ = run(spec=[fault("mru_zero")])
    assert np.all(y[ON:OFF, MRU] == 0.0) and np.all(y[ON - 5 : ON, Y.H] != 0.0)


@pytest.mark.parametrize("channel,index", [("h", 0), ("phid", 3)])
def test_an_mru_bias_and_drift_add_to_one_channel(channel: str, index: int) -> None:
    ref_y, _, _ = run()
    bias_y, _, _ = run(spec=[fault("mru_bias", target=channel, magnitude=0.01)])
    drift_y, _, _ = run(spec=[fault("mru_drift", target=channel, magnitude=0.2)])
    t = np.arange(1200) * 1e-3
    expect = np.zeros((1200, 4))
    expect[ON:OFF, index] = 0.01
    np.testing.assert_allclose(bias_y[:, MRU] - ref_y[:, MRU], expect, rtol=0, atol=1e-12)
    expect[ON:OFF, index] = 0.2 * (t[ON:OFF] - ON * 1e-3)
    np.testing.assert_allclose(drift_y[:, MRU] - ref_y[:, MRU], expect, rtol=0, atol=1e-12)


def test_an_mru_latency_delays_the_readings_by_whole_ticks() -> None:
    ref_y, _, _ = run()
    y, _, _ = run(spec=[fault("mru_latency", magnitude=23)])
    np.testing.assert_array_equal(y[ON:OFF, MRU], ref_y[ON - 23 : OFF - 23, MRU])
    np.testing.assert_array_equal(y[OFF:, MRU], ref_y[OFF:, MRU])


def test_an_mru_noise_burst_scales_the_mru_own_noise() -> None:
    """y = base + σ z without latency; the burst adds m σ z of the same draws: its excess
    over the twin is m times the twin's own noise (the clean twin's reading is the base)."""
    cfg = CFG.replace({"sensors.mru_latency": 0})
    ref_y, _, _ = run(cfg)
    base_y, _, _ = run(cfg.replace(CLEAN))
    y, _, _ = run(cfg, spec=[fault("mru_noise", magnitude=4.0)])
    noise = ref_y[ON:OFF, MRU] - base_y[ON:OFF, MRU]
    assert noise.std(0).min() > 0.0
    np.testing.assert_allclose(y[ON:OFF, MRU] - ref_y[ON:OFF, MRU], 4.0 * noise, atol=1e-12)


def test_a_stuck_encoder_holds_its_count_and_its_velocity_estimate_decays() -> None:
    y, x, _ = run(spec=[fault("encoder_stuck", target="2")])
    held = CFG.sensors.encoder_resolution[1] * math.floor(
        x[ON, X.Q + 1] / CFG.sensors.encoder_resolution[1] + 0.5)  # fmt: skip
    assert np.all(y[ON:OFF, Y.Q + 1] == held)
    a = math.exp(-2 * math.pi * CFG.sensors.velocity_cutoff[1] * CFG.sim.dt_ctrl)
    n = np.arange(1, OFF - ON)
    np.testing.assert_allclose(y[ON + 1 : OFF, Y.QD + 1], y[ON, Y.QD + 1] * a**n, rtol=1e-9,
                               atol=1e-15)  # fmt: skip


def test_an_encoder_jump_offsets_the_reading_by_whole_counts() -> None:
    y, x, _ = run(CFG.replace(CLEAN), spec=[fault("encoder_jump", target="1", magnitude=-7)])
    expect = np.zeros(1200)
    expect[ON:OFF] = -7 * CFG.sensors.encoder_resolution[0]
    np.testing.assert_allclose(y[:, Y.Q] - x[:, X.Q], expect, rtol=0, atol=1e-13)


def test_a_noisy_potentiometer_has_the_extra_standard_deviation() -> None:
    y, x, _ = run(CFG.replace(CLEAN), spec=[fault("potentiometer_noise", magnitude=1e-3)],
                  ticks=OFF + 100)  # fmt: skip
    err = y[:, Y.Q + 2] - x[:, X.Q + 2]
    assert np.all(err[:ON] == 0.0) and np.all(err[OFF:] == 0.0)
    assert abs(err[ON:OFF].std() / 1e-3 - 1.0) < 0.1  # 500 draws: the std within 3σ
    assert abs(err[ON:OFF].mean()) < 4 * 1e-3 / math.sqrt(OFF - ON)


@pytest.mark.parametrize("target,index", [("pA1", Y.PA), ("pB3", Y.PB + 2)])
def test_pressure_transducer_faults(target: str, index: int) -> None:
    cfg = CFG.replace(CLEAN)
    xi = X.PA + (index - Y.PA)  # the same chamber in the plant state
    y, x, _ = run(cfg, spec=[fault("pressure_stuck", target=target)])
    assert np.all(y[ON:OFF, index] == x[ON, xi]) and np.ptp(x[ON:OFF, xi]) > 0.0
    y, x, _ = run(cfg, spec=[fault("pressure_offset", target=target, magnitude=5e5)])
    expect = np.where((np.arange(1200) >= ON) & (np.arange(1200) < OFF), 5e5, 0.0)
    np.testing.assert_allclose(y[:, index] - x[:, xi], expect, rtol=0, atol=1e-6)
    y, x, _ = run(cfg, spec=[fault("pressure_open", target=target)])
    assert np.all(y[ON:OFF, index] == 0.0) and np.all(y[OFF:, index] == x[OFF:, xi])


# --- valves and hydraulics -------------------------------------------------------------------


def telescope(spec, ticks=600, cfg=None):
    """Passive valves on a still base, cylinder 3's spool pushed open by a null bias of 0.3
    from t = 0: the telescope extends at a steady speed."""
    cfg = cfg or CFG.replace({**STILL, **CLEAN})
    bias = {"kind": "valve_null_bias", "target": "3", "magnitude": 0.3}
    return run(cfg, spec=[bias, *spec], ticks=ticks, controller="passive")


def implied(x: np.ndarray, row: np.ndarray) -> tuple[float, float]:
    """The supply pressure and valve gain the steady motion at the last tick implies by the
    orifice law on the P→A edge, Q_A = K s √(p_S − p_A), with K, p_S from ``row``."""
    v, s, p_a = x[-1, X.QD + 2], x[-1, X.S + 2], x[-1, X.PA + 2]
    flow = v * row[HYD.AREA_A]
    p_s = p_a + (flow / (row[HYD.K_VALVE] * s)) ** 2
    k = flow / (s * math.sqrt(row[HYD.P_SUPPLY] - p_a))
    return p_s, k


def test_a_supply_drop_and_a_valve_gain_loss_follow_the_orifice_law() -> None:
    row = Plant(CFG).hyd[0, 2]
    _, x0, _ = telescope([])
    _, xs, _ = telescope([{"kind": "supply_drop", "magnitude": 0.4}])
    _, xk, _ = telescope([{"kind": "valve_gain_loss", "target": "3", "magnitude": 0.5}])
    assert x0[-1, X.QD + 2] > 0.05  # it moves: ~0.1 m/s
    p_t, p_s = row[HYD.P_TANK], row[HYD.P_SUPPLY]
    assert implied(x0, row)[0] == pytest.approx(p_s, rel=2e-3)
    assert implied(xs, row)[0] == pytest.approx(p_t + 0.6 * (p_s - p_t), rel=2e-3)
    assert implied(xk, row)[1] == pytest.approx(0.5 * row[HYD.K_VALVE], rel=2e-3)
    for x, k, ps in ((x0, 1.0, p_s), (xk, 0.5, p_s), (xs, 1.0, p_t + 0.6 * (p_s - p_t))):
        r = row.copy()
        r[HYD.K_VALVE] *= k
        r[HYD.P_SUPPLY] = ps
        force = x[-1, X.PA + 2] * r[HYD.AREA_A] - x[-1, X.PB + 2] * r[HYD.AREA_B]
        assert x[-1, X.QD + 2] == pytest.approx(steady_motion(0.3, force, r)[0], rel=3e-3)


def test_a_stuck_spool_moves_no_oil_and_holds_its_opening() -> None:
    _, x, _ = telescope([{"kind": "spool_stuck", "target": "3"}], ticks=300)
    assert np.all(x[:, X.S + 2] == 0.0)
    assert np.ptp(x[:, X.Q + 2]) < 1e-4  # the closed valve: only the seal's leakage, ~0.1 mm/s
    # open at 0.3 by the bias, stuck from 0.2 s to 0.4 s though the bias ends at 0.3 s
    spec = [{"kind": "valve_null_bias", "target": "3", "magnitude": 0.3, "duration": 0.3},
            fault("spool_stuck", target="3", onset=0.2, duration=0.2)]  # fmt: skip
    _, x, _ = run(CFG.replace({**STILL, **CLEAN}), spec=spec, ticks=500, controller="passive")
    k0 = 200
    assert np.all(x[k0 + 1 : 400, X.S + 2] == x[k0, X.S + 2]) and x[k0, X.S + 2] > 0.25
    assert np.all(x[k0 + 1 : 400, X.SD + 2] == 0.0)
    assert abs(x[-1, X.S + 2]) < 0.05  # free again: back to the closed command


def test_a_slow_spool_follows_a_second_order_step_with_the_lower_frequency() -> None:
    _, x, _ = telescope([{"kind": "spool_slow", "target": "3", "magnitude": 0.25}], ticks=100)
    w = 0.25 * 2 * math.pi * CFG.hydraulics.valve.bandwidth[2]
    z = CFG.hydraulics.valve.damping[2]
    wd, t = w * math.sqrt(1 - z * z), np.arange(100) * 1e-3
    step = 0.3 * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                            * np.sin(wd * t)))  # fmt: skip
    np.testing.assert_allclose(x[:, X.S + 2], step, rtol=0, atol=1e-5)


def test_air_in_the_oil_lowers_the_hydraulic_frequency_as_the_root_of_the_bulk_modulus() -> None:
    """Closed valves, no friction or leakage: the manipulator on its oil springs, rung by a
    payload picked up at 0.1 s. Every stiffness scales with β, the masses stay: every mode's
    frequency scales with √β."""
    cfg = CFG.replace({**STILL, **CLEAN, "hydraulics.friction.coulomb": [0.0] * 3,
                       "hydraulics.friction.viscous": [0.0] * 3,
                       "hydraulics.cylinder.leakage_coefficient": [0.0] * 3})  # fmt: skip
    ring = {"kind": "payload", "magnitude": 5.0, "onset": 0.1}
    peaks = []
    for m in (0.0, 0.75):
        spec = [ring] + ([{"kind": "air_in_oil", "magnitude": m}] if m else [])
        _, x, _ = run(cfg, spec=spec, ticks=4100, controller="passive")
        p = x[100:, X.PA] - x[100:, X.PA].mean()
        spectrum = np.abs(np.fft.rfft(p * np.hanning(p.size), 16 * p.size))
        f = np.fft.rfftfreq(16 * p.size, 1e-3)
        peaks.append(f[np.argmax(spectrum)])
    assert peaks[0] > 3.0
    assert peaks[1] / peaks[0] == pytest.approx(math.sqrt(0.25), rel=0.03)


@pytest.mark.parametrize("spec,change", [
    ({"kind": "valve_gain_loss", "target": "1", "magnitude": 0.3},
     lambda h: h[0].__setitem__(HYD.K_VALVE, 0.7 * h[0, HYD.K_VALVE])),
    ({"kind": "air_in_oil", "target": "2", "magnitude": 0.5},
     lambda h: h[1].__setitem__(HYD.BETA, 0.5 * h[1, HYD.BETA])),
    ({"kind": "leakage", "target": "1", "magnitude": 1e-11},
     lambda h: h[0].__setitem__(HYD.LEAK, h[0, HYD.LEAK] + 1e-11)),
    ({"kind": "friction", "magnitude": 1.4},
     lambda h: h[:, [HYD.F_COULOMB, HYD.F_STRIBECK, HYD.VISCOUS]].__imul__(1.4)),
])  # fmt: skip
def test_a_permanent_plant_fault_is_the_plant_with_those_parameters(spec, change) -> None:
    hyd = Plant(CFG).hyd.copy()
    if spec["kind"] == "friction":
        hyd[0][:, [HYD.F_COULOMB, HYD.F_STRIBECK, HYD.VISCOUS]] *= 1.4
    else:
        change(hyd[0])
    ref = run(ticks=400, plant_hyd=hyd)
    got = run(spec=[spec], ticks=400)
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_picked_up_payload_is_held_with_its_static_force() -> None:
    """The paper's controller holds the pose on a still base; after a 10 kg pick-up at 0.5 s
    the piston forces settle, within each seal's Coulomb friction, to the static forces that
    hold the heavier load at the pose reached (and before it, to those of the nominal one)."""
    cfg = CFG.replace(STILL)
    _, x, _ = run(cfg, spec=[{"kind": "payload", "magnitude": 10.0, "onset": 0.5}], ticks=4000)
    row = Plant(cfg).hyd[0]

    def force(state: np.ndarray) -> np.ndarray:
        p_a, p_b = state[X.PA : X.PA + 3], state[X.PB : X.PB + 3]
        return p_a * row[:, HYD.AREA_A] - p_b * row[:, HYD.AREA_B]

    heavy = Plant(cfg.replace({"manipulator.m_payload": cfg.manipulator.m_payload + 10.0}))
    held = force(heavy.rest_state(x[-1, X.Q : X.Q + 3]))
    before = force(Plant(cfg).rest_state(x[ON - 1, X.Q : X.Q + 3]))
    friction = np.asarray(cfg.hydraulics.friction.coulomb)
    assert np.abs(held - before)[1] > 5 * friction[1]  # the pick-up matters
    assert np.all(np.abs(force(x[-1]) - held) <= friction)
    assert np.all(np.abs(force(x[ON - 1]) - before) <= friction)


def test_a_released_payload_heavier_than_the_payload_is_refused() -> None:
    sim = Simulation(CFG, 1)
    with pytest.raises(ConfigError, match=r"faults\[0\]\.magnitude: releases 99"):
        start_episode(sim, 0, 0, episode_faults=[{"kind": "payload", "magnitude": -99.0}])


# --- configuration, options, random schedules, info ------------------------------------------


def test_the_parameter_file_schedule_and_reset_options() -> None:
    spec = {"kind": "mru_zero", "onset": 0.02, "duration": 0.04}
    env = gym.make("HeaveComp-v0", config={"faults.schedule": [spec]})
    _, info = env.reset(seed=0)
    assert info["faults"] == [faults.parse(spec).as_dict()]
    seen = [env.step(np.zeros(3))[4]["faults"] for _ in range(5)]  # steps end at 20, 40, ... ms
    assert [len(s) for s in seen] == [0, 1, 1, 0, 0]  # the last ticks: 19, 39, 59, ... ms
    _, info = env.reset(options={"faults": []})  # replaces the file's schedule
    assert "faults" not in info and "faults" not in env.step(np.zeros(3))[4]


def test_random_schedules_are_seeded_documented_and_leave_the_rest_alone() -> None:
    cfg = {"faults.random.count": 3, "faults.random.kinds": "mru_bias,spool_slow,payload"}
    env = gym.make("HeaveComp-v0", config=cfg)
    plain = gym.make("HeaveComp-v0")
    a = env.reset(options={"wave_seed": 11})[1]["faults"]
    b = env.reset(options={"wave_seed": 11})[1]["faults"]
    c = env.reset(options={"wave_seed": 12})[1]["faults"]
    assert a == b != c and len(a) == 3
    r = heave_gym.load_config(overrides=cfg).faults.random
    for f in a + c:
        assert f["kind"] in ("mru_bias", "spool_slow", "payload")
        assert r.onset[0] <= f["onset"] <= r.onset[1]
        assert r.duration[0] <= f["duration"] <= r.duration[1]
        if f["kind"] == "mru_bias":
            assert abs(f["magnitude"]) <= r.magnitude.mru_bias[("h", "hd", "phi", "phid")
                                                              .index(f["target"])]  # fmt: skip
        else:
            low, high = r.magnitude[f["kind"]]
            assert low <= f["magnitude"] <= high
    # the faults have their own stream: the waves, noise and first steps before any onset agree
    o1 = env.reset(options={"wave_seed": 11})[0]
    o2 = plain.reset(options={"wave_seed": 11})[0]
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(env.step(np.zeros(3))[0], plain.step(np.zeros(3))[0])


@pytest.mark.parametrize("spec,message", [
    ({"kind": "spool_jammed"}, r"options\['faults'\]\[0\]\.kind: 'spool_jammed' is not one of"),
    ({"kind": "spool_stuck", "target": "4"}, r"\[0\]\.target: '4' is not one of 1, 2, 3"),
    ({"kind": "mru_bias", "target": "h"}, r"\[0\]\.magnitude: kind mru_bias needs one"),
    ({"kind": "mru_zero", "magnitude": 1.0}, r"\[0\]\.magnitude: kind mru_zero takes none"),
    ({"kind": "mru_zero", "duration": 0.0}, r"\[0\]\.duration: expected > 0 s"),
    ({"kind": "mru_zero", "onset": "soon"}, r"\[0\]\.onset: expected a number"),
    ({"kind": "mru_latency", "magnitude": 2.5}, r"\[0\]\.magnitude: kind mru_latency takes a"),
    ({"kind": "valve_gain_loss", "target": 1, "magnitude": 1.5}, r"\[0\]\.magnitude: 1.5 out of"),
    ({"kind": "leakage", "target": 2, "magnitude": 1e-6}, r"\[0\]\.magnitude: 1e-06 out of "
     r"\[0\.0, 1e-10\] for kind leakage"),
    ({"kind": "mru_zero", "when": 3}, r"\[0\]: unknown fields 'when'"),
])  # fmt: skip
def test_a_bad_fault_names_its_field_and_changes_nothing(spec, message) -> None:
    env = gym.make("HeaveComp-v0")
    obs, _ = env.reset(seed=5)
    with pytest.raises(ConfigError, match=message):
        env.reset(options={"faults": [spec]})
    np.testing.assert_array_equal(env.unwrapped.batch.obs[0], obs)


def test_a_bad_schedule_in_the_parameter_file_names_its_key() -> None:
    with pytest.raises(ConfigError, match=r"faults\.schedule\[0\]\.target"):  # at make
        gym.make("HeaveComp-v0", config={"faults.schedule": [{"kind": "mru_bias"}]})
    with pytest.raises(ConfigError, match=r"faults\.schedule\[0\]: expected a mapping"):
        heave_gym.load_config(overrides={"faults.schedule": ["mru_zero"]})


def test_the_vector_env_reports_each_environment_s_active_faults() -> None:
    from heave_gym.vector import HeaveCompVectorEnv

    venv = HeaveCompVectorEnv(2)
    venv.reset(seed=1, options={"faults": [{"kind": "mru_zero", "duration": 0.03}]})
    steps = [venv.step(np.zeros((2, 3), np.float32))[4]["faults"] for _ in range(2)]
    assert [len(s) for s in steps[0]] == [1, 1] and [len(s) for s in steps[1]] == [0, 0]


def test_the_kinds_table_is_the_module_s_documentation() -> None:
    doc = faults.__doc__
    for name in faults.KINDS:
        assert f"``{name}``" in doc, name
