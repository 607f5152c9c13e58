"""The fault-aware option of the paper's controller (heave_gym.supervisor): the paper's
controller bit for bit while nothing fires, each detector's delay against its analytic value,
each reaction's effect, no false alarm on healthy seeds, and the alarm metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heave_gym import load_config
from heave_gym.benchmark import digest
from heave_gym.config import ConfigError
from heave_gym.controller import CLASSICAL
from heave_gym.controllers import Controller
from heave_gym.evaluation import Episode, evaluate, split_seeds
from heave_gym.layout import Layout, field
from heave_gym.metrics import alarm_metrics
from heave_gym.supervisor import SUPERVISED

CONFIG = load_config()
SV = CONFIG.supervisor
DT = CONFIG.sim.dt_ctrl
ONSET, DURATION = 8.0, 14.0


def _run(controller: str, fault: dict | None, seeds=(0,), **kwargs):
    faults = None if fault is None else ({"onset": ONSET, **fault},)
    episodes = [Episode("moderate", s, controller=controller, faults=faults) for s in seeds]
    return evaluate(CONFIG, episodes, duration=kwargs.pop("duration", DURATION), **kwargs)


def test_it_is_the_papers_controller_bit_for_bit_while_nothing_fires() -> None:
    classical, supervised = (_run(c, None, keep_trace=True)[0] for c in ("classical",
                                                                        "supervised"))  # fmt: skip
    assert supervised.metrics["alarms"] == 0
    np.testing.assert_array_equal(supervised.trace, classical.trace)
    assert {k: supervised.metrics[k] for k in classical.metrics} == classical.metrics


def test_a_frozen_mru_is_seen_after_its_repeated_frames_and_the_pose_is_held() -> None:
    fault = {"kind": "mru_frozen", "duration": 3.0}
    sup, cla = (_run(c, fault)[0].metrics for c in ("supervised", "classical"))
    # the first repeated frame is the one after the onset; the alarm after mru_frozen of them
    assert sup["detected"] == 1.0 and sup["false_alarms"] == 0.0
    assert abs(sup["detection_delay"] - SV.mru_frozen * DT) <= 2 * DT
    # the held pose (the tool moving with the base) beats the chase of a reference that
    # stopped moving with the waves
    assert sup["fault_rms_e"] < cla["fault_rms_e"]


def test_an_mru_step_is_seen_when_the_filtered_innovation_passes_the_level() -> None:
    m = 0.02
    fault = {"kind": "mru_bias", "target": "h", "magnitude": m, "duration": 3.0}
    sup, cla, healthy = (_run("supervised", fault)[0].metrics, _run("classical", fault)[0].metrics,
                         _run("classical", None)[0].metrics)  # fmt: skip
    # ν̄_k = m (1 − (1 − β)^k) after the step (the slow observer absorbs next to nothing)
    beta = DT / SV.mru_filter
    ticks = math.log(1.0 - SV.mru_jump[0] / m) / math.log(1.0 - beta)
    assert abs(sup["detection_delay"] - ticks * DT) <= 3 * DT
    # dead reckoning on the MRU's rate: the error stays the healthy one, not the bias
    assert cla["fault_rms_e"] > 0.7 * m * 1e3
    assert sup["fault_rms_e"] < 1.5 * healthy["rms_e"]
    assert sup["recovered"] == 1.0


def test_an_open_circuit_transducer_is_seen_at_once_and_its_last_good_reading_used() -> None:
    fault = {"kind": "pressure_open", "target": "pA2", "duration": 3.0}
    stuck = {**fault, "kind": "pressure_stuck"}
    sup, cla = (_run(c, fault)[0].metrics for c in ("supervised", "classical"))
    held = _run("classical", stuck)[0].metrics  # a transducer that holds its reading
    assert sup["detected"] == 1.0 and sup["detection_delay"] <= DT
    # acting on the last good reading is a transducer stuck at the onset, not one at 0 Pa
    assert sup["fault_rms_e"] == pytest.approx(held["fault_rms_e"], rel=0.1)
    assert cla["fault_rms_e"] > 2.0 * sup["fault_rms_e"]


def test_a_stuck_spool_locks_its_joint_and_ramps_its_valve_to_zero() -> None:
    from heave_gym.batch import EnvBatch
    from heave_gym.controller import CS
    from heave_gym.supervisor import SVS

    batch = EnvBatch(CONFIG, 1, controller="supervised", classical=True)
    fault = {"kind": "spool_stuck", "target": "2", "onset": ONSET, "duration": 6.0}
    batch.reset_env(0, np.random.default_rng(0), {"wave_seed": 0, "faults": [fault]})
    zero = np.zeros((1, batch.task.size))
    locked_at = None
    for k in range(round(13.0 / CONFIG.sim.dt_agent)):
        batch.step(zero)
        s, t = batch.sim.cs[0], (k + 1) * CONFIG.sim.dt_agent
        if locked_at is None and s[SVS.LOCK_UNTIL + 1] > t:
            locked_at = t
        if locked_at is not None and t > locked_at + SV.ramp_time + CONFIG.sim.dt_agent:
            assert s[SVS.RAMP + 1] == 0.0 and s[CS.U + 1] == 0.0  # closed, the others not
            assert s[SVS.RAMP] == 1.0 and s[SVS.RAMP + 2] == 1.0
            break
    assert locked_at is not None and ONSET < locked_at < ONSET + 3.0
    assert batch.sim.cs[0, SVS.ALARMS] == 1.0


def test_no_false_alarm_on_healthy_randomised_training_seeds() -> None:
    seeds = split_seeds("train", 4)
    for preset in ("moderate", "rough"):
        episodes = [Episode(preset, s, controller="supervised") for s in seeds]
        for result in evaluate(CONFIG, episodes, duration=30.0, randomize=True):
            assert result.metrics["alarms"] == 0, (preset, result.episode.seed)


def test_alarm_metrics_count_false_alarms_and_delays() -> None:
    assert alarm_metrics([1.0, 2.0], None, None, 10.0) == {"alarms": 2.0, "false_alarms": 2.0}
    m = alarm_metrics([1.0, 5.5, 6.0], 5.0, 7.0, 10.0)
    assert m == {"alarms": 3.0, "false_alarms": 1.0, "detected": 1.0, "detection_delay": 0.5}
    missed = alarm_metrics([8.0], 5.0, math.inf, 10.0)  # after a permanent fault's window: none
    assert missed["detected"] == 1.0 and missed["detection_delay"] == 3.0
    missed = alarm_metrics([], 5.0, 7.0, 10.0)
    assert missed["detected"] == 0.0 and missed["detection_delay"] == 2.0


def test_its_own_section_counts_only_in_its_runs_digests() -> None:
    other = CONFIG.replace({"supervisor.hold_time": 3.0})
    assert digest(other, 60.0) == digest(CONFIG, 60.0)
    assert digest(other, 60.0, "supervisor") != digest(CONFIG, 60.0, "supervisor")
    assert SUPERVISED.section == "supervisor" and SUPERVISED.alarms is not None
    assert CLASSICAL.alarms is None


def test_a_state_with_part_of_the_alarm_report_is_refused() -> None:
    state = Layout("bad_alarm_state", "BAS", "a broken alarm report",
                   [*CLASSICAL.state.fields, field("ALARMS", "1", "alarms")])  # fmt: skip
    with pytest.raises(ConfigError, match="ALARM_REPORT"):
        Controller("bad_alarms", CLASSICAL.step, CLASSICAL.params, state)
