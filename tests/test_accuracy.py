"""The compiled integrator against independent references (docs/design.md, "Physics steps").

Radau: scipy's stiff solver at rtol 1e-9 on the same right-hand side
:func:`heave_gym.core.rhs`, with the base motion evaluated exactly from the motion object at
every t and restarted at every valve command switch, against :meth:`Plant.advance`, which runs
RK4 steps (adaptive by default, fixed with ``sim.stepping: fixed``) on tick tables with
quintic Hermite interpolation inside each tick. Fine fixed steps: the closed loop in every
residual mode against the same episode at 1/24 ms."""

import itertools
from collections.abc import Callable
from typing import NamedTuple

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import heave_gym  # noqa: F401  (registers HeaveComp-v0)
from heave_gym import core, load_config
from heave_gym.config import Config
from heave_gym.core import X
from heave_gym.plant import Plant
from heave_gym.waves import BaseMotion, make_base_motion

SEED = 0  # the wave realisation of the default ("moderate") sea state
RTOL = 1e-9
# absolute tolerances per state component: q, q̇, p_A and p_B (Pa), spool, spool rate
ATOL = np.repeat([1e-12, 1e-10, 1e-3, 1e-3, 1e-12, 1e-9], 3)
COMPARE_TICKS = 10  # compare every 10 ms
U_OPEN = 0.3
CYCLE = np.array([1.0, 0.0, -1.0, 0.0])  # open, closed, open the other way, closed
SWITCH_PERIOD = np.array([0.25, 0.3, 0.4])  # s between switches, per joint
CYCLE_PHASE = np.array([0, 1, 3])


def stepping_commands(n: int, dt_ctrl: float) -> np.ndarray:
    """Valve commands (n, 3) held per tick: each joint steps through U_OPEN · CYCLE."""
    per = np.round(SWITCH_PERIOD / dt_ctrl).astype(int)
    k = np.arange(n)[:, None]
    return U_OPEN * CYCLE[(k // per + CYCLE_PHASE) % CYCLE.size]


def compiled_states(plant: Plant, x0: np.ndarray, table: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Plant.advance from ``x0`` over tick table ``table`` (n+1, 6) with commands ``u`` (n, 3);
    the states every COMPARE_TICKS ticks, shape (n // COMPARE_TICKS + 1, 18)."""
    plant.set_state(x0[None])
    states = [x0]
    for k in range(0, u.shape[0], COMPARE_TICKS):
        plant.advance(
            np.ascontiguousarray(table[None, k : k + COMPARE_TICKS + 1]),
            np.ascontiguousarray(u[None, k : k + COMPARE_TICKS]),
        )
        states.append(plant.state[0])
    return np.array(states)


def reference_states(
    plant: Plant, motion: BaseMotion, x0: np.ndarray, t0: float, u: np.ndarray
) -> np.ndarray:
    """Radau on core.rhs with the exact base motion, restarted where the commands switch;
    the states at the instants of :func:`compiled_states`."""
    dt, mech, hyd = plant.dt_ctrl, plant.mech[0], plant.hyd[0]
    n = u.shape[0]
    switches = np.flatnonzero(np.any(np.diff(u, axis=0) != 0.0, axis=1)) + 1
    bounds = np.concatenate([[0], switches, [n]])

    def fun(t: float, y: np.ndarray, uk: np.ndarray) -> np.ndarray:
        return core.rhs(y, motion(t), uk, mech, hyd)

    states, x = [x0], x0
    for ka, kb in itertools.pairwise(bounds):
        ticks = np.arange(ka + 1, kb + 1)
        ticks = ticks[(ticks % COMPARE_TICKS == 0) | (ticks == kb)]
        sol = solve_ivp(
            fun, (t0 + ka * dt, t0 + kb * dt), x, method="Radau", rtol=RTOL, atol=ATOL,
            t_eval=t0 + ticks * dt, args=(u[ka].copy(),),
        )  # fmt: skip
        assert sol.success, sol.message
        states.extend(sol.y.T[ticks % COMPARE_TICKS == 0])
        x = sol.y[:, -1]
    return np.array(states)


def errors(plant: Plant, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Largest tool-point distance (m) and chamber-pressure difference (Pa) between runs."""
    man = plant.manipulator
    tool = [man.tool_position(sa[X.Q : X.Q + 3]) - man.tool_position(sb[X.Q : X.Q + 3])
            for sa, sb in zip(a, b, strict=True)]  # fmt: skip
    return float(np.max(np.linalg.norm(tool, axis=1))), float(
        np.max(np.abs(a[:, X.PA : X.PB + 3] - b[:, X.PA : X.PB + 3]))
    )


class Scenario(NamedTuple):
    """Start state, commands and base motion of a run from rest at the mid pose."""

    plant: Plant
    motion: BaseMotion
    t0: float
    x0: np.ndarray
    u: np.ndarray
    table: np.ndarray


def scenario(
    cfg: Config, duration: float, commands: Callable[[int, float], np.ndarray]
) -> Scenario:
    """``duration`` s of the default sea state just after its ramp-in (full motion from the
    start: the rest pose of a level base on a moving one), ``commands(n, dt_ctrl)``."""
    plant = Plant(cfg)
    motion = make_base_motion(cfg, np.random.default_rng(SEED))
    t0 = cfg.waves.ramp_time
    n = round(duration / plant.dt_ctrl)
    x0 = plant.rest_state(0.5 * (plant.manipulator.q_min + plant.manipulator.q_max))
    u = commands(n, plant.dt_ctrl)
    return Scenario(plant, motion, t0, x0, u, motion.table(t0, plant.dt_ctrl, n))


@pytest.mark.slow(seconds=40)
def test_rk4_core_matches_a_stiff_reference_on_the_moderate_sea():
    """5 s of moderate sea after the ramp-in, valves stepping open (±0.3) and shut on all three
    joints: at every 10 ms the tool point is within 0.1 mm of the reference and every chamber
    pressure within 0.5 % of supply pressure, with the default (adaptive) stepping."""
    cfg = load_config()
    sc = scenario(cfg, 5.0, stepping_commands)
    ref = reference_states(sc.plant, sc.motion, sc.x0, sc.t0, sc.u)
    fast = compiled_states(sc.plant, sc.x0, sc.table, sc.u)
    man = sc.plant.manipulator
    # the scenario is what it claims: it moves, inside the joint limits, clear of the stops
    q = ref[:, X.Q : X.Q + 3]
    assert np.all((q > man.q_min) & (q < man.q_max))
    piston = np.array([man.cylinder_lengths(qk) for qk in q]) - man.closed_lengths
    margin = min(piston.min(), np.min(man.strokes - piston))
    assert margin > 0.01, f"a piston comes within {margin * 1e3:.1f} mm of an end stop"
    assert np.all(np.ptp(piston, axis=0) > 0.01), np.ptp(piston, axis=0)
    tool_err, p_err = errors(sc.plant, fast, ref)
    p_supply = cfg.hydraulics.supply_pressure
    assert tool_err < 1e-4, f"tool point off by {tool_err * 1e3:.3g} mm"
    assert p_err < 5e-3 * p_supply, f"pressure off by {p_err / p_supply:.3%} of supply"


FIXED = {"sim.stepping": "fixed", "sim.dt_phys": 1.0 / 3000.0}  # three RK4 steps a tick


def held_open(n: int, dt_ctrl: float) -> np.ndarray:
    """Valves held open from rest: the spools never cross the valve's switching point s = 0."""
    return np.tile([U_OPEN, -U_OPEN, U_OPEN], (n, 1))


def test_fixed_rk4_error_shrinks_at_fourth_order():
    """Halving the fixed step divides the error against the reference by about 2⁴ = 16
    (0.5 s, valves held open from rest)."""
    cfg = load_config(overrides=FIXED)
    sc = scenario(cfg, 0.5, held_open)
    ref = reference_states(sc.plant, sc.motion, sc.x0, sc.t0, sc.u)
    coarse = compiled_states(sc.plant, sc.x0, sc.table, sc.u)
    fine_plant = Plant(load_config(overrides={**FIXED, "sim.dt_phys": 0.5 * cfg.sim.dt_phys}))
    fine = compiled_states(fine_plant, sc.x0, sc.table, sc.u)
    ratios = np.divide(errors(sc.plant, coarse, ref), errors(sc.plant, fine, ref))
    assert np.all((ratios > 8.0) & (ratios < 32.0)), f"error ratios (tool, pressure): {ratios}"


def test_adaptive_error_follows_the_tolerance():
    """Tightening both tolerances 16-fold shrinks the adaptive stepper's error against the
    reference (the estimate is of a third-order solution: steps ∝ tol^(1/4), RK4's error ∝
    h⁴ ∝ tol) several-fold, and takes more steps; the default takes at most about one step a
    tick here (0.5 s, valves held open from rest)."""
    cfg = load_config()
    sc = scenario(cfg, 0.5, held_open)
    ref = reference_states(sc.plant, sc.motion, sc.x0, sc.t0, sc.u)
    loose = compiled_states(sc.plant, sc.x0, sc.table, sc.u)
    tight_plant = Plant(load_config(overrides={
        "sim.tolerance": cfg.sim.tolerance / 16.0,
        "sim.pressure_tolerance": cfg.sim.pressure_tolerance / 16.0}))  # fmt: skip
    tight = compiled_states(tight_plant, sc.x0, sc.table, sc.u)
    ratios = np.divide(errors(sc.plant, loose, ref), errors(sc.plant, tight, ref))
    assert np.all(ratios > 3.0), f"error ratios (tool, pressure): {ratios}"
    steps, tight_steps = sc.plant.step_counts()[0, 0], tight_plant.step_counts()[0, 0]
    assert tight_steps > 1.2 * steps, (steps, tight_steps)  # at most one step a tick at least


def slammed(n: int, dt_ctrl: float) -> np.ndarray:
    """Pure valve control at full opening (±1) reversing every 0.7-1.1 s: the pistons run into
    their end stops and stay there, pushing, until the valves reverse."""
    per = np.round(np.array([0.9, 1.1, 0.7]) / dt_ctrl).astype(int)
    k = np.arange(n)[:, None]
    return np.where((k // per) % 2 == 0, 1.0, -1.0) * np.array([1.0, -1.0, 1.0])


@pytest.mark.slow(seconds=12)
def test_adaptive_steps_match_a_stiff_reference_through_end_stop_impacts():
    """3 s of the moderate sea with the valves slammed (pure mode at its extremes): pistons hit
    both stops of cylinders 2 and 3 and press on them with the pressures at supply and tank.
    The tool point stays within 0.1 mm of Radau and every pressure within 0.5 % of supply,
    and the stepper located the contacts (steps cut to land on them)."""
    cfg = load_config()
    sc = scenario(cfg, 3.0, slammed)
    ref = reference_states(sc.plant, sc.motion, sc.x0, sc.t0, sc.u)
    fast = compiled_states(sc.plant, sc.x0, sc.table, sc.u)
    man = sc.plant.manipulator
    piston = np.array([man.cylinder_lengths(q) for q in ref[:, X.Q : X.Q + 3]])
    piston -= man.closed_lengths
    for i in (1, 2):  # the scenario is what it claims: both stops of both cylinders, pressed
        assert piston[:, i].min() < -2e-4 and piston[:, i].max() > man.strokes[i] + 2e-4, i
    cuts = sc.plant.step_counts()[0, 2]
    assert cuts >= 8, f"{cuts} contacts located"
    tool_err, p_err = errors(sc.plant, fast, ref)
    p_supply = cfg.hydraulics.supply_pressure
    assert tool_err < 1e-4, f"tool point off by {tool_err * 1e3:.3g} mm"
    assert p_err < 5e-3 * p_supply, f"pressure off by {p_err / p_supply:.3%} of supply"


#: the residual modes of the closed loop; pure: the valves are the action (slammed, bang-bang)
MODES = {"valve": {}, "joint_velocity": {"residual_mode": "joint_velocity"},
         "pure": {"classical": False}}  # fmt: skip


def bang_bang_episode(mode: str, seed: int, **overrides: object) -> tuple[np.ndarray, dict]:
    """5 s of the rough sea on a randomised plant, a random ±1 action each agent step: the
    true tool-point errors (n, 2) and the step counts."""
    env = gym.make("HeaveComp-v0", sea_state="rough", randomize=True, **MODES[mode],
                   **{k.replace(".", "__"): v for k, v in overrides.items()})  # fmt: skip
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    errs = []
    for _ in range(round(5.0 / env.unwrapped.dt)):
        action = np.sign(rng.standard_normal(env.action_space.shape)).astype(np.float32)
        _, _, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated)
        errs.append(info["tool_error"])
    return np.array(errs), env.unwrapped.step_counts


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(MODES))
def test_closed_loop_matches_fine_fixed_steps_in_every_mode(mode: str):
    """The default stepping against fixed RK4 steps of 1/24 ms on the same episode (waves,
    noise, plant draw and actions): the tool point within 0.1 mm at every agent step, in each
    residual mode, the pure one with its valves slammed into the end stops included."""
    for seed in (3, 4):
        ref, _ = bang_bang_episode(mode, seed, **{"sim.stepping": "fixed",
                                                  "sim.dt_phys": 1.0 / 24000.0})  # fmt: skip
        got, counts = bang_bang_episode(mode, seed)
        worst = np.linalg.norm(got - ref, axis=1).max()
        assert worst < 1e-4, f"{mode}, seed {seed}: {worst * 1e3:.3f} mm ({counts})"
