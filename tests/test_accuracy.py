"""The compiled fixed-step integrator against a tight-tolerance stiff reference (docs/design.md,
"The plant"): scipy's Radau on the same right-hand side :func:`heave_gym.core.rhs`, with the
base motion evaluated exactly from the motion object at every t and restarted at every valve
command switch, against :meth:`Plant.advance`, which runs classical RK4 at ``sim.dt_phys`` on
tick tables with quintic Hermite interpolation inside each tick."""

import itertools
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pytest
from scipy.integrate import solve_ivp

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


@pytest.mark.slow
def test_rk4_core_matches_a_stiff_reference_on_the_moderate_sea():
    """5 s of moderate sea after the ramp-in, valves stepping open (±0.3) and shut on all three
    joints: at every 10 ms the tool point is within 0.1 mm of the reference and every chamber
    pressure within 0.5 % of supply pressure, at the default dt_phys."""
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


def test_rk4_error_shrinks_at_fourth_order():
    """Halving dt_phys divides the error against the reference by about 2⁴ = 16 (0.5 s, valves
    held open from rest, so the spool never crosses the valve's switching point s = 0)."""

    def held_open(n: int, dt_ctrl: float) -> np.ndarray:
        return np.tile([U_OPEN, -U_OPEN, U_OPEN], (n, 1))

    cfg = load_config()
    sc = scenario(cfg, 0.5, held_open)
    ref = reference_states(sc.plant, sc.motion, sc.x0, sc.t0, sc.u)
    coarse = compiled_states(sc.plant, sc.x0, sc.table, sc.u)  # the default dt_phys
    fine_plant = Plant(load_config(overrides={"sim.dt_phys": 0.5 * cfg.sim.dt_phys}))
    fine = compiled_states(fine_plant, sc.x0, sc.table, sc.u)
    ratios = np.divide(errors(sc.plant, coarse, ref), errors(sc.plant, fine, ref))
    assert np.all((ratios > 8.0) & (ratios < 32.0)), f"error ratios (tool, pressure): {ratios}"
