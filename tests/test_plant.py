"""The integrated plant (mechanics + hydraulics in the compiled RK4 core) against physics:
energy conservation, Galilean invariance, equivalence of base acceleration and gravity, end
stops and pressure limits, and bit-for-bit determinism across processes."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from heave_gym import load_config
from heave_gym.config import ConfigError
from heave_gym.core import ST, X
from heave_gym.dynamics import kinetic_energy_kernel, potential_energy_kernel
from heave_gym.hydraulics import HYD
from heave_gym.plant import Plant

Q_MID = np.array([1.9, 1.59, 0.1])
LOSSLESS = {
    "hydraulics.cylinder.leakage_coefficient": [0.0, 0.0, 0.0],
    "hydraulics.friction.coulomb": [0.0, 0.0, 0.0],
    "hydraulics.friction.viscous": [0.0, 0.0, 0.0],
}


def rollout(plant: Plant, base: np.ndarray, u: np.ndarray, ticks_per_call: int = 20):
    """Advance ``plant`` over tick tables ``base`` (n+1, 6) with commands ``u`` (n, 3);
    return the state after every call, shape (calls + 1, 18) for environment 0."""
    n = u.shape[0]
    states = [plant.state[0]]
    for k0 in range(0, n, ticks_per_call):
        k1 = min(k0 + ticks_per_call, n)
        tables = np.broadcast_to(base[k0 : k1 + 1], (plant.n_envs, k1 - k0 + 1, 6)).copy()
        cmds = np.broadcast_to(u[k0:k1], (plant.n_envs, k1 - k0, 3)).copy()
        plant.advance(tables, cmds)
        states.append(plant.state[0])
    return np.array(states)


def heave_table(t: np.ndarray, h: np.ndarray, hd: np.ndarray, hdd: np.ndarray) -> np.ndarray:
    table = np.zeros((t.size, 6))
    table[:, 0], table[:, 1], table[:, 2] = h, hd, hdd
    return table


def fluid_energy(dvol: float, p0: float, v0: float, beta: float) -> float:
    """Work done on a sealed chamber's oil since it held volume V0 at pressure p0:
    dp/dV = −β/V ⇒ p = p0 − β ln(V/V0), E = −∫ p dV = −p0 (V − V0) + β (V ln(V/V0) − V + V0)."""
    vol = v0 + dvol
    return -p0 * dvol + beta * (vol * np.log(vol / v0) - vol + v0)


def total_energy(plant: Plant, x: np.ndarray, ref: np.ndarray) -> float:
    """Kinetic + gravitational + oil energy of state ``x`` relative to the state ``ref``."""
    man, mech, hyd = plant.manipulator, plant.mech[0], plant.hyd[0]
    q, qd = x[X.Q : X.Q + 3], x[X.QD : X.QD + 3]
    energy = kinetic_energy_kernel(q, qd, mech) + potential_energy_kernel(q, 0.0, mech)
    xp = man.cylinder_lengths(q) - man.closed_lengths
    xp0 = man.cylinder_lengths(ref[X.Q : X.Q + 3]) - man.closed_lengths
    for i, row in enumerate(hyd):
        va0 = row[HYD.VOL_A0] + row[HYD.AREA_A] * xp0[i]
        vb0 = row[HYD.VOL_B0] + row[HYD.AREA_B] * (row[HYD.STROKE] - xp0[i])
        dx = xp[i] - xp0[i]
        energy += fluid_energy(row[HYD.AREA_A] * dx, ref[X.PA + i], va0, row[HYD.BETA])
        energy += fluid_energy(-row[HYD.AREA_B] * dx, ref[X.PB + i], vb0, row[HYD.BETA])
    return energy


def _energy_drift(dt_phys: float) -> tuple[float, float, float]:
    """Largest |ΔE| over 10 s of free swinging, the injected energy, and the joint swing."""
    cfg = load_config(overrides={**LOSSLESS, "sim.stepping": "fixed", "sim.dt_phys": dt_phys})
    plant = Plant(cfg)
    x0 = plant.rest_state(Q_MID)
    x0[X.QD : X.QD + 3] = [0.02, -0.03, 0.01]
    plant.set_state(x0[None])
    n = 10_000
    states = rollout(plant, np.zeros((n + 1, 6)), np.zeros((n, 3)), ticks_per_call=100)
    e = np.array([total_energy(plant, s, x0) for s in states])
    injected = kinetic_energy_kernel(Q_MID, x0[X.QD : X.QD + 3], plant.mech[0])
    return np.max(np.abs(e - e[0])), injected, np.ptp(states[:, X.Q])


@pytest.mark.slow
def test_energy_conserved_with_valves_closed_and_no_friction():
    """Fixed base, valves shut, no leakage or friction: the booms swing on the oil springs and
    T + V + oil energy is constant. The model conserves it exactly; RK4 loses it at a high
    order in the step, so at a 5e-5 s step the drift over 10 s is below 1e-6 of the energy
    put in (and 4x the step loses it more than 100x faster)."""
    drift, injected, swing = _energy_drift(5.0e-5)
    assert swing > 1e-4  # it does swing
    assert drift < 1e-6 * injected
    coarse, _, _ = _energy_drift(2.0e-4)
    assert coarse > 100 * drift


@pytest.mark.slow(seconds=20)
def test_adaptive_steps_do_not_depend_on_how_the_ticks_are_called():
    """The adaptive stepper carries its next step and its end derivative from call to call:
    1000 ticks in calls of 1, 7 and 100 ticks give the same states bit for bit."""
    cfg, n = load_config(), 700
    base = heave_table(np.arange(n + 1) * cfg.sim.dt_ctrl, *np.zeros((3, n + 1)))
    runs = []
    for per_call in (1, 7, 100):
        plant = Plant(cfg)
        plant.reset(Q_MID)
        rollout(plant, base, _commands(n) * 5.0, ticks_per_call=per_call)
        runs.append(plant.state[0])
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])


def test_a_state_written_between_calls_is_not_stepped_with_the_old_derivative():
    """The stored end derivative serves only the state it was evaluated at: a plant whose
    state is overwritten in place (bypassing set_state) steps exactly as a fresh plant."""
    cfg, n = load_config(), 40
    base, cmds = np.zeros((n + 1, 6)), _commands(n) * 5.0
    used = Plant(cfg)
    used.reset(Q_MID)
    rollout(used, base, cmds)
    fresh = Plant(cfg)
    fresh.reset(Q_MID + np.array([0.05, -0.05, 0.02]))
    used.x[:] = fresh.x  # in place: the stepper's state still says "fresh"
    used.st[:, ST.H] = fresh.st[:, ST.H]  # the same first step
    assert np.array_equal(rollout(used, base, cmds), rollout(fresh, base, cmds))


@pytest.mark.slow(seconds=12)
def test_fixed_stepping_takes_dt_phys_steps_and_refuses_an_unstable_one():
    """``sim.stepping: fixed`` takes dt_ctrl/dt_phys steps a tick, none rejected or cut; a
    fixed step beyond the fastest mode's stability limit is refused, naming the key."""
    cfg = load_config(overrides={"sim.stepping": "fixed", "sim.dt_phys": 2.5e-4})
    plant = Plant(cfg)
    plant.reset(Q_MID)
    rollout(plant, np.zeros((51, 6)), _commands(50))
    assert plant.step_counts().tolist() == [[200.0, 0.0, 0.0]]
    with pytest.raises(ConfigError, match=r"sim.dt_phys: 0.001 s with sim.stepping fixed is "
                                          r"unstable .* use at most"):  # fmt: skip
        Plant(load_config(overrides={"sim.stepping": "fixed"}))


def _commands(n: int) -> np.ndarray:
    t = np.arange(n) * 1e-3
    return 0.2 * np.stack([np.sin(2.1 * t), np.cos(1.3 * t) - 0.5, np.sin(3.7 * t)], axis=1)


def test_constant_base_velocity_changes_nothing():
    cfg = load_config()
    n = 2000
    t = np.arange(n + 1) * cfg.sim.dt_ctrl
    runs = []
    for v in (0.0, 0.37):
        plant = Plant(cfg)
        plant.reset(Q_MID)
        runs.append(rollout(plant, heave_table(t, v * t, v + 0 * t, 0 * t), _commands(n)))
    # h and ḣ never enter the dynamics; only rounding in the tick interpolation differs
    np.testing.assert_allclose(runs[1], runs[0], rtol=1e-12, atol=1e-12)


def test_constant_base_acceleration_acts_as_gravity():
    a, n = 1.7, 2000
    cfg = load_config()
    t = np.arange(n + 1) * cfg.sim.dt_ctrl
    moving = Plant(cfg)
    moving.reset(Q_MID)
    accelerated = rollout(moving, heave_table(t, 0.5 * a * t**2, a * t, a + 0 * t), _commands(n))
    heavier = Plant(load_config(overrides={"manipulator.g": cfg.manipulator.g + a}))
    heavier.set_state(moving.rest_state(Q_MID)[None])  # the same start state
    heavy = rollout(heavier, np.zeros((n + 1, 6)), _commands(n))
    scale = np.abs(heavy).max(axis=0) + 1e-12
    assert np.max(np.abs(accelerated - heavy) / scale) < 1e-9
    assert np.ptp(heavy[:, X.Q]) > 1e-3  # the commands do move the joints


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_full_opening_against_end_stops(direction):
    """Valves wide open for 4 s: pistons run into the stops and stay within the stroke plus
    the stop's compression (full force and the impact at full speed: about 4.4 mm for
    cylinder 2, (F + √(F² + k m v²))/k with F = 18 kN, k = 1e7 N/m, m v² = 33 J), taken as
    6 mm; pressures stay inside [floor, relief] up to the relief valves' own overshoot Q_N/G."""
    cfg = load_config()
    plant = Plant(cfg)
    plant.reset(Q_MID)
    n = 4000
    states = rollout(plant, np.zeros((n + 1, 6)), np.full((n, 3), direction))
    man = plant.manipulator
    lim = cfg.hydraulics.limits
    xp = np.array([man.cylinder_lengths(s[X.Q : X.Q + 3]) - man.closed_lengths for s in states])
    tol = 0.006
    assert np.all(xp >= -tol) and np.all(xp <= man.strokes + tol)
    stop = man.strokes if direction > 0 else np.zeros(3)
    np.testing.assert_array_less(np.abs(xp[-1] - stop), tol)  # it got there
    overshoot = np.max(np.asarray(cfg.hydraulics.valve.nominal_flow)) / np.min(
        np.asarray(lim.relief_gain)
    )
    p = states[:, X.PA : X.PB + 3]
    assert p.min() >= lim.floor_pressure - overshoot
    assert p.max() <= lim.relief_pressure + overshoot
    assert np.all(np.isfinite(states))


def test_holding_pressures_balance_the_load():
    cfg = load_config()
    plant = Plant(cfg)
    x = plant.rest_state(Q_MID)
    plant.set_state(x[None])
    hyd = plant.hyd[0]
    force = x[X.PA : X.PA + 3] * hyd[:, HYD.AREA_A] - x[X.PB : X.PB + 3] * hyd[:, HYD.AREA_B]
    c = np.diag(plant.manipulator.cylinder_jacobian(Q_MID))
    tau = plant.manipulator.bias_forces(Q_MID, np.zeros(3), np.zeros(6))
    np.testing.assert_allclose(c * force, tau, rtol=1e-12, atol=1e-9)
    # and the plant stays put: 1 s with valves closed moves the joints by little
    states = rollout(plant, np.zeros((1001, 6)), np.zeros((1000, 3)))
    assert np.max(np.abs(states[:, X.Q : X.Q + 3] - Q_MID)) < 2e-3


def test_default_holding_pressures_are_mid_range():
    """The default parameters are physically consistent: at the mid pose the piston-side
    holding pressure of every cylinder lies between 20 % and 70 % of supply."""
    cfg = load_config()
    plant = Plant(cfg)
    q_mid = 0.5 * (plant.manipulator.q_min + plant.manipulator.q_max)
    p_a = plant.rest_state(q_mid)[X.PA : X.PA + 3]
    ratio = p_a / cfg.hydraulics.supply_pressure
    assert np.all((ratio > 0.2) & (ratio < 0.7)), ratio


def test_batch_members_are_independent_and_parallel_matches_serial():
    cfg = load_config()
    n = 400
    u = _commands(n)
    single = Plant(cfg)
    single.reset(Q_MID)
    ref = rollout(single, np.zeros((n + 1, 6)), u)[-1]
    batch = Plant(cfg, n_envs=3)
    batch.reset(Q_MID)
    cmds = np.stack([u, -u, u])
    batch.advance(np.zeros((3, n + 1, 6)), cmds)
    out = batch.state
    np.testing.assert_array_equal(out[0], ref)
    np.testing.assert_array_equal(out[2], ref)
    assert not np.array_equal(out[1], ref)


DETERMINISM = textwrap.dedent(
    """
    import hashlib, numpy as np
    from heave_gym import load_config
    from heave_gym.plant import Plant
    plant = Plant(load_config(), n_envs=2)
    plant.reset(np.array([1.9, 1.59, 0.1]))
    t = np.arange(2001) * 1e-3
    base = np.zeros((2, 2001, 6))
    base[:, :, 0] = 0.05 * np.sin(t)
    base[:, :, 1] = 0.05 * np.cos(t)
    base[:, :, 2] = -0.05 * np.sin(t)
    u = np.zeros((2, 2000, 3))
    u[:, :, 0] = 0.3 * np.sign(np.sin(5 * t[:-1]))
    plant.advance(base, u)
    print(hashlib.sha256(plant.state.tobytes()).hexdigest())
    """
)


def test_bit_for_bit_deterministic_in_a_fresh_process():
    ns: dict = {}
    out = [
        subprocess.run(
            [sys.executable, "-c", DETERMINISM], capture_output=True, text=True, check=True
        ).stdout.strip()
        for _ in range(2)
    ]
    exec(DETERMINISM.replace("print(", "ns['h'] = ("), {"ns": ns})  # in this process
    assert out[0] == out[1] == ns["h"]


def test_bad_shapes_are_refused():
    plant = Plant(load_config(), n_envs=2)
    with pytest.raises(ValueError, match="advance"):
        plant.advance(np.zeros((1, 3, 6)), np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="x: expected shape"):
        plant.set_state(np.zeros((1, 18)))
    with pytest.raises(ValueError, match="finite"):
        plant.set_state(np.full((2, 18), np.nan))


def test_named_readouts_are_copies_of_the_state():
    """The accessors read the right slices (against the state layout and the Manipulator),
    and what a caller keeps never changes under it."""
    plant = Plant(load_config(), 2)
    rng = np.random.default_rng(0)
    q = np.array([[1.5, 1.2, 0.05], [2.3, 2.0, 0.15]])
    for e in range(2):
        plant.reset(q[e], e)
    x = plant.state
    x[:, X.QD : X.QD + 3] = rng.normal(size=(2, 3))
    plant.set_state(x)
    man = plant.manipulator
    np.testing.assert_array_equal(plant.joint_positions(), q)
    np.testing.assert_array_equal(plant.joint_velocities(), x[:, X.QD : X.QD + 3])
    pressures = plant.cylinder_pressures()
    np.testing.assert_array_equal(pressures[..., 0], x[:, X.PA : X.PA + 3])
    np.testing.assert_array_equal(pressures[..., 1], x[:, X.PB : X.PB + 3])
    pistons = [man.cylinder_lengths(qe) - man.closed_lengths for qe in q]
    np.testing.assert_allclose(plant.piston_positions(), pistons)
    np.testing.assert_allclose(plant.tool_positions(), [man.tool_position(qe) for qe in q])
    np.testing.assert_array_equal(plant.spool_positions(), 0.0)
    kept = plant.joint_positions()
    plant.advance(np.zeros((2, 2, 6)), np.full((2, 1, 3), 0.5))
    np.testing.assert_array_equal(kept, q)
