"""Hydraulic actuators: servo valves, cylinder chambers, friction and end stops (paper §2.2).

Three circuits i = 0, 1, 2 (joint 1 boom, joint 2 knuckle, joint 3 telescope), each a 4/3
critically lapped servo valve feeding a double-acting cylinder (Fig. 4). Piston position
x ∈ [0, stroke] (cylinder length minus closed length), ẋ its speed; a positive force pushes the
cylinder longer. Chamber A is the piston side (area A_A), B the rod side (A_B);
V_A = V_A0 + A_A x, V_B = V_B0 + A_B (stroke − x), dead volumes including hoses. Pressures are
absolute, in Pa.

Model (the right-hand sides the integrator and the stiff reference solver share):

- Spool, second order: s̈ = ω_v² (clip(u, ±1) − s) − 2 ζ_v ω_v ṡ; the flow sees clip(s, ±1).
- Orifice on each metering edge, eq (20) with the per-edge drop of eq (21) and a C∞ laminar
  region: Q = K s f(Δp), f(Δp) = Δp / (Δp² + p_tr²)^(1/4), K = Q_N / √Δp_N. f is odd, equals
  sign(Δp)·√|Δp| within (p_tr/Δp)²/4 for |Δp| ≫ p_tr, and its slope is largest at 0: 1/√p_tr.
  s ≥ 0 opens P→A and B→T, s < 0 opens P→B and A→T; flow reverses with the drop.
- Chambers: ṗ_A = β/V_A (Q_A − A_A ẋ − Q_L + Q_cav,A − Q_rel,A),
  ṗ_B = β/V_B (Q_B + A_B ẋ + Q_L + Q_cav,B − Q_rel,B), with internal leakage Q_L = C_L (p_A − p_B),
  relief flow to tank Q_rel = G_rel r(p − p_rel) and anti-cavitation flow from tank
  Q_cav = G_cav r(p_floor − p); r is a C¹ ramp (quadratic over the first ε of the excess).
- Piston force F = p_A A_A − p_B A_B − F_fric(ẋ) + F_stop(x, ẋ), with
  F_fric = (F_C + S (F_S − F_C) / (1 + ẋ²/v_st²)) ẋ/√(ẋ² + v_ε²) + b ẋ (S = 1 switches the
  Stribeck term on) and one-sided spring-dampers at x = 0 and x = stroke whose damping ramps in
  over the first δ_c of penetration and which only push (no sticking force).

Eigenvalue bounds (why each parameter is explicit-stable at the fixed RK4 step dt_phys; RK4's
real-axis limit is |λ| dt ≈ 2.8, the project keeps every estimate below |λ| dt = 1.5 and the
true eigenvalues below 2, see :func:`eigenvalue_bounds`, tested from the default parameters):

- spool: |λ| = ω_v (ζ_v ≤ 1);
- chamber pressure relaxation: |λ| ≤ β / min(V_A0, V_B0) · (K/√p_tr + max(G_rel, G_cav) + C_L),
  the sum of the laminar valve slope, the relief/anti-cavitation gain and the leakage;
- oil spring: ω_h ≤ √(β (A_A²/V_A0 + A_B²/V_B0) / m_min);
- end stop in contact: |λ| ≤ max(√((k_stop + k_oil)/m_min), (c_stop + c_fric)/m_min) with
  c_fric = F_S/v_ε + b the friction's largest slope (at ẋ = 0);
- m_min is ``hydraulics.check.min_reflected_mass``: the smallest mass the mechanics may reflect to
  the cylinder (the lead checks the manipulator against it).

The integrator's pressure guard: the relief and anti-cavitation gains are limited by the bound
above, so at a flow Q the ODE lets the pressure pass the bound by Q/G (a few bar at the design
speeds, less in normal operation). After every full RK4 step the integrator clamps each pressure
with :func:`clamp_pressure` to [p_floor − band, p_rel + band] (``limits.guard_band``): inside that
band the clamp never acts, so RK4 and the stiff reference integrate the same equations; it only
catches a transient beyond the design envelope.

Calling order (the integrator, every RK4 stage, each cylinder i with row = hyd[i]):

1. x_i = l_i(q) − l_closed,i and ẋ_i = C_ii q̇_i from the mechanics;
2. ``dp_a, dp_b, f = cylinder_rates(x_i, ẋ_i, p_A,i, p_B,i, s_i, row)``, joint torque τ_i = C_ii f;
3. ``ds, dsd = spool_rates(s_i, ṡ_i, u_i, row)``, u_i held over the controller tick.

The hydraulic states are (p_A, p_B, s, ṡ) per cylinder; after each full step
``p = clamp_pressure(p, row)`` for both chambers. Initial pressures at rest:
``steady_motion(0.0, F_hold, row)[1:]`` with F_hold the piston force that holds the pose.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config, ConfigError

__all__ = [
    "AREA_A",
    "AREA_B",
    "BETA",
    "C_STOP",
    "FF_DP_MIN",
    "F_COULOMB",
    "F_STRIBECK",
    "G_CAV",
    "G_RELIEF",
    "K_STOP",
    "K_VALVE",
    "LEAK",
    "N_HYD",
    "P_FLOOR",
    "P_GUARD_HI",
    "P_GUARD_LO",
    "P_LAMINAR2",
    "P_RELIEF",
    "P_SUPPLY",
    "P_TANK",
    "RAMP_EPS",
    "RAMP_INV",
    "SPOOL_2ZW",
    "SPOOL_W2",
    "STOP_RAMP_INV",
    "STRIBECK_INV2",
    "STROKE",
    "VISCOUS",
    "VOL_A0",
    "VOL_B0",
    "V_SMOOTH2",
    "chamber_flows",
    "clamp_pressure",
    "cylinder_rates",
    "eigenvalue_bounds",
    "end_stop_force",
    "friction_force",
    "oil_stiffness",
    "orifice",
    "pack_hydraulics",
    "spool_rates",
    "steady_motion",
    "valve_flows",
    "valve_opening_for_speed",
]

# Packed row of one cylinder: ``pack_hydraulics(config, strokes)[i, COLUMN]``.
#
# | column       | meaning                                                   | unit          |
# |--------------|-----------------------------------------------------------|---------------|
# | AREA_A       | piston-side area A_A                                      | m²            |
# | AREA_B       | rod-side (annulus) area A_B                               | m²            |
# | STROKE       | stroke (from the caller, manipulator geometry)            | m             |
# | VOL_A0       | dead volume of chamber A incl. hoses, V_A at x = 0        | m³            |
# | VOL_B0       | dead volume of chamber B incl. hoses, V_B at x = stroke   | m³            |
# | BETA         | effective bulk modulus β (oil + hoses)                    | Pa            |
# | P_SUPPLY     | supply pressure p_S                                       | Pa            |
# | P_TANK       | tank (return) pressure p_T                                | Pa            |
# | K_VALVE      | orifice gain per edge K = Q_N/√Δp_N                       | m³/(s·√Pa)    |
# | P_LAMINAR2   | p_tr², square of the laminar transition pressure          | Pa²           |
# | LEAK         | internal leakage coefficient C_L (A → B)                  | m³/(s·Pa)     |
# | SPOOL_W2     | ω_v², spool natural frequency squared                     | 1/s²          |
# | SPOOL_2ZW    | 2 ζ_v ω_v                                                 | 1/s           |
# | F_COULOMB    | Coulomb friction F_C                                      | N             |
# | F_STRIBECK   | S·(F_S − F_C), the Stribeck excess (0 when switched off)  | N             |
# | STRIBECK_INV2| 1/v_st², inverse square of the Stribeck velocity         | s²/m²         |
# | V_SMOOTH2    | v_ε², smooth-sign velocity squared                        | m²/s²         |
# | VISCOUS      | viscous friction coefficient b                            | N·s/m         |
# | K_STOP       | end-stop stiffness                                        | N/m           |
# | C_STOP       | end-stop damping (fully ramped in)                        | N·s/m         |
# | STOP_RAMP_INV| 1/δ_c, δ_c the penetration where the stop damping is full | 1/m           |
# | P_RELIEF     | relief (cracking) pressure p_rel                          | Pa            |
# | P_FLOOR      | anti-cavitation floor p_floor                             | Pa            |
# | G_RELIEF     | relief flow gain G_rel                                    | m³/(s·Pa)     |
# | G_CAV        | anti-cavitation flow gain G_cav                           | m³/(s·Pa)     |
# | RAMP_EPS     | width ε of the C¹ ramp of relief and anti-cavitation      | Pa            |
# | RAMP_INV     | 1/ε                                                       | 1/Pa          |
# | P_GUARD_LO   | integrator guard, lower: p_floor − band                   | Pa            |
# | P_GUARD_HI   | integrator guard, upper: p_rel + band                     | Pa            |
# | FF_DP_MIN    | smallest edge drop the feed-forward inverse (22) uses     | Pa            |
AREA_A = 0
AREA_B = 1
STROKE = 2
VOL_A0 = 3
VOL_B0 = 4
BETA = 5
P_SUPPLY = 6
P_TANK = 7
K_VALVE = 8
P_LAMINAR2 = 9
LEAK = 10
SPOOL_W2 = 11
SPOOL_2ZW = 12
F_COULOMB = 13
F_STRIBECK = 14
STRIBECK_INV2 = 15
V_SMOOTH2 = 16
VISCOUS = 17
K_STOP = 18
C_STOP = 19
STOP_RAMP_INV = 20
P_RELIEF = 21
P_FLOOR = 22
G_RELIEF = 23
G_CAV = 24
RAMP_EPS = 25
RAMP_INV = 26
P_GUARD_LO = 27
P_GUARD_HI = 28
FF_DP_MIN = 29
N_HYD = 30


def _vec(section: Config, key: str) -> np.ndarray:
    """A per-cylinder list of the parameter file as a float array (3,)."""
    return np.asarray(section[key], dtype=np.float64)


def _check_order(named: Sequence[tuple[str, float]]) -> None:
    """Raise ConfigError unless the named pressures increase strictly."""
    for (lo_name, lo), (hi_name, hi) in itertools.pairwise(named):
        if not lo < hi:
            raise ConfigError(f"{hi_name} = {hi!r} Pa must exceed {lo_name} = {lo!r} Pa")


def pack_hydraulics(config: Config, strokes: Sequence[float]) -> np.ndarray:
    """Packed (3, N_HYD) float64 parameter rows, one per cylinder (column table above).

    ``strokes`` are the cylinders' strokes in m (the manipulator geometry owns them).
    """
    h = config.hydraulics
    stroke = np.asarray(strokes, dtype=np.float64)
    if stroke.shape != (3,) or not np.all(stroke > 0.0):
        raise ConfigError(f"strokes: expected 3 positive lengths in m, got {strokes!r}")
    cyl, valve, fric, stop, lim = h.cylinder, h.valve, h.friction, h.end_stop, h.limits
    bore = _vec(cyl, "bore_diameter")
    rod = _vec(cyl, "rod_diameter")
    if np.any(rod >= bore):
        raise ConfigError(
            "hydraulics.cylinder.rod_diameter: each rod must be thinner than its bore"
        )
    _check_order(
        [
            ("hydraulics.limits.floor_pressure", lim.floor_pressure),
            ("hydraulics.tank_pressure", h.tank_pressure),
            ("hydraulics.supply_pressure", h.supply_pressure),
            ("hydraulics.limits.relief_pressure", lim.relief_pressure),
        ]
    )
    omega = 2.0 * math.pi * _vec(valve, "bandwidth")
    f_c = _vec(fric, "coulomb")
    v_st = _vec(fric, "stribeck_velocity")
    rows = np.zeros((3, N_HYD))
    rows[:, AREA_A] = 0.25 * math.pi * bore**2
    rows[:, AREA_B] = 0.25 * math.pi * (bore**2 - rod**2)
    rows[:, STROKE] = stroke
    rows[:, VOL_A0] = _vec(cyl, "dead_volume_a")
    rows[:, VOL_B0] = _vec(cyl, "dead_volume_b")
    rows[:, BETA] = h.bulk_modulus
    rows[:, P_SUPPLY] = h.supply_pressure
    rows[:, P_TANK] = h.tank_pressure
    rows[:, K_VALVE] = _vec(valve, "nominal_flow") / math.sqrt(valve.nominal_pressure_drop)
    rows[:, P_LAMINAR2] = valve.laminar_pressure**2
    rows[:, LEAK] = _vec(cyl, "leakage_coefficient")
    rows[:, SPOOL_W2] = omega**2
    rows[:, SPOOL_2ZW] = 2.0 * _vec(valve, "damping") * omega
    rows[:, F_COULOMB] = f_c
    excess = _vec(fric, "static") - f_c
    rows[:, F_STRIBECK] = excess if fric.stribeck else 0.0
    rows[:, STRIBECK_INV2] = 1.0 / v_st**2
    rows[:, V_SMOOTH2] = _vec(fric, "smoothing_velocity") ** 2
    rows[:, VISCOUS] = _vec(fric, "viscous")
    rows[:, K_STOP] = _vec(stop, "stiffness")
    rows[:, C_STOP] = _vec(stop, "damping")
    rows[:, STOP_RAMP_INV] = 1.0 / stop.damping_ramp
    rows[:, P_RELIEF] = lim.relief_pressure
    rows[:, P_FLOOR] = lim.floor_pressure
    rows[:, G_RELIEF] = _vec(lim, "relief_gain")
    rows[:, G_CAV] = _vec(lim, "cavitation_gain")
    rows[:, RAMP_EPS] = lim.ramp_width
    rows[:, RAMP_INV] = 1.0 / lim.ramp_width
    rows[:, P_GUARD_LO] = lim.floor_pressure - lim.guard_band
    rows[:, P_GUARD_HI] = lim.relief_pressure + lim.guard_band
    rows[:, FF_DP_MIN] = valve.feedforward_min_drop
    return rows


@kernel
def orifice(dp: float, p_laminar2: float) -> float:
    """Smooth orifice characteristic f(Δp) = Δp / (Δp² + p_tr²)^(1/4) in √Pa (eq (20)).

    Odd and C∞; → sign(Δp)·√|Δp| (the sharp-edged law) for |Δp| ≫ p_tr, slope 1/√p_tr at 0.
    """
    return dp / math.sqrt(math.sqrt(dp * dp + p_laminar2))


@kernel
def valve_flows(p_a: float, p_b: float, s: float, row: np.ndarray) -> tuple[float, float]:
    """Flows (Q_A, Q_B) in m³/s from the 4/3 critically lapped valve into chambers A and B.

    Eqs (20)-(21) per metering edge, Q = K s f(Δp) with :func:`orifice`'s f, spool clipped to
    ±1: s ≥ 0 opens P→A and B→T, s < 0 opens P→B and A→T; Δp is the drop across the open
    edge and may reverse (then so does the flow).
    """
    sc = min(max(s, -1.0), 1.0)
    if sc >= 0.0:
        dp_a = row[P_SUPPLY] - p_a
        dp_b = p_b - row[P_TANK]
    else:
        dp_a = p_a - row[P_TANK]
        dp_b = row[P_SUPPLY] - p_b
    p2 = row[P_LAMINAR2]
    r_a = math.sqrt(math.sqrt(dp_a * dp_a + p2))
    r_b = math.sqrt(math.sqrt(dp_b * dp_b + p2))
    ks = row[K_VALVE] * sc / (r_a * r_b)  # one division for both edges
    return ks * dp_a * r_b, -ks * dp_b * r_a


@kernel
def _ramp(excess: float, eps: float, inv_eps: float) -> float:
    """C¹ ramp: 0 below 0, excess²/(2ε) up to ε, excess − ε/2 above."""
    e = min(max(excess, 0.0), eps)
    return e * (excess - 0.5 * e) * inv_eps


@kernel
def _limit_flow(p: float, row: np.ndarray) -> float:
    """Net flow into a chamber from its anti-cavitation and relief valves, m³/s."""
    eps, inv = row[RAMP_EPS], row[RAMP_INV]
    cav = _ramp(row[P_FLOOR] - p, eps, inv)
    return row[G_CAV] * cav - row[G_RELIEF] * _ramp(p - row[P_RELIEF], eps, inv)


@kernel
def chamber_flows(p_a: float, p_b: float, s: float, row: np.ndarray) -> tuple[float, float]:
    """Net oil flows (q_A, q_B) in m³/s into chambers A and B, piston displacement excluded.

    Valve flows (20)-(21), internal leakage A → B, relief and anti-cavitation flows; the
    pressure build-up is ṗ_A = β/V_A (q_A − A_A ẋ), ṗ_B = β/V_B (q_B + A_B ẋ).
    """
    q_a, q_b = valve_flows(p_a, p_b, s, row)
    leak = row[LEAK] * (p_a - p_b)
    return q_a - leak + _limit_flow(p_a, row), q_b + leak + _limit_flow(p_b, row)


@kernel
def friction_force(xd: float, row: np.ndarray) -> float:
    """Smoothed Coulomb + viscous friction (optional Stribeck peak), N, opposing ẋ."""
    xd2 = xd * xd
    level = row[F_COULOMB]
    if row[F_STRIBECK] != 0.0:  # a parameter switch: perfectly predicted
        level += row[F_STRIBECK] / (1.0 + xd2 * row[STRIBECK_INV2])
    return level * xd / math.sqrt(xd2 + row[V_SMOOTH2]) + row[VISCOUS] * xd


@kernel
def end_stop_force(x: float, xd: float, row: np.ndarray) -> float:
    """One-sided spring-damper end stops at x = 0 and x = stroke, N (positive pushes longer).

    The damping ramps in over the first δ_c of penetration (force continuous at contact) and
    each stop's force is clipped at zero, so a stop only pushes (no sticking).
    """
    k, c, inv = row[K_STOP], row[C_STOP], row[STOP_RAMP_INV]
    low = max(-x, 0.0)
    high = max(x - row[STROKE], 0.0)
    f_low = max(k * low - c * min(low * inv, 1.0) * xd, 0.0)
    f_high = max(k * high + c * min(high * inv, 1.0) * xd, 0.0)
    return f_low - f_high


@kernel
def cylinder_rates(
    x: float, xd: float, p_a: float, p_b: float, s: float, row: np.ndarray
) -> tuple[float, float, float]:
    """Chamber pressure rates and piston force: (ṗ_A in Pa/s, ṗ_B in Pa/s, F in N).

    ṗ_A = β/V_A (q_A − A_A ẋ), ṗ_B = β/V_B (q_B + A_B ẋ) with the net flows of
    :func:`chamber_flows` (valve eqs (20)-(21)); F = p_A A_A − p_B A_B − friction + end stops.
    """
    a_a, a_b = row[AREA_A], row[AREA_B]
    q_a, q_b = chamber_flows(p_a, p_b, s, row)
    v_a = row[VOL_A0] + a_a * x
    v_b = row[VOL_B0] + a_b * (row[STROKE] - x)
    scale = row[BETA] / (v_a * v_b)  # one division for both chambers
    dp_a = (q_a - a_a * xd) * v_b * scale
    dp_b = (q_b + a_b * xd) * v_a * scale
    force = p_a * a_a - p_b * a_b - friction_force(xd, row) + end_stop_force(x, xd, row)
    return dp_a, dp_b, force


@kernel
def spool_rates(s: float, sd: float, u_cmd: float, row: np.ndarray) -> tuple[float, float]:
    """Spool dynamics (ṡ, s̈): second order towards the command clipped to ±1."""
    u = min(max(u_cmd, -1.0), 1.0)
    return sd, row[SPOOL_W2] * (u - s) - row[SPOOL_2ZW] * sd


@kernel
def clamp_pressure(p: float, row: np.ndarray) -> float:
    """Integrator guard after each step: p clipped to [p_floor − band, p_rel + band], Pa."""
    return min(max(p, row[P_GUARD_LO]), row[P_GUARD_HI])


@kernel
def valve_opening_for_speed(v: float, p_a: float, row: np.ndarray) -> float:
    """Feed-forward spool opening for piston speed v at measured p_A, eq (22) (unclipped).

    u = A_A v / Q_N · √(Δp_N/Δp), Δp from (21): p_S − p_A for v ≥ 0, p_A − p_T for v < 0,
    guarded from below by FF_DP_MIN so u stays finite as Δp → 0 (and when it reverses).
    """
    if v >= 0.0:
        dp = row[P_SUPPLY] - p_a
    else:
        dp = p_a - row[P_TANK]
    return row[AREA_A] * v / (row[K_VALVE] * math.sqrt(max(dp, row[FF_DP_MIN])))


def steady_motion(u: float, force: float, row: np.ndarray) -> tuple[float, float, float]:
    """Closed-form steady motion (v in m/s, p_A, p_B in Pa) at spool opening u ∈ [−1, 1].

    Both open edges in series with the load balance p_A A_A − p_B A_B = force (the force the
    pressures hold: external load plus friction), sharp-edged law (20)-(21), no leakage.
    With α = A_B/A_A: u ≥ 0 gives p_B − p_T = α² (p_S − p_A), u < 0 gives
    p_S − p_B = α² (p_A − p_T). ``steady_motion(0.0, F, row)`` gives the holding pressures
    (the limit of slow extension), e.g. initial pressures for a pose.
    """
    a_a, a_b = row[AREA_A], row[AREA_B]
    p_s, p_t, k = row[P_SUPPLY], row[P_TANK], row[K_VALVE]
    al2 = (a_b / a_a) ** 2
    uc = min(max(u, -1.0), 1.0)
    if uc >= 0.0:
        p_a = (force + a_b * (p_t + al2 * p_s)) / (a_a + al2 * a_b)
        p_b = p_t + al2 * (p_s - p_a)
        v = k * uc * math.sqrt(max(p_s - p_a, 0.0)) / a_a
    else:
        p_a = (force + a_b * (p_s + al2 * p_t)) / (a_a + al2 * a_b)
        p_b = p_s - al2 * (p_a - p_t)
        v = k * uc * math.sqrt(max(p_a - p_t, 0.0)) / a_a
    return v, p_a, p_b


def oil_stiffness(x: float, row: np.ndarray) -> float:
    """Locked-valve oil spring β (A_A²/V_A + A_B²/V_B) at piston position x, N/m."""
    v_a = row[VOL_A0] + row[AREA_A] * x
    v_b = row[VOL_B0] + row[AREA_B] * (row[STROKE] - x)
    return row[BETA] * (row[AREA_A] ** 2 / v_a + row[AREA_B] ** 2 / v_b)


def eigenvalue_bounds(row: np.ndarray, mass: float) -> dict[str, float]:
    """Upper estimates of |λ| in 1/s of each fast mode for one cylinder (module docstring).

    ``mass`` is the smallest mass reflected to the cylinder; multiply by dt_phys for the
    explicit-stability margin (the project keeps every product below 2).
    """
    beta, v_min = row[BETA], min(row[VOL_A0], row[VOL_B0])
    omega2, two_zw = row[SPOOL_W2], row[SPOOL_2ZW]
    zeta = two_zw / (2.0 * math.sqrt(omega2))
    spool = math.sqrt(omega2) * (zeta + math.sqrt(max(zeta * zeta - 1.0, 0.0)))
    slope = row[K_VALVE] / math.sqrt(math.sqrt(row[P_LAMINAR2]))
    chamber = beta / v_min * (slope + max(row[G_RELIEF], row[G_CAV]) + 2.0 * row[LEAK])
    k_oil = beta * (row[AREA_A] ** 2 / row[VOL_A0] + row[AREA_B] ** 2 / row[VOL_B0])
    c_fric = (row[F_COULOMB] + row[F_STRIBECK]) / math.sqrt(row[V_SMOOTH2]) + row[VISCOUS]
    bounds = {
        "spool": spool,
        "chamber": chamber,
        "oil_spring": math.sqrt(k_oil / mass),
        "end_stop": max(math.sqrt((row[K_STOP] + k_oil) / mass), (row[C_STOP] + c_fric) / mass),
        "friction": c_fric / mass,
    }
    return {name: float(value) for name, value in bounds.items()}
