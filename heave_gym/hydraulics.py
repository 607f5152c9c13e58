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

Eigenvalue bounds (why each parameter is explicit-stable at a fixed RK4 step of 1/3 ms, the
step ``sim.stepping: fixed`` was sized for; RK4's real-axis limit is |λ| dt ≈ 2.8, the
project keeps every estimate below |λ| dt = 1.5 and the true eigenvalues below 2 there, see
:func:`eigenvalue_bounds`, tested from the default parameters; the adaptive stepper sizes
its steps by an error estimate and is bounded by them only through ``sim.dt_min``):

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

The parameter rows ``hyd`` (3, N_HYD) are the layout :data:`HYDRAULICS` (indices ``HYD.*``,
table in docs/design.md, "Packed rows"), packed by :func:`pack_hydraulics`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np

from heave_gym._jit import kernel
from heave_gym.config import Config, ConfigError
from heave_gym.layout import Field, Layout, field

__all__ = [
    "HYD",
    "HYDRAULICS",
    "N_HYD",
    "chamber_flows",
    "clamp_pressure",
    "clip_command",
    "cylinder_rates",
    "eigenvalue_bounds",
    "end_stop_force",
    "fastest_mode",
    "friction_force",
    "oil_stiffness",
    "orifice",
    "pack_hydraulics",
    "spool_rates",
    "steady_motion",
    "valve_flows",
    "valve_opening_for_speed",
]

_H = "hydraulics."


def _vec(key: str, f: Callable[[np.ndarray], np.ndarray]) -> Callable[[Config], np.ndarray]:
    """The value: ``f`` of a per-cylinder list of the file as a float array (3,)."""
    return lambda c: f(np.asarray(c[key], dtype=np.float64))


def _h(name: str, unit: str, meaning: str, key: str) -> Field:
    return field(name, unit, meaning, _H + key)


def _omega(c: Config) -> np.ndarray:
    """ω_v = 2π · bandwidth (3,), rad/s."""
    return 2.0 * math.pi * np.asarray(c.hydraulics.valve.bandwidth, dtype=np.float64)


def _stribeck_excess(c: Config) -> np.ndarray | float:
    fric = c.hydraulics.friction
    excess = np.asarray(fric.static, dtype=np.float64) - np.asarray(fric.coulomb, dtype=np.float64)
    return excess if fric.stribeck else 0.0


_CYL, _VALVE, _FRIC, _STOP, _LIM = "cylinder.", "valve.", "friction.", "end_stop.", "limits."
HYDRAULICS = Layout("hyd", "HYD", "Hydraulics, one row per cylinder", [
    field("AREA_A", "m²", "piston-side area A_A", _H + _CYL + "bore_diameter",
          value=_vec(_H + _CYL + "bore_diameter", lambda d: 0.25 * math.pi * d**2)),
    field("AREA_B", "m²", "rod-side (annulus) area A_B", _H + _CYL + "bore_diameter",
          _H + _CYL + "rod_diameter", value=lambda c: 0.25 * math.pi * (
              np.asarray(c.hydraulics.cylinder.bore_diameter, dtype=np.float64) ** 2
              - np.asarray(c.hydraulics.cylinder.rod_diameter, dtype=np.float64) ** 2)),
    field("STROKE", "m", "stroke (the caller's: the manipulator geometry owns it)",
          "manipulator.cyl_stroke"),
    _h("VOL_A0", "m³", "dead volume of chamber A incl. hoses, V_A at x = 0",
       _CYL + "dead_volume_a"),
    _h("VOL_B0", "m³", "dead volume of chamber B incl. hoses, V_B at x = stroke",
       _CYL + "dead_volume_b"),
    field("BETA", "Pa", "effective bulk modulus β (oil + hoses)", _H + "bulk_modulus"),
    field("P_SUPPLY", "Pa", "supply pressure p_S", _H + "supply_pressure"),
    field("P_TANK", "Pa", "tank (return) pressure p_T", _H + "tank_pressure"),
    field("K_VALVE", "m³/(s·√Pa)", "orifice gain per edge K = Q_N/√Δp_N",
          _H + _VALVE + "nominal_flow", _H + _VALVE + "nominal_pressure_drop",
          value=lambda c: np.asarray(c.hydraulics.valve.nominal_flow, dtype=np.float64)
          / math.sqrt(c.hydraulics.valve.nominal_pressure_drop)),
    field("P_LAMINAR2", "Pa²", "p_tr², square of the laminar transition pressure",
          _H + _VALVE + "laminar_pressure", value=lambda c: c.hydraulics.valve.laminar_pressure**2),
    _h("LEAK", "m³/(s·Pa)", "internal leakage coefficient C_L (A → B)",
       _CYL + "leakage_coefficient"),
    field("SPOOL_W2", "1/s²", "ω_v², spool natural frequency squared", _H + _VALVE + "bandwidth",
          value=lambda c: _omega(c) ** 2),
    field("SPOOL_2ZW", "1/s", "2 ζ_v ω_v", _H + _VALVE + "bandwidth", _H + _VALVE + "damping",
          value=lambda c: 2.0 * np.asarray(c.hydraulics.valve.damping, dtype=np.float64)
          * _omega(c)),
    _h("F_COULOMB", "N", "Coulomb friction F_C", _FRIC + "coulomb"),
    field("F_STRIBECK", "N", "S·(F_S − F_C), the Stribeck excess (0 when switched off)",
          _H + _FRIC + "static", _H + _FRIC + "coulomb", _H + _FRIC + "stribeck",
          value=_stribeck_excess),
    field("STRIBECK_INV2", "s²/m²", "1/v_st², inverse square of the Stribeck velocity",
          _H + _FRIC + "stribeck_velocity",
          value=_vec(_H + _FRIC + "stribeck_velocity", lambda v: 1.0 / v**2)),
    field("V_SMOOTH2", "m²/s²", "v_ε², smooth-sign velocity squared",
          _H + _FRIC + "smoothing_velocity",
          value=_vec(_H + _FRIC + "smoothing_velocity", lambda v: v**2)),
    _h("VISCOUS", "N·s/m", "viscous friction coefficient b", _FRIC + "viscous"),
    _h("K_STOP", "N/m", "end-stop stiffness", _STOP + "stiffness"),
    _h("C_STOP", "N·s/m", "end-stop damping (fully ramped in)", _STOP + "damping"),
    field("STOP_RAMP_INV", "1/m", "1/δ_c, δ_c the penetration where the stop damping is full",
          _H + _STOP + "damping_ramp", value=lambda c: 1.0 / c.hydraulics.end_stop.damping_ramp),
    field("P_RELIEF", "Pa", "relief (cracking) pressure p_rel", _H + _LIM + "relief_pressure"),
    field("P_FLOOR", "Pa", "anti-cavitation floor p_floor", _H + _LIM + "floor_pressure"),
    _h("G_RELIEF", "m³/(s·Pa)", "relief flow gain G_rel", _LIM + "relief_gain"),
    _h("G_CAV", "m³/(s·Pa)", "anti-cavitation flow gain G_cav", _LIM + "cavitation_gain"),
    field("RAMP_EPS", "Pa", "width ε of the C¹ ramp of relief and anti-cavitation",
          _H + _LIM + "ramp_width"),
    field("RAMP_INV", "1/Pa", "1/ε", _H + _LIM + "ramp_width",
          value=lambda c: 1.0 / c.hydraulics.limits.ramp_width),
    field("P_GUARD_LO", "Pa", "integrator guard, lower: p_floor − band",
          _H + _LIM + "floor_pressure", _H + _LIM + "guard_band",
          value=lambda c: c.hydraulics.limits.floor_pressure - c.hydraulics.limits.guard_band),
    field("P_GUARD_HI", "Pa", "integrator guard, upper: p_rel + band",
          _H + _LIM + "relief_pressure", _H + _LIM + "guard_band",
          value=lambda c: c.hydraulics.limits.relief_pressure + c.hydraulics.limits.guard_band),
    field("FF_DP_MIN", "Pa", "smallest edge drop the feed-forward inverse (22) uses",
          _H + _VALVE + "feedforward_min_drop"),
], rows=3)  # fmt: skip
HYD = HYDRAULICS.index
N_HYD = HYDRAULICS.size


def _check_order(named: Sequence[tuple[str, float]]) -> None:
    """Raise ConfigError unless the named pressures increase strictly."""
    for (lo_name, lo), (hi_name, hi) in itertools.pairwise(named):
        if not lo < hi:
            raise ConfigError(f"{hi_name} = {hi!r} Pa must exceed {lo_name} = {lo!r} Pa")


def pack_hydraulics(config: Config, strokes: Sequence[float]) -> np.ndarray:
    """Packed (3, N_HYD) float64 parameter rows, one per cylinder (:data:`HYDRAULICS`).

    ``strokes`` are the cylinders' strokes in m (the manipulator geometry owns them).
    """
    h = config.hydraulics
    stroke = np.asarray(strokes, dtype=np.float64)
    if stroke.shape != (3,) or not np.all(stroke > 0.0):
        raise ConfigError(f"strokes: expected 3 positive lengths in m, got {strokes!r}")
    if np.any(np.asarray(h.cylinder.rod_diameter) >= np.asarray(h.cylinder.bore_diameter)):
        raise ConfigError(
            "hydraulics.cylinder.rod_diameter: each rod must be thinner than its bore"
        )
    _check_order(
        [
            ("hydraulics.limits.floor_pressure", h.limits.floor_pressure),
            ("hydraulics.tank_pressure", h.tank_pressure),
            ("hydraulics.supply_pressure", h.supply_pressure),
            ("hydraulics.limits.relief_pressure", h.limits.relief_pressure),
        ]
    )
    rows = HYDRAULICS.pack(config)
    rows[:, HYD.STROKE] = stroke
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
        dp_a = row[HYD.P_SUPPLY] - p_a
        dp_b = p_b - row[HYD.P_TANK]
    else:
        dp_a = p_a - row[HYD.P_TANK]
        dp_b = row[HYD.P_SUPPLY] - p_b
    p2 = row[HYD.P_LAMINAR2]
    r_a = math.sqrt(math.sqrt(dp_a * dp_a + p2))
    r_b = math.sqrt(math.sqrt(dp_b * dp_b + p2))
    ks = row[HYD.K_VALVE] * sc / (r_a * r_b)  # one division for both edges
    return ks * dp_a * r_b, -ks * dp_b * r_a


@kernel
def _ramp(excess: float, eps: float, inv_eps: float) -> float:
    """C¹ ramp: 0 below 0, excess²/(2ε) up to ε, excess − ε/2 above."""
    e = min(max(excess, 0.0), eps)
    return e * (excess - 0.5 * e) * inv_eps


@kernel
def _limit_flow(p: float, row: np.ndarray) -> float:
    """Net flow into a chamber from its anti-cavitation and relief valves, m³/s."""
    eps, inv = row[HYD.RAMP_EPS], row[HYD.RAMP_INV]
    cav = _ramp(row[HYD.P_FLOOR] - p, eps, inv)
    return row[HYD.G_CAV] * cav - row[HYD.G_RELIEF] * _ramp(p - row[HYD.P_RELIEF], eps, inv)


@kernel
def chamber_flows(p_a: float, p_b: float, s: float, row: np.ndarray) -> tuple[float, float]:
    """Net oil flows (q_A, q_B) in m³/s into chambers A and B, piston displacement excluded.

    Valve flows (20)-(21), internal leakage A → B, relief and anti-cavitation flows; the
    pressure build-up is ṗ_A = β/V_A (q_A − A_A ẋ), ṗ_B = β/V_B (q_B + A_B ẋ).
    """
    q_a, q_b = valve_flows(p_a, p_b, s, row)
    leak = row[HYD.LEAK] * (p_a - p_b)
    return q_a - leak + _limit_flow(p_a, row), q_b + leak + _limit_flow(p_b, row)


@kernel
def friction_force(xd: float, row: np.ndarray) -> float:
    """Smoothed Coulomb + viscous friction (optional Stribeck peak), N, opposing ẋ."""
    xd2 = xd * xd
    level = row[HYD.F_COULOMB]
    if row[HYD.F_STRIBECK] != 0.0:  # a parameter switch: perfectly predicted
        level += row[HYD.F_STRIBECK] / (1.0 + xd2 * row[HYD.STRIBECK_INV2])
    return level * xd / math.sqrt(xd2 + row[HYD.V_SMOOTH2]) + row[HYD.VISCOUS] * xd


@kernel
def end_stop_force(x: float, xd: float, row: np.ndarray) -> float:
    """One-sided spring-damper end stops at x = 0 and x = stroke, N (positive pushes longer).

    The damping ramps in over the first δ_c of penetration (force continuous at contact) and
    each stop's force is clipped at zero, so a stop only pushes (no sticking).
    """
    k, c, inv = row[HYD.K_STOP], row[HYD.C_STOP], row[HYD.STOP_RAMP_INV]
    low = max(-x, 0.0)
    high = max(x - row[HYD.STROKE], 0.0)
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
    a_a, a_b = row[HYD.AREA_A], row[HYD.AREA_B]
    q_a, q_b = chamber_flows(p_a, p_b, s, row)
    v_a = row[HYD.VOL_A0] + a_a * x
    v_b = row[HYD.VOL_B0] + a_b * (row[HYD.STROKE] - x)
    scale = row[HYD.BETA] / (v_a * v_b)  # one division for both chambers
    dp_a = (q_a - a_a * xd) * v_b * scale
    dp_b = (q_b + a_b * xd) * v_a * scale
    force = p_a * a_a - p_b * a_b - friction_force(xd, row) + end_stop_force(x, xd, row)
    return dp_a, dp_b, force


@kernel
def clip_command(u: float) -> float:
    """A valve command clipped to the spool's range [-1, 1] (what the spool moves towards)."""
    return min(max(u, -1.0), 1.0)


@kernel
def spool_rates(s: float, sd: float, u_cmd: float, row: np.ndarray) -> tuple[float, float]:
    """Spool dynamics (ṡ, s̈): second order towards the command clipped to ±1."""
    return sd, row[HYD.SPOOL_W2] * (clip_command(u_cmd) - s) - row[HYD.SPOOL_2ZW] * sd



@kernel
def clamp_pressure(p: float, row: np.ndarray) -> float:
    """Integrator guard after each step: p clipped to [p_floor − band, p_rel + band], Pa."""
    return min(max(p, row[HYD.P_GUARD_LO]), row[HYD.P_GUARD_HI])


@kernel
def valve_opening_for_speed(v: float, p_a: float, row: np.ndarray, at: int = 0) -> float:
    """Feed-forward spool opening for piston speed v at measured p_A, eq (22) (unclipped).

    u = A_A v / Q_N · √(Δp_N/Δp), Δp from (21): p_S − p_A for v ≥ 0, p_A − p_T for v < 0,
    guarded from below by HYD.FF_DP_MIN so u stays finite as Δp → 0 (and when it reverses).
    The cylinder's hydraulics row starts at ``row[at]`` (a row inside a longer one).
    """
    if v >= 0.0:
        dp = row[at + HYD.P_SUPPLY] - p_a
    else:
        dp = p_a - row[at + HYD.P_TANK]
    return (
        row[at + HYD.AREA_A]
        * v
        / (row[at + HYD.K_VALVE] * math.sqrt(max(dp, row[at + HYD.FF_DP_MIN])))
    )


def steady_motion(u: float, force: float, row: np.ndarray) -> tuple[float, float, float]:
    """Closed-form steady motion (v in m/s, p_A, p_B in Pa) at spool opening u ∈ [−1, 1].

    Both open edges in series with the load balance p_A A_A − p_B A_B = force (the force the
    pressures hold: external load plus friction), sharp-edged law (20)-(21), no leakage.
    With α = A_B/A_A: u ≥ 0 gives p_B − p_T = α² (p_S − p_A), u < 0 gives
    p_S − p_B = α² (p_A − p_T). ``steady_motion(0.0, F, row)`` gives the holding pressures
    (the limit of slow extension), e.g. initial pressures for a pose.
    """
    a_a, a_b = row[HYD.AREA_A], row[HYD.AREA_B]
    p_s, p_t, k = row[HYD.P_SUPPLY], row[HYD.P_TANK], row[HYD.K_VALVE]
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
    v_a = row[HYD.VOL_A0] + row[HYD.AREA_A] * x
    v_b = row[HYD.VOL_B0] + row[HYD.AREA_B] * (row[HYD.STROKE] - x)
    return row[HYD.BETA] * (row[HYD.AREA_A] ** 2 / v_a + row[HYD.AREA_B] ** 2 / v_b)


def eigenvalue_bounds(row: np.ndarray, mass: float) -> dict[str, float]:
    """Upper estimates of |λ| in 1/s of each fast mode for one cylinder (module docstring).

    ``mass`` is the smallest mass reflected to the cylinder; multiply by dt_phys for the
    explicit-stability margin (the project keeps every product below 2).
    """
    beta, v_min = row[HYD.BETA], min(row[HYD.VOL_A0], row[HYD.VOL_B0])
    omega2, two_zw = row[HYD.SPOOL_W2], row[HYD.SPOOL_2ZW]
    zeta = two_zw / (2.0 * math.sqrt(omega2))
    spool = math.sqrt(omega2) * (zeta + math.sqrt(max(zeta * zeta - 1.0, 0.0)))
    slope = row[HYD.K_VALVE] / math.sqrt(math.sqrt(row[HYD.P_LAMINAR2]))
    relief = max(row[HYD.G_RELIEF], row[HYD.G_CAV])
    chamber = beta / v_min * (slope + relief + 2.0 * row[HYD.LEAK])
    k_oil = beta * (row[HYD.AREA_A] ** 2 / row[HYD.VOL_A0]
                    + row[HYD.AREA_B] ** 2 / row[HYD.VOL_B0])  # fmt: skip
    c_fric = ((row[HYD.F_COULOMB] + row[HYD.F_STRIBECK]) / math.sqrt(row[HYD.V_SMOOTH2])
              + row[HYD.VISCOUS])  # fmt: skip
    bounds = {
        "spool": spool,
        "chamber": chamber,
        "oil_spring": math.sqrt(k_oil / mass),
        "end_stop": max(
            math.sqrt((row[HYD.K_STOP] + k_oil) / mass), (row[HYD.C_STOP] + c_fric) / mass
        ),
        "friction": c_fric / mass,
    }
    return {name: float(value) for name, value in bounds.items()}


def fastest_mode(row: np.ndarray, mass: float) -> tuple[str, float]:
    """The fast mode of :func:`eigenvalue_bounds` with the largest |λ| (1/s), and its name."""
    return max(eigenvalue_bounds(row, mass).items(), key=lambda kv: kv[1])
