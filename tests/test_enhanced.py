"""The stronger classical baseline (``heave_gym.enhanced``): the paper's controller plus
prediction of the base motion and dynamic pressure feedback.

With its additions switched off it is the paper's controller bit for bit (an identity); its
prediction undoes the MRU's latency on a sinusoid (against the true base motion); and its
pressure feedback damps the hydraulic modes enough that its raised gain settles where,
without the feedback, the same gain oscillates.
"""

from __future__ import annotations

import numpy as np

import heave_gym
from heave_gym import core
from heave_gym.enhanced import ENHANCED, EP, ES
from heave_gym.sensors import Y
from heave_gym.simulation import Simulation, episode_rngs
from heave_gym.waves import make_base_motion

CFG = heave_gym.load_config()
STILL = {"waves.kind": "sinusoid", "waves.sinusoid.heave_amplitude": 0.0,
         "waves.sinusoid.pitch_amplitude": 0.0}  # fmt: skip


def _log(config: heave_gym.Config, controller: str, cp: np.ndarray | None, n: int) -> np.ndarray:
    sim = Simulation(config, 1, controller=controller, cp=None if cp is None else cp[None])
    waves, sensors, _ = episode_rngs(3)
    sim.reset(0, make_base_motion(config, waves, "moderate"), sensors)
    return np.concatenate([sim.run() for _ in range(n)], axis=1)[0]


def test_without_its_additions_it_is_the_paper_controller_bit_for_bit() -> None:
    row = ENHANCED.pack(CFG)
    row[EP.KP], row[EP.KD] = CFG.controller.kp, CFG.controller.kd
    row[EP.HORIZON] = 0.0
    row[EP.DPF : EP.DPF + 3] = 0.0
    enhanced = _log(CFG, "enhanced", row, 150)
    classical = _log(CFG, "classical", None, 150)
    assert enhanced.tobytes() == classical.tobytes()
    assert _log(CFG, "enhanced", None, 150).tobytes() != classical.tobytes()  # it does differ


def test_the_prediction_undoes_the_mru_latency_on_a_sinusoid() -> None:
    """On a 0.5 Hz, 50 mm heave with the MRU 5 ticks late (its noise off, so that the latency
    is what the measured heave is wrong by), the predicted heave lies within a tenth of the
    delayed one's error of the true heave at the prediction's time."""
    quiet = {f"sensors.{k}": 0.0 for k in ("mru_heave_noise", "mru_heave_rate_noise",
                                            "mru_pitch_noise", "mru_pitch_rate_noise")}  # fmt: skip
    config = heave_gym.load_config(overrides={"waves.kind": "sinusoid", **quiet,
                                              "waves.sinusoid.pitch_amplitude": 0.0})  # fmt: skip
    sim = Simulation(config, 1, controller="enhanced")
    waves, sensors, _ = episode_rngs(0)
    motion = make_base_motion(config, waves)
    sim.reset(0, motion, sensors)
    dt, lead = config.sim.dt_ctrl, config.enhanced.lead
    pred, late, true = [], [], []
    for k in range(10_000):  # 10 s, one tick a call: from 6 s, past the 5 s ramp-in
        sim.run(1)
        t = (k + 1) * dt
        if t < 6.0:
            continue
        start = t - dt  # the tick just run sampled the sensors at its start
        pred.append(sim.cs[0, ES.PRED])
        late.append(sim.y[0, Y.H])  # the MRU's heave, as measured
        true.append(motion(start + lead)[0])
    pred, late, true = map(np.asarray, (pred, late, true))
    delayed = np.sqrt(np.mean((late - true) ** 2))
    assert delayed > 5e-4  # the latency is there: ω A L / √2 ≈ 0.56 mm
    assert np.sqrt(np.mean((pred - true) ** 2)) < 0.1 * delayed


def test_pressure_feedback_lets_the_raised_gain_settle() -> None:
    """A 2 cm step of the target on a still base, the tuned K_p: with the pressure feedback
    the tool point is within 1 mm (sensor noise at that gain) after 3 s; without it the same
    gain oscillates, ten times wider."""
    config = heave_gym.load_config(overrides=STILL)
    tails = {}
    for feedback in (True, False):
        row = ENHANCED.pack(config)
        if not feedback:
            row[EP.DPF : EP.DPF + 3] = 0.0
        sim = Simulation(config, 1, controller="enhanced", cp=row[None])
        waves, sensors, _ = episode_rngs(0)
        sim.reset(0, make_base_motion(config, waves), sensors)
        sim.cs[0, ES.TARGET + 1] += 0.02
        sim.target[0, 1] += 0.02
        log = np.concatenate([sim.run() for _ in range(200)], axis=1)[0]
        err = np.hypot(log[:, core.LOG.E], log[:, core.LOG.E + 1])
        tails[feedback] = err[3000:].max()
    assert tails[True] < 1e-3, f"{1e3 * tails[True]:.3f} mm with the feedback"
    assert tails[False] > 10 * tails[True], f"{1e3 * tails[False]:.3f} mm without"


def test_default_gains_are_the_tuning_result() -> None:
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "baselines/results/tuning_enhanced/tuning.json"
    result = json.loads(path.read_text())
    for key, value in result["overrides"].items():
        np.testing.assert_allclose(CFG[key], value, rtol=1e-12, err_msg=key)
