"""The classical tool-point controller (paper section 2.3; docs/design.md, the controller).

Identities of the pseudo-inverse and the null space, the global-fixation reference against
finite differences, the feed-forward against the plant's steady speed, and closed-loop
behaviour on the full plant with the default sensors.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import heave_gym
from heave_gym import controller as ctl
from heave_gym import core
from heave_gym.evaluation import Episode, evaluate, split_seeds
from heave_gym.metrics import compensation_ratio
from heave_gym.simulation import Simulation, episode_rngs
from heave_gym.waves import make_base_motion

ROOT = Path(__file__).resolve().parents[1]
CFG = heave_gym.load_config()
MAN = heave_gym.Manipulator(CFG)
Q_MIN, Q_MAX = np.array(CFG.manipulator.q_min), np.array(CFG.manipulator.q_max)
FIXED_BASE = {"waves.kind": "sinusoid", "waves.sinusoid.heave_amplitude": 0.0,
              "waves.sinusoid.pitch_amplitude": 0.0}  # fmt: skip


def random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return Q_MIN + rng.random((n, 3)) * (Q_MAX - Q_MIN)


def rot(phi: float) -> np.ndarray:
    """A(φ) of (31): global vectors to {b}."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s], [-s, c]])


# --- 1. global fixation reference (29)-(33) ----------------------------------------------------


def test_reference_is_the_fixed_global_point_seen_from_the_base() -> None:
    """x_ref = A(φ)(X_T − x_A) with matrices, and mapping it back gives X_T."""
    e = CFG.manipulator.e
    rng = np.random.default_rng(1)
    for _ in range(20):
        tx, ty, h, hd, phi, phid = rng.normal(size=6) * [0.5, 0.5, 0.1, 0.2, 0.1, 0.3]
        x_ref, y_ref, _, _ = ctl.global_reference(tx, ty, h, hd, phi, phid, e)
        x_a = np.array([-e * math.cos(phi), h - e * math.sin(phi)])
        np.testing.assert_allclose(
            [x_ref, y_ref], rot(phi) @ (np.array([tx, ty]) - x_a), atol=1e-14
        )
        back = ctl.global_tool_position(x_ref, y_ref, h, phi, e)
        np.testing.assert_allclose(back, [tx, ty], atol=1e-14)


def test_reference_rate_matches_finite_difference_on_moving_base() -> None:
    """ẋ_ref of (30) with B = dA/dφ and the corrected ẋ_A, against central differences."""
    motion = make_base_motion(CFG, np.random.default_rng(3), "rough")
    t = np.linspace(6.0, 20.0, 400)
    dt = 1e-5
    e = CFG.manipulator.e

    def ref(tt: np.ndarray) -> np.ndarray:
        b = motion(tt)
        return np.array([ctl.global_reference(0.7, 1.1, *row[[0, 1, 3, 4]], e) for row in b])

    fd = (ref(t + dt)[:, :2] - ref(t - dt)[:, :2]) / (2 * dt)
    analytic = ref(t)[:, 2:]
    scale = np.abs(analytic).max()
    assert scale > 0.05  # the base really moves
    np.testing.assert_allclose(analytic, fd, atol=1e-7 * scale + 1e-9)


def test_paper_typos_would_fail_the_rate_check() -> None:
    """The paper's B = A and its sign of ẋ_A,x give a rate that disagrees with the finite
    difference (so the test above can fail)."""
    e, phi, phid, h, hd = CFG.manipulator.e, 0.1, 0.3, 0.02, 0.1
    target = np.array([0.7, 1.1])
    x_pa = target - np.array([-e * math.cos(phi), h - e * math.sin(phi)])
    xa_dot_paper = np.array([-e * math.sin(phi) * phid, hd - e * math.cos(phi) * phid])
    paper = phid * rot(phi) @ x_pa + rot(phi) @ (-xa_dot_paper)
    ours = np.array(ctl.global_reference(*target, h, hd, phi, phid, e)[2:])
    assert np.linalg.norm(paper - ours) > 0.05 * np.linalg.norm(ours)


# --- 2. weighted pseudo-inverse and null space (11)-(16) --------------------------------------


def pinv_of(q: np.ndarray, winv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    jac = MAN.jacobian(q)
    out = np.empty((3, 2))
    ctl.weighted_pinv(jac, winv, out)
    return jac, out


def test_weighted_pinv_is_a_right_inverse() -> None:
    winv = ctl.pack_controller(CFG)[ctl.CP.WINV : ctl.CP.WINV + 3]
    for q in random_poses(50):
        jac, pinv = pinv_of(q, winv)
        np.testing.assert_allclose(jac @ pinv, np.eye(2), atol=1e-12)


def test_weighted_pinv_minimises_the_weighted_norm() -> None:
    """Among all q̇ with J q̇ = v, J_W† v minimises q̇ᵀ W q̇: the KKT system of that
    constrained least-squares problem, solved independently, gives the same q̇."""
    winv = ctl.pack_controller(CFG)[ctl.CP.WINV : ctl.CP.WINV + 3]
    w = np.diag(1.0 / winv)
    rng = np.random.default_rng(2)
    for q in random_poses(30, 5):
        jac, pinv = pinv_of(q, winv)
        v = rng.normal(size=2)
        kkt = np.block([[2 * w, jac.T], [jac, np.zeros((2, 2))]])
        qd = np.linalg.solve(kkt, np.r_[np.zeros(3), v])[:3]
        np.testing.assert_allclose(pinv @ v, qd, rtol=1e-9, atol=1e-12)
        other = qd + (np.eye(3) - pinv @ jac) @ rng.normal(size=3)  # another solution
        assert other @ w @ other >= qd @ w @ qd - 1e-12


def joint_reference(q: np.ndarray, v: tuple[float, float], cp: np.ndarray) -> np.ndarray:
    cs = np.zeros(ctl.N_CS)
    ctl.joint_reference(v[0], v[1], np.asarray(q, float), np.zeros(ctl.N_RES), cp, cs)
    return cs[ctl.CS.QDREF : ctl.CS.QDREF + 3]


def cost_h(q: np.ndarray) -> float:
    """h(q) of (15)-(16), written out independently."""
    a = 0.5 * (Q_MAX + Q_MIN)
    return float(np.sum(((q - a) / (a - Q_MAX)) ** 2) / 3.0)


def test_null_space_motion_is_gradient_descent_without_tool_motion() -> None:
    cp = ctl.pack_controller(CFG)
    k0 = cp[ctl.CP.K0]
    assert k0 > 0.0
    for q in random_poses(30, 7):
        qd = joint_reference(q, (0.0, 0.0), cp)
        jac = MAN.jacobian(q)
        np.testing.assert_allclose(jac @ qd, 0.0, atol=1e-12)  # no tool-point velocity
        grad = np.array([(cost_h(q + d) - cost_h(q - d)) / 2e-6 for d in np.eye(3) * 1e-6])
        _, pinv = pinv_of(q, cp[ctl.CP.WINV : ctl.CP.WINV + 3])
        np.testing.assert_allclose(qd, -k0 * (np.eye(3) - pinv @ jac) @ grad, atol=1e-8)
        proj = np.eye(3) - pinv @ jac  # a W-orthogonal projector: P² = P, W P symmetric
        np.testing.assert_allclose(proj @ proj, proj, atol=1e-12)
        w = np.diag(1.0 / cp[ctl.CP.WINV : ctl.CP.WINV + 3])
        np.testing.assert_allclose(w @ proj, (w @ proj).T, atol=1e-9)


def test_unweighted_null_space_motion_descends_the_cost() -> None:
    """With W = I the projector is symmetric, so h decreases along the self-motion (with the
    weighted one q̇_0 = −k_0 ∂h/∂q is projected obliquely and descent is not guaranteed)."""
    cp = ctl.pack_controller(heave_gym.load_config(overrides=ctl.ABLATIONS["unweighted"]))
    for q in random_poses(30, 7):
        qd = joint_reference(q, (0.0, 0.0), cp)
        if np.linalg.norm(qd) > 1e-9:
            assert cost_h(q + 1e-4 * qd) < cost_h(q)


def test_joint_reference_tracks_the_task_command() -> None:
    cp = ctl.pack_controller(CFG)
    for q in random_poses(20, 9):
        qd = joint_reference(q, (0.12, -0.05), cp)
        np.testing.assert_allclose(MAN.jacobian(q) @ qd, [0.12, -0.05], atol=1e-12)


# --- 3./4. actuator controller, feed-forward and ablations ------------------------------------


def steady_speed(joint: int, qd_cmd: float, overrides: dict) -> float:
    """Mean joint speed over the last 0.3 s of 1 s with q̇_ref = qd_cmd on joint ``joint``."""
    cfg = heave_gym.load_config(overrides=FIXED_BASE | overrides)
    sim = Simulation(cfg, 1)
    sim.reset(0, make_base_motion(cfg, np.random.default_rng(0)), np.random.default_rng(1))
    res = np.zeros((1, ctl.N_RES))
    res[0, ctl.RES.JOINT + joint] = qd_cmd
    sim.cp[0, ctl.CP.KP] = 0.0  # no position loop: q̇_ref is the residual alone
    sim.cp[0, ctl.CP.K0] = 0.0
    logs = np.concatenate([sim.run(res=res) for _ in range(50)], axis=1)[0]
    q = logs[:, core.LOG.Q + joint]
    return float((q[-1] - q[-301]) / 0.3)


@pytest.mark.parametrize("joint, qd_cmd", [(0, 0.1), (0, -0.1), (1, 0.1), (1, -0.1), (2, 0.05)])
def test_feedforward_alone_gives_the_commanded_speed(joint: int, qd_cmd: float) -> None:
    """In steady motion (22) on the catalogue flow gives the commanded speed; the calibrated
    flow (the default, for the small reversing openings of heave compensation) that speed over
    its scale."""
    alone = {"controller.feedback": False, "sensors.clean": True}
    speed = steady_speed(joint, qd_cmd, {**alone, **ctl.ABLATIONS["nominal_ff"]})
    assert speed == pytest.approx(qd_cmd, rel=0.05)
    calibrated = steady_speed(joint, qd_cmd, alone)
    assert calibrated == pytest.approx(speed / CFG.controller.ff_flow_scale[joint], rel=0.01)


def test_ablations_pack_as_named() -> None:
    packed = {n: ctl.pack_controller(heave_gym.load_config(overrides=o))
              for n, o in ctl.ABLATIONS.items()}  # fmt: skip
    ref = packed["classical"]
    assert np.all(packed["unweighted"][ctl.CP.WINV : ctl.CP.WINV + 3] == 1.0)
    assert not np.all(ref[ctl.CP.WINV : ctl.CP.WINV + 3] == 1.0)
    assert packed["no_nullspace"][ctl.CP.K0] == 0.0 < ref[ctl.CP.K0]
    assert packed["pi_only"][ctl.CP.FF] == 0.0 and packed["ff_only"][ctl.CP.FB] == 0.0
    assert packed["passive"][ctl.CP.PASSIVE] == 1.0 and ref[ctl.CP.PASSIVE] == 0.0
    np.testing.assert_array_equal(packed["nominal_ff"][ctl.CP.FFSCALE : ctl.CP.FFSCALE + 3], 1.0)
    assert np.all(ref[ctl.CP.FFSCALE : ctl.CP.FFSCALE + 3] != 1.0)
    for name, cp in packed.items():  # each ablation differs from classical in its own entries
        assert name == "classical" or np.any(cp != ref)


def test_passive_holds_valves_closed() -> None:
    cfg = heave_gym.load_config(overrides=ctl.ABLATIONS["passive"])
    sim = Simulation(cfg, 1)
    waves, sensors, _ = episode_rngs(0)
    sim.reset(0, make_base_motion(cfg, waves), sensors)
    log = np.concatenate([sim.run() for _ in range(100)], axis=1)
    assert np.all(log[..., core.LOG.U : core.LOG.U + 3] == 0.0)
    assert np.all(sim.plant.spool_positions() == 0.0)


def test_anti_windup_bounds_the_integrator() -> None:
    """A speed far beyond the valve's saturates u; the integrator stays bounded by 1."""
    cfg = heave_gym.load_config(overrides=FIXED_BASE)
    sim = Simulation(cfg, 1)
    sim.reset(0, make_base_motion(cfg, np.random.default_rng(0)), np.random.default_rng(1))
    res = np.zeros((1, ctl.N_RES))
    res[0, ctl.RES.JOINT + 2] = 5.0  # 5 m/s telescope: impossible
    log = np.concatenate([sim.run(res=res) for _ in range(5)], axis=1)[0]  # 0.1 s, mid-stroke
    assert np.all(log[-50:, core.LOG.U + 2] >= 1.0)
    assert np.all(np.abs(sim.cs[0, ctl.CS.INT : ctl.CS.INT + 3]) <= 1.0)


# --- 5. closed loop on the full plant, default sensors ----------------------------------------


def test_step_of_the_target_is_reached_and_held() -> None:
    cfg = heave_gym.load_config(overrides=FIXED_BASE)
    sim = Simulation(cfg, 1)
    waves, sensors, _ = episode_rngs(0)
    sim.reset(0, make_base_motion(cfg, waves), sensors)
    for axis in (0, 1):
        sim.cs[0, ctl.CS.TARGET + axis] += 0.05  # the controller's target
        sim.target[0, axis] += 0.05  # and the one the tool error is measured from
        log = np.concatenate([sim.run() for _ in range(200)], axis=1)[0]  # 4 s
        err = np.hypot(log[:, 0], log[:, 1])
        assert err[0] > 0.045  # the step was there
        assert err[3000:].max() < 1e-3, f"error after 3 s: {1e3 * err[3000:].max():.3f} mm"


def closed_loop(preset: str, names: list[str], seeds: list[int], duration: float) -> dict:
    cps = {n: ctl.pack_controller(heave_gym.load_config(overrides=ctl.ABLATIONS[n])) for n in names}
    eps = [Episode(preset, s, cps[n], n) for n in names for s in seeds]
    out: dict[str, list[dict]] = {n: [] for n in names}
    for r in evaluate(CFG, eps, duration=duration):
        out[r.episode.label].append(r.metrics)
    return out


@pytest.mark.slow
def test_moderate_sea_compensation_ratio() -> None:
    """60 s of the default sea state: ratio ≥ 0.95 against the passive case, no joint limit."""
    seeds = split_seeds("test", 2)
    res = closed_loop("moderate", ["classical", "passive"], seeds, 60.0)
    for cl, pas in zip(res["classical"], res["passive"], strict=True):
        ratio = compensation_ratio(cl["rms_e"], pas["rms_e"])
        assert ratio >= 0.95, f"ratio {ratio:.3f} (RMS {cl['rms_e']:.2f} vs {pas['rms_e']:.2f} mm)"
        assert cl["min_margin"] > 0.0


@pytest.mark.slow
def test_null_space_keeps_larger_joint_margins_in_rough_sea() -> None:
    """The paper's Fig. 10 claim, over several seeds."""
    seeds = split_seeds("test", 3)
    res = closed_loop("rough", ["classical", "no_nullspace"], seeds, 40.0)
    for with_ns, without in zip(res["classical"], res["no_nullspace"], strict=True):
        assert with_ns["min_margin"] > without["min_margin"]


# --- 6./7. tuned defaults, compiled batch ------------------------------------------------------


def test_default_gains_are_the_tuning_result() -> None:
    result = json.loads((ROOT / "baselines/results/tuning/tuning.json").read_text())
    for key, value in result["overrides"].items():
        np.testing.assert_allclose(CFG[key], value, rtol=1e-12, err_msg=key)


def test_batch_equals_single_runs() -> None:
    """Three environments in one (threaded) call give the numbers of three batch-1 runs."""
    cfg = heave_gym.load_config()
    logs = []
    for n, envs in ((3, range(3)), (1, [0]), (1, [1]), (1, [2])):
        sim = Simulation(cfg, n)
        for i, seed in enumerate(envs):
            waves, sensors, _ = episode_rngs(seed)
            sim.reset(i, make_base_motion(cfg, waves), sensors)
        logs.append(np.concatenate([sim.run() for _ in range(20)], axis=1))
    np.testing.assert_array_equal(logs[0], np.concatenate(logs[1:], axis=0))


def test_evaluate_runs_the_plant_it_is_given() -> None:
    """A plant differing from the controller's nominal model changes the numbers (the
    controller keeps its nominal rows)."""
    cp = ctl.pack_controller(CFG)
    ep = [Episode("moderate", 0, cp)]
    heavy = heave_gym.load_config(overrides={"manipulator.m_payload": 30.0})
    nominal = evaluate(CFG, ep, duration=6.0)[0].metrics
    same = evaluate(CFG, ep, duration=6.0, plant=CFG)[0].metrics
    other = evaluate(CFG, ep, duration=6.0, plant=heavy)[0].metrics
    assert same == nominal and other["rms_e"] != nominal["rms_e"]


# --- why the controller leads the base motion: the feed-forward's steady-state inversion ----

SINE = {"waves.kind": "sinusoid", "waves.sinusoid.pitch_amplitude": 0.0, "controller.kp": 0.0,
        "controller.feedback": False, "sensors.clean": True,
        **ctl.ABLATIONS["nominal_ff"]}  # fmt: skip
#: the same plant with the chamber compliance V/β a hundredth (the pressures settle 100×
#: faster), stepped finer for the stiffer oil
STIFF = {"hydraulics.bulk_modulus": 8.0e9, "sim.dt_phys": 2.0e-5,
         "hydraulics.cylinder.dead_volume_a": [1.2e-5, 1.4e-5, 8.0e-6],
         "hydraulics.cylinder.dead_volume_b": [1.2e-5, 1.4e-5, 8.0e-6]}  # fmt: skip


def _speeds(overrides: dict) -> dict[str, np.ndarray]:
    """Pure feed-forward on a 0.5 Hz, 50 mm heave, 10-20 s sampled at the agent rate: the
    commanded piston speeds v_ref, the true ones C(q) q̇, and the feed-forward's own view."""
    from heave_gym.hydraulics import HYD, pack_hydraulics

    config = heave_gym.load_config(overrides={**SINE, **overrides})
    arm = heave_gym.Manipulator(config)
    rows = pack_hydraulics(config, arm.strokes)
    sim = Simulation(config, 1)
    sim.reset(0, make_base_motion(config, episode_rngs(0)[0]), episode_rngs(0)[1])
    out: dict[str, list] = {"t": [], "v_ref": [], "v": [], "v_ff": [], "s": [], "u": []}
    for k in range(1000):
        sim.run()
        if k < 500:
            continue
        out["t"].append(sim.time[0])
        x, cs = sim.plant.state[0], sim.cs[0].copy()
        q, qd = x[core.X.Q : core.X.Q + 3], x[core.X.QD : core.X.QD + 3]
        v_ref = cs[ctl.CS.VREF : ctl.CS.VREF + 3]
        p_f, u_ff = cs[ctl.CS.PF : ctl.CS.PF + 3], cs[ctl.CS.UFF : ctl.CS.UFF + 3]
        dp = np.where(v_ref >= 0, rows[:, HYD.P_SUPPLY] - p_f, p_f - rows[:, HYD.P_TANK])
        out["v_ref"].append(v_ref)
        out["v"].append(np.diag(arm.cylinder_jacobian(q)) * qd)
        out["v_ff"].append(rows[:, HYD.K_VALVE] * u_ff * np.sqrt(dp) / rows[:, HYD.AREA_A])
        out["s"].append(x[core.X.S : core.X.S + 3])
        out["u"].append(cs[ctl.CS.U : ctl.CS.U + 3])
    return {k: np.array(v) for k, v in out.items()}


def _gain(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Least-squares gain of y on x per column."""
    return np.sum(x * y, 0) / np.sum(x * x, 0)


def _advance(run: dict[str, np.ndarray], y: str, x: str) -> np.ndarray:
    """Per column, how far (s) y runs ahead of x at the heave's 0.5 Hz: the phase of their
    complex amplitudes' ratio over ω."""
    omega = 2.0 * math.pi * 0.5
    rot = np.exp(-1j * omega * run["t"])[:, None]
    return np.angle(np.mean(run[y] * rot, 0) / np.mean(run[x] * rot, 0)) / omega


@pytest.mark.slow
def test_the_feed_forward_over_drives_by_the_chamber_compliance_it_cannot_see():
    """The feed-forward (22) on the catalogue valve flow (the ``nominal_ff`` ablation) inverts
    its own orifice law exactly and the spool follows u, yet the pistons run 3-12 % faster than
    commanded, and ahead of the command: at the small openings of heave compensation
    (a few % of the spool) the chamber pressures relax with a time constant of ~0.2 s
    (V/β over the valve's flow-pressure slope), so at each reversal the oil compressed in one
    direction is released in the next and adds to the speed. With the compliance V/β a
    hundredth, the gain is one within 1.5 %: physics of the plant, not a slip in the code."""
    nominal, stiff = _speeds({}), _speeds(STIFF)
    np.testing.assert_allclose(_gain(nominal["v_ff"], nominal["v_ref"]), 1.0, atol=1e-3)
    np.testing.assert_allclose(_gain(nominal["s"], nominal["u"]), 1.0, atol=2e-3)
    gain = _gain(nominal["v"], nominal["v_ref"])
    assert np.all(gain > 1.03) and np.all(gain < 1.15), gain
    np.testing.assert_allclose(_gain(stiff["v"], stiff["v_ref"]), 1.0, atol=0.015)
    # controller.ff_flow_scale at the measured gain calibrates the feed-forward back to one
    calibrated = _speeds({"controller.ff_flow_scale": [float(g) for g in gain]})
    np.testing.assert_allclose(_gain(calibrated["v"], calibrated["v_ref"]), 1.0, atol=0.02)
    # ... but not its phase. The spool lags u by its second-order phase (ω_n = 2π × bandwidth,
    # ζ the damping: arctan(2ζω/ω_n / (1 − (ω/ω_n)²)) / ω, 3.7-4.5 ms at 0.5 Hz), while the
    # revolute joints' pistons run 8-12 ms ahead of their command: the compliance's phase
    # advance, which a static gain cannot undo (with V/β a hundredth, under 3.5 ms). (The
    # telescope's motion here is mostly the null-space drift, not the 0.5 Hz heave.)
    valve, omega = CFG.hydraulics.valve, 2.0 * math.pi * 0.5
    wn, zeta = 2.0 * math.pi * np.asarray(valve.bandwidth), np.asarray(valve.damping)
    spool_lag = np.arctan2(2.0 * zeta * omega / wn, 1.0 - (omega / wn) ** 2) / omega
    np.testing.assert_allclose(-_advance(nominal, "s", "u"), spool_lag, atol=1.0e-3)
    for run in (nominal, calibrated):
        lead = _advance(run, "v", "v_ref")[:2]
        assert np.all(lead > 0.008) and np.all(lead < 0.012), lead
    assert np.all(np.abs(_advance(stiff, "v", "v_ref")[:2]) < 0.0035)


@pytest.mark.slow
def test_the_calibrated_controller_needs_no_sensor_delay() -> None:
    """On a 0.5 Hz, 50 mm heave (clean sensors), the default controller (feed-forward flow
    calibrated, gains retuned) is at least as good without the motion reference unit's latency
    as with it, and its lead on the base motion (τ of e_y ≈ τ ḣ,
    :func:`heave_gym.metrics.heave_response`) is under a third of the uncalibrated
    feed-forward's, whose loop (same gains) identifies an actuator gain above one."""
    from heave_gym.evaluation import sinusoid_response

    def response(overrides: dict) -> tuple[float, object]:
        loop = {"controller.kp": CFG.controller.kp, "controller.feedback": True}
        return sinusoid_response(heave_gym.load_config(overrides={**SINE, **loop, **overrides}))

    calibrated = {"controller.ff_flow_scale": list(CFG.controller.ff_flow_scale)}
    rms0, fit0 = response({**calibrated, "sensors.mru_latency": 0})
    rms5, _ = response(calibrated)
    _, nominal = response({"sensors.mru_latency": 0})
    assert rms0 <= rms5
    assert nominal.lead > 0.008 and nominal.gain > 1.02, nominal
    assert abs(fit0.lead) < nominal.lead / 3, (fit0, nominal)
