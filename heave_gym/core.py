"""The compiled core: plant state layout, right-hand side and the integrator.

Everything here is a numba kernel in gymnax style: arrays and packed parameters in, arrays
out (in place), no globals but index constants, a leading batch dimension. One call advances
every environment of a batch by a whole number of controller ticks with no Python in between,
each tick by classical RK4 steps: sized per tick from an embedded error estimate (the
default, :func:`adaptive_tick`), or ``n_sub`` fixed ones (:func:`rk4_tick`). The one state
outside the arrays is each environment's sensor-noise ``numpy.random.Generator``: the closed
loop draws from it through its pointers (:func:`heave_gym.sensors.rng_pointers`) and so
advances it in place, as ``rng.standard_normal`` would (inside the parallel call, with no
serial refill before it).

Plant state ``x`` (one row per environment, float64): :data:`STATE`, indices ``X.*`` (the
joint positions and velocities, both chambers' pressures, the spools' positions and
velocities; table in docs/design.md, "Packed rows"). The tick log is :data:`LOG_ROW`, the adaptive
stepper's own state (its next step, its counts) :data:`STEPPER`.

Base motion enters as a table of ``(h, ḣ, ḧ, φ, φ̇, φ̈)`` at the controller ticks (from
:mod:`heave_gym.waves`); inside a tick the integrator evaluates it by quintic Hermite
interpolation of (value, rate, acceleration) at both ends, which is exact to O((ωΔt)⁶).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import prange

from heave_gym import faults
from heave_gym._jit import borrow, entry, entry_parallel, ir_kernel, keep_alive, kernel, tick
from heave_gym.controller import global_tool_position
from heave_gym.controllers import RP, as_controller
from heave_gym.dynamics import base_frame_acceleration, cylinder_geometry, mass_bias_terms
from heave_gym.hydraulics import HYD, clamp_pressure, clip_command, cylinder_rates, spool_rates
from heave_gym.kinematics import MECH, tool_position_kernel
from heave_gym.layout import Layout, field
from heave_gym.sensors import N_NOISE, N_Y, bit_generator, draw_noise, measure
from heave_gym.waves import StreamArrays, member_table

STATE = Layout("x", "X", "Plant state", [
    field("Q", "rad, rad, m", "joint positions q1, q2, q3", size=3, label="q"),
    field("QD", "rad/s, rad/s, m/s", "joint velocities", size=3, label="qd"),
    field("PA", "Pa", "piston-side chamber pressures", size=3, label="pA"),
    field("PB", "Pa", "rod-side chamber pressures", size=3, label="pB"),
    field("S", "1", "valve spool positions (normalised)", size=3, label="spool"),
    field("SD", "1/s", "valve spool velocities", size=3, label="spool_rate"),
])  # fmt: skip
X = STATE.index
NX = STATE.size

STEPPER = Layout("st", "ST", "Stepper state (one row per environment)", [
    field("H", "s", "the step the adaptive stepper tries next (its last estimate)"),
    field("STEPS", "1", "physics steps taken since the episode's start"),
    field("REJECTED", "1", "steps tried and rejected: error estimate above the tolerance"),
    field("EVENTS", "1", "steps cut short to land on an end-stop contact or release"),
    field("FRESH", "1", "1 when K is the right-hand side at the current state, else 0"),
    field("U", "1", "the valve commands K was evaluated with", size=3),
    field("XP", "m", "the piston positions at the state K was evaluated at", size=3),
    field("XS", "x", "the state K was evaluated at (K is used only while x equals it)",
          size=NX),
    field("K", "x/s", "the right-hand side there (first same as last)", size=NX),
])  # fmt: skip
ST = STEPPER.index
N_ST = STEPPER.size
#: an end-stop contact is located when the step that crosses it ends within this
#: penetration of the stop (or is the smallest step), m
EVENT_TOL = 1.0e-6


@ir_kernel
def hermite5(
    s: float, span: float, f0: float, d0: float, a0: float, f1: float, d1: float, a1: float
) -> tuple[float, float, float]:
    """Quintic Hermite interpolant on [0, span] at fraction ``s``: value, rate, acceleration."""
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5
    h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    h3 = 0.5 * s3 - s4 + 0.5 * s5
    h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    g0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4
    g1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
    g2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
    g3 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
    g4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
    k0 = -60.0 * s + 180.0 * s2 - 120.0 * s3
    k1 = -36.0 * s + 96.0 * s2 - 60.0 * s3
    k2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
    k3 = 3.0 * s - 12.0 * s2 + 10.0 * s3
    k4 = -24.0 * s + 84.0 * s2 - 60.0 * s3
    sp2 = span * span
    df = f1 - f0
    f = f0 + (1.0 - h0) * df + span * (h1 * d0 + h4 * d1) + sp2 * (h2 * a0 + h3 * a1)
    fd = -g0 * df / span + g1 * d0 + g4 * d1 + span * (g2 * a0 + g3 * a1)
    fdd = -k0 * df / sp2 + (k1 * d0 + k4 * d1) / span + k2 * a0 + k3 * a1
    return f, fd, fdd


@ir_kernel
def base_at(table: np.ndarray, k: int, s: float, dt_ctrl: float, out: np.ndarray) -> None:
    """Base motion ``out[6]`` at fraction ``s`` of tick ``k`` of a tick table ``(n+1, 6)``."""
    for j in (0, 3):
        f, fd, fdd = hermite5(
            s,
            dt_ctrl,
            table[k, j],
            table[k, j + 1],
            table[k, j + 2],
            table[k + 1, j],
            table[k + 1, j + 1],
            table[k + 1, j + 2],
        )
        out[j] = f
        out[j + 1] = fd
        out[j + 2] = fdd


@ir_kernel
def solve_sym3(
    m00: float,
    m01: float,
    m02: float,
    m11: float,
    m12: float,
    m22: float,
    r0: float,
    r1: float,
    r2: float,
) -> tuple[float, float, float]:
    """Solve M x = r for a symmetric 3x3 M (upper triangle given) by the adjugate; M is SPD
    and well conditioned here. (Symmetry makes the adjugate symmetric, exactly in floating
    point too: a·b = b·a.)"""
    c00 = m11 * m22 - m12 * m12
    c01 = m12 * m02 - m01 * m22
    c02 = m01 * m12 - m11 * m02
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    inv_det = 1.0 / (m00 * c00 + m01 * c01 + m02 * c02)
    return (
        (c00 * r0 + c01 * r1 + c02 * r2) * inv_det,
        (c01 * r0 + c11 * r1 + c12 * r2) * inv_det,
        (c02 * r0 + c12 * r1 + c22 * r2) * inv_det,
    )


class Workspace(NamedTuple):
    """Scratch arrays of one environment: views of one allocation per call, never one inside
    the loop (and used there borrowed: :func:`heave_gym._jit.borrow`)."""

    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    k5: np.ndarray  # the adaptive step's right-hand side at its end
    xt: np.ndarray
    xn: np.ndarray  # the adaptive step's end, until accepted
    w: np.ndarray  # inverse error scales of the state's entries
    base: np.ndarray
    base_mid: np.ndarray
    base_end: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    xp: np.ndarray  # piston positions at the last right-hand side's state
    xp0: np.ndarray  # piston positions at the adaptive step's start


#: the entries of a :class:`Workspace`: eight state vectors, three base samples, four triples
WORKSPACE_SIZE = 8 * NX + 3 * 6 + 4 * 3


@ir_kernel
def workspace(buf: np.ndarray) -> Workspace:
    """A :class:`Workspace` of views into ``buf`` (at least :data:`WORKSPACE_SIZE` entries,
    from its start): one allocation per call rather than one per array."""
    o = 8 * NX
    return Workspace(
        buf[0:NX], buf[NX : 2 * NX], buf[2 * NX : 3 * NX], buf[3 * NX : 4 * NX],
        buf[4 * NX : 5 * NX], buf[5 * NX : 6 * NX], buf[6 * NX : 7 * NX], buf[7 * NX : o],
        buf[o : o + 6], buf[o + 6 : o + 12], buf[o + 12 : o + 18], buf[o + 18 : o + 21],
        buf[o + 21 : o + 24], buf[o + 24 : o + 27], buf[o + 27 : o + 30],
    )  # fmt: skip


@ir_kernel
def _cylinder(
    i: int, x: np.ndarray, u: float, length: float, lever: float, mech: np.ndarray, row: np.ndarray
) -> tuple[float, float, float, float, float]:
    """Cylinder ``i`` of length l_i and lever C_ii: (ṗ_A, ṗ_B, joint torque C_ii F, ṡ, s̈)."""
    xp = length - mech[MECH.L_CLOSED + i]
    xpd = lever * x[X.QD + i]
    dpa, dpb, force = cylinder_rates(xp, xpd, x[X.PA + i], x[X.PB + i], x[X.S + i], row)
    ds, dsd = spool_rates(x[X.S + i], x[X.SD + i], u, row)
    return dpa, dpb, lever * force, ds, dsd


@ir_kernel
def plant_rhs(
    x: np.ndarray,
    base: np.ndarray,
    felt: tuple[float, float],
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    dx: np.ndarray,
    xp: np.ndarray,
) -> None:
    """Time derivative ``dx`` of the plant state ``x`` for valve commands ``u[3]``, and the
    piston positions x_i = l_i − l_closed,i in ``xp[3]`` (the end stops' event functions).

    Joint torques τ = C(q)ᵀ F (18) from the piston forces, then M(q) q̈ = τ − b(q, q̇, base).
    ``felt`` is :func:`heave_gym.dynamics.base_frame_acceleration` of ``base``; ``hyd`` holds
    the three cylinders' parameter rows. Scalars throughout (no scratch array between the
    parts: nothing for the compiler to reload), ``dx`` written once at the end.
    """
    q1, q2, q3 = x[X.Q], x[X.Q + 1], x[X.Q + 2]
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c12, s12 = math.cos(q1 - q2), math.sin(q1 - q2)
    l1, l2, l3, k1, k2, k3 = cylinder_geometry(c1, s1, c2, s2, q3, mech)
    a1, b1, t1, d1, e1 = _cylinder(0, x, u[0], l1, k1, mech, hyd[0])
    a2, b2, t2, d2, e2 = _cylinder(1, x, u[1], l2, k2, mech, hyd[1])
    a3, b3, t3, d3, e3 = _cylinder(2, x, u[2], l3, k3, mech, hyd[2])
    qd1, qd2, qd3 = x[X.QD], x[X.QD + 1], x[X.QD + 2]
    m11, m12, m13, m22, m33, f1, f2, f3 = mass_bias_terms(
        c1, s1, c12, s12, q3, qd1, qd2, qd3, base, felt, mech
    )
    qdd1, qdd2, qdd3 = solve_sym3(m11, m12, m13, m22, 0.0, m33, t1 - f1, t2 - f2, t3 - f3)
    dx[X.Q], dx[X.Q + 1], dx[X.Q + 2] = qd1, qd2, qd3
    dx[X.QD], dx[X.QD + 1], dx[X.QD + 2] = qdd1, qdd2, qdd3
    dx[X.PA], dx[X.PA + 1], dx[X.PA + 2] = a1, a2, a3
    dx[X.PB], dx[X.PB + 1], dx[X.PB + 2] = b1, b2, b3
    dx[X.S], dx[X.S + 1], dx[X.S + 2] = d1, d2, d3
    dx[X.SD], dx[X.SD + 1], dx[X.SD + 2] = e1, e2, e3
    xp[0] = l1 - mech[MECH.L_CLOSED]
    xp[1] = l2 - mech[MECH.L_CLOSED + 1]
    xp[2] = l3 - mech[MECH.L_CLOSED + 2]


def rhs(
    x: np.ndarray, base: np.ndarray, u: np.ndarray, mech: np.ndarray, hyd: np.ndarray
) -> np.ndarray:
    """Python-callable :func:`plant_rhs` for one environment (reference solvers, tests)."""
    dx = np.empty(NX)
    base = np.asarray(base, dtype=np.float64)
    plant_rhs(
        np.ascontiguousarray(x, dtype=np.float64),
        base,
        base_frame_acceleration(base, mech),
        np.asarray(u, dtype=np.float64),
        mech,
        (hyd[0], hyd[1], hyd[2]),
        dx,
        np.empty(3),
    )
    return dx


@ir_kernel
def guard_pressures(x: np.ndarray, hyd: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """Pressure guard after each full step (:func:`heave_gym.hydraulics.clamp_pressure`)."""
    for i, row in enumerate(hyd):
        x[X.PA + i] = clamp_pressure(x[X.PA + i], row)
        x[X.PB + i] = clamp_pressure(x[X.PB + i], row)


@tick
def rk4_tick(
    x: np.ndarray,
    table: np.ndarray,
    k: int,
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt_ctrl: float,
    n_sub: int,
    ws: Workspace,
) -> None:
    """Advance ``x`` in place over controller tick ``k`` by ``n_sub`` classical RK4 steps.

    The base is sampled at the steps' ends and midpoints only (a step starts where the
    previous one ended; stages 2 and 3 share the midpoint), with its felt acceleration.
    """
    k1, k2, k3, k4, xt = ws.k1, ws.k2, ws.k3, ws.k4, ws.xt
    b, bm = ws.base, ws.base_mid  # b: the current step's start, then its end
    h = dt_ctrl / n_sub
    base_at(table, k, 0.0, dt_ctrl, b)
    fb = base_frame_acceleration(b, mech)
    for j in range(n_sub):
        s0 = j / n_sub
        plant_rhs(x, b, fb, u, mech, hyd, k1, ws.xp)
        for i in range(NX):
            xt[i] = x[i] + 0.5 * h * k1[i]
        base_at(table, k, s0 + 0.5 / n_sub, dt_ctrl, bm)
        fm = base_frame_acceleration(bm, mech)
        plant_rhs(xt, bm, fm, u, mech, hyd, k2, ws.xp)
        for i in range(NX):
            xt[i] = x[i] + 0.5 * h * k2[i]
        plant_rhs(xt, bm, fm, u, mech, hyd, k3, ws.xp)
        for i in range(NX):
            xt[i] = x[i] + h * k3[i]
        base_at(table, k, (j + 1.0) / n_sub, dt_ctrl, b)
        fb = base_frame_acceleration(b, mech)
        plant_rhs(xt, b, fb, u, mech, hyd, k4, ws.xp)
        for i in range(NX):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        guard_pressures(x, hyd)


@ir_kernel
def _start_derivative(
    x: np.ndarray,
    st: np.ndarray,
    table: np.ndarray,
    k: int,
    dt_ctrl: float,
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    ws: Workspace,
) -> None:
    """The right-hand side at the tick's start into ``ws.k1`` and the piston positions into
    ``ws.xp0``: the last step's end derivative (first same as last) when it was taken at this
    state and the rows have not changed, with the spool accelerations moved to the new
    commands (the only part of the right-hand side u enters, linearly:
    s̈ = ω_v² (clip(u) − s) − 2ζ_v ω_v ṡ); else evaluated, with the base at the start of
    tick ``k`` of ``table``."""
    fresh = st[ST.FRESH] > 0.0
    if fresh:
        for i in range(NX):
            if x[i] != st[ST.XS + i]:
                fresh = False
                break
    if fresh:
        for i in range(NX):
            ws.k1[i] = st[ST.K + i]
        for i in range(3):
            du = clip_command(u[i]) - clip_command(st[ST.U + i])
            ws.k1[X.SD + i] += hyd[i][HYD.SPOOL_W2] * du
            ws.xp0[i] = st[ST.XP + i]
    else:
        b = ws.base
        base_at(table, k, 0.0, dt_ctrl, b)
        plant_rhs(x, b, base_frame_acceleration(b, mech), u, mech, hyd, ws.k1, ws.xp0)


@ir_kernel
def error_weights(
    tol: float, tol_p: float, hyd: tuple[np.ndarray, np.ndarray, np.ndarray], w: np.ndarray
) -> None:
    """Inverse error scales ``w`` of the adaptive step (:func:`adaptive_tick`): the local
    error allowed per step is ``tol_p`` Pa in each pressure and ``tol`` times 1 rad or 1 m
    (q), 1 rad/s or 1 m/s (q̇), the spool stroke (s) and ω_v times it (ṡ)."""
    for i in range(3):
        w[X.Q + i] = w[X.QD + i] = w[X.S + i] = 1.0 / tol
        w[X.PA + i] = w[X.PB + i] = 1.0 / tol_p
        w[X.SD + i] = 1.0 / (tol * math.sqrt(hyd[i][HYD.SPOOL_W2]))


@ir_kernel
def _stop_crossing(xp0: np.ndarray, xp1: np.ndarray, hyd: tuple) -> float:
    """The fraction θ ∈ [0, 1) of a step at which a piston first meets or leaves an end stop
    (x = 0, x = stroke), by the secant of its position; 2 when none does, or when the step
    ends within :data:`EVENT_TOL` of the stop it crosses (located)."""
    theta = 2.0
    for i in range(3):
        stroke = hyd[i][HYD.STROKE]
        for j in range(2):
            g0 = -xp0[i] if j == 0 else xp0[i] - stroke  # penetration, > 0 in contact
            g1 = -xp1[i] if j == 0 else xp1[i] - stroke
            if (g0 > 0.0) != (g1 > 0.0) and abs(g1) > EVENT_TOL:
                theta = min(theta, g0 / (g0 - g1))
    return theta


@ir_kernel
def _trial_step(
    x: np.ndarray,
    table: np.ndarray,
    k: int,
    s0: float,
    s1: float,
    hs: float,
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt_ctrl: float,
    ws: Workspace,
) -> float:
    """One RK4 step of ``hs`` from ``x`` (its derivative in ``ws.k1``) over fractions
    [s0, s1] of tick ``k``: the end state (pressure-guarded) into ``ws.xn``, the right-hand
    side there into ``ws.k5``, its piston positions into ``ws.xp``; returns the weighted
    error estimate max_i |h/6 (k4 − k5)|_i w_i."""
    k1, k2, k3, k4, k5, xt, xn, w = ws.k1, ws.k2, ws.k3, ws.k4, ws.k5, ws.xt, ws.xn, ws.w
    bm, be, xp = ws.base_mid, ws.base_end, ws.xp
    for i in range(NX):
        xt[i] = x[i] + 0.5 * hs * k1[i]
    base_at(table, k, 0.5 * (s0 + s1), dt_ctrl, bm)
    fm = base_frame_acceleration(bm, mech)
    plant_rhs(xt, bm, fm, u, mech, hyd, k2, xp)
    for i in range(NX):
        xt[i] = x[i] + 0.5 * hs * k2[i]
    plant_rhs(xt, bm, fm, u, mech, hyd, k3, xp)
    for i in range(NX):
        xt[i] = x[i] + hs * k3[i]
    base_at(table, k, s1, dt_ctrl, be)
    fe = base_frame_acceleration(be, mech)
    plant_rhs(xt, be, fe, u, mech, hyd, k4, xp)
    for i in range(NX):
        xn[i] = x[i] + hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    guard_pressures(xn, hyd)
    plant_rhs(xn, be, fe, u, mech, hyd, k5, xp)
    err = 0.0
    for i in range(NX):
        err = max(err, abs(hs / 6.0 * (k4[i] - k5[i])) * w[i])
    return err


@ir_kernel
def _step_length(t: float, h: float, cut: float, dt_ctrl: float) -> float:
    """The next step's length at ``t`` into the tick: ``cut`` when a contact is being
    located, else ``h``, stretched to land on the tick's end or split in two equal steps
    rather than leave a sliver."""
    if cut > 0.0:
        return cut
    rest = dt_ctrl - t
    if h >= rest * (1.0 - 1e-12):
        return rest
    if 2.0 * h > rest:
        return 0.5 * rest
    return h


@ir_kernel
def _factor(err: float) -> float:
    """Step-size factor for a weighted error estimate ``err`` (the estimate is of a third-
    order solution: error ∝ h⁴), with a safety of 0.9, between 0.2 and 5."""
    return 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**-0.25))


@ir_kernel
def _keep(st: np.ndarray, x: np.ndarray, h: float, u: np.ndarray, ws: Workspace) -> None:
    """Store the next step and the derivative at ``x`` for the next tick (:data:`STEPPER`)."""
    st[ST.H] = h
    st[ST.FRESH] = 1.0
    for i in range(NX):
        st[ST.XS + i] = x[i]
        st[ST.K + i] = ws.k1[i]
    for i in range(3):
        st[ST.U + i] = u[i]
        st[ST.XP + i] = ws.xp0[i]


@tick
def adaptive_tick(
    x: np.ndarray,
    st: np.ndarray,
    table: np.ndarray,
    k: int,
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt_ctrl: float,
    h_max: float,
    h_min: float,
    ws: Workspace,
) -> None:
    """Advance ``x`` in place over controller tick ``k`` by RK4 steps sized to a tolerance.

    Each step is classical RK4 (the stages of :func:`rk4_tick`) plus the right-hand side k5
    at its end, which is the next step's k1 (first same as last, across ticks too:
    :func:`_start_derivative`). The same stages give a third-order solution
    x + h/6 (k1 + 2k2 + 2k3 + k5), so e = h/6 (k4 − k5) estimates the local error; a step is
    accepted when max_i |e_i| w_i ≤ 1 (``ws.w``: :func:`error_weights`) or it is ``h_min``
    long, and the next one is h · :func:`_factor`, at most ``h_max``. The steps land on the
    tick's end (the commands change there), and a step in which a piston meets or leaves an
    end stop is cut back by the secant of its position until it ends within
    :data:`EVENT_TOL` of the stop (the contact force has a kink there, which a step across it
    would resolve only to first order). ``st``: the :data:`STEPPER` row, which carries the
    next step and the end derivative from tick to tick and counts the steps.
    """
    _start_derivative(x, st, table, k, dt_ctrl, u, mech, hyd, ws)
    t, h, cut = 0.0, min(max(st[ST.H], h_min), h_max), 0.0
    for _ in range(4 * int(dt_ctrl / h_min) + 16):  # a bound no finite run reaches
        hs = _step_length(t, h, cut, dt_ctrl)
        last = t + hs >= dt_ctrl * (1.0 - 1e-12)
        s1 = 1.0 if last else (t + hs) / dt_ctrl
        err = _trial_step(x, table, k, t / dt_ctrl, s1, hs, u, mech, hyd, dt_ctrl, ws)
        if not err <= 1.0e300:  # not finite: hand the state on, the caller stops the run
            for i in range(NX):
                x[i] = ws.xn[i]
            break
        smallest = hs <= h_min * (1.0 + 1e-9)
        if err > 1.0 and not smallest:
            st[ST.REJECTED] += 1.0
            h, cut = hs * _factor(err), 0.0
            continue
        theta = _stop_crossing(ws.xp0, ws.xp, hyd)
        if theta < 1.0 and not smallest:
            st[ST.EVENTS] += 1.0
            cut = max(theta * hs, h_min)
            continue
        for i in range(NX):
            x[i] = ws.xn[i]
            ws.k1[i] = ws.k5[i]
        for i in range(3):
            ws.xp0[i] = ws.xp[i]
        st[ST.STEPS] += 1.0
        t += hs
        # a step shortened to land (on the tick's end, a contact) keeps the longer estimate
        h = min(hs * _factor(err) if hs >= h else max(h, hs * _factor(err)), h_max)
        cut = 0.0
        if last:
            break
    _keep(st, x, h, u, ws)


class StepParams(NamedTuple):
    """How the physics steps are sized (scalars, part of the entry points' bundles)."""

    n_sub: int  # dt_ctrl / dt_phys; adaptive: the largest step is dt_ctrl / n_sub
    dt_min: float  # s, adaptive: the smallest step
    tolerance: float  # adaptive: the local error tolerance (:func:`error_weights`); 0: fixed
    pressure_tolerance: float  # Pa, adaptive: the pressures' local error tolerance
    #: adaptive: None; fixed: the RK4 steps per tick (``n_sub``). A type tells the two apart,
    #: so that numba compiles the fixed steps only for a loop that takes them (:func:`physics_tick`)
    fixed: int | None


@tick
def physics_tick(
    x: np.ndarray,
    st: np.ndarray,
    table: np.ndarray,
    k: int,
    u: np.ndarray,
    mech: np.ndarray,
    hyd: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt_ctrl: float,
    n_sub: int,
    dt_min: float,
    fixed: int | None,
    ws: Workspace,
) -> None:
    """Controller tick ``k``'s physics: :func:`adaptive_tick` (its error weights in ``ws.w``,
    :func:`error_weights`), or ``fixed`` steps of :func:`rk4_tick` (:class:`StepParams`);
    ``st`` (the :data:`STEPPER` row) counts them. With ``fixed`` None numba prunes the other
    branch by the argument's type: the adaptive loop, the default, compiles no fixed
    stepper."""
    if fixed is None:
        adaptive_tick(x, st, table, k, u, mech, hyd, dt_ctrl, dt_ctrl / n_sub, dt_min, ws)
    else:
        rk4_tick(x, table, k, u, mech, hyd, dt_ctrl, fixed, ws)
        st[ST.STEPS] += fixed


class PlantParams(NamedTuple):
    """The plant's parameter rows, one per environment, and its rates: an argument bundle of
    the open-loop entry points (passed as a plain tuple, see :mod:`heave_gym._jit`)."""

    mech: np.ndarray  # (N, MECH_SIZE)
    hyd: np.ndarray  # (N, 3, N_HYD)
    dt_ctrl: float  # s, the controller tick
    n_sub: int  # :class:`StepParams`
    dt_min: float
    tolerance: float
    pressure_tolerance: float
    fixed: int | None


@entry
def _advance_one(
    e: int, x: np.ndarray, st: np.ndarray, tables: np.ndarray, u: np.ndarray, plant: tuple
) -> None:
    p, x, st, tables, u = borrow((PlantParams(*plant), x, st, tables, u))  # heave_gym._jit
    owned = np.empty(WORKSPACE_SIZE + 3)  # the call's work arrays, in one
    buf = borrow(owned)
    ws, uk = workspace(buf), buf[WORKSPACE_SIZE:]
    xe, se, table, ue, mech, hyd = x[e], st[e], tables[e], u[e], p.mech[e], p.hyd[e]
    rows = (hyd[0], hyd[1], hyd[2])
    if p.tolerance > 0.0:
        error_weights(p.tolerance, p.pressure_tolerance, rows, ws.w)
    for k in range(ue.shape[0]):
        for i in range(3):
            uk[i] = ue[k, i]
        physics_tick(xe, se, table, k, uk, mech, rows, p.dt_ctrl, p.n_sub, p.dt_min,
                     p.fixed, ws)  # fmt: skip
    keep_alive(owned)


@entry
def advance_open_loop(
    x: np.ndarray, st: np.ndarray, tables: np.ndarray, u: np.ndarray, plant: tuple
) -> None:
    """Advance a batch in place over ``n = u.shape[1]`` ticks with given valve commands.

    Shapes: x (N, 18); st (N, N_ST) the :data:`STEPPER` rows; tables (N, n+1, 6); u (N, n, 3);
    ``plant`` a :class:`PlantParams`.
    """
    for e in range(x.shape[0]):
        _advance_one(e, x, st, tables, u, plant)


@entry_parallel
def advance_open_loop_parallel(
    x: np.ndarray, st: np.ndarray, tables: np.ndarray, u: np.ndarray, plant: tuple
) -> None:
    """:func:`advance_open_loop` with the batch spread over threads (the same numbers)."""
    for e in prange(x.shape[0]):  # prange's index is unsigned: int64 keeps one signature
        _advance_one(np.int64(e), x, st, tables, u, plant)


# --- closed loop: sensors → controller → valves, every controller tick -----------------------

LOG_ROW = Layout("log", "LOG", "Tick log (one row per controller tick)", [
    field("E", "m", "true global tool-point error X_T − X at the tick's end", size=2,
          label=("e_x", "e_y")),
    field("U", "1", "valve commands before the clip", size=3, label="u"),
    field("Q", "rad, rad, m", "joint positions at the tick's end", size=3, label="q"),
])  # fmt: skip
LOG = LOG_ROW.index
N_LOG = LOG_ROW.size
LOG_NAMES = LOG_ROW.labels()


class Loop(NamedTuple):
    """Scratch arrays of the closed loop of one environment (beside :class:`Workspace`)."""

    y: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    z: np.ndarray
    u: np.ndarray  # the valve commands the controller writes


#: the entries of a :class:`Loop`
LOOP_SIZE = N_Y + 3 + 3 + N_NOISE + 3


@ir_kernel
def loop_scratch(buf: np.ndarray) -> Loop:
    """A :class:`Loop` of views into ``buf`` (at least :data:`LOOP_SIZE` entries)."""
    o = N_Y + 6
    return Loop(buf[0:N_Y], buf[N_Y : N_Y + 3], buf[N_Y + 3 : o], buf[o : o + N_NOISE],
                buf[o + N_NOISE : o + N_NOISE + 3])  # fmt: skip


@tick
def _log_tick(
    x: np.ndarray,
    table: np.ndarray,
    k: int,
    cs: np.ndarray,
    target: np.ndarray,
    mech: np.ndarray,
    q: np.ndarray,
    log: np.ndarray,
) -> None:
    """Row k of the log: the true global tool-point error X_T − X(t_{k+1}), the unclipped
    commands the controller reports and q (q: scratch)."""
    for i in range(3):
        log[k, LOG.U + i] = cs[RP.U + i]
        log[k, LOG.Q + i] = q[i] = x[X.Q + i]
    xb, yb = tool_position_kernel(q, mech)
    gx, gy = global_tool_position(xb, yb, table[k + 1, 0], table[k + 1, 3], mech[MECH.E])
    log[k, LOG.E] = target[0] - gx
    log[k, LOG.E + 1] = target[1] - gy


@ir_kernel
def finite(x: np.ndarray) -> bool:
    """All entries finite (a loop: no temporary array in the tick loop)."""
    acc = 0.0
    for v in x:
        acc += v * 0.0  # inf * 0 and nan * 0 are nan
    return acc == 0.0


class LoopState(NamedTuple):
    """What the closed loop advances in place, one row per environment (an argument bundle,
    passed as a plain tuple: :mod:`heave_gym._jit`)."""

    x: np.ndarray  # (N, NX) plant state
    ss: np.ndarray  # (N, ·) sensor state (heave_gym.sensors.SENSOR_STATE and the MRU ring)
    cs: np.ndarray  # (N, ·) controller state (its layout; heave_gym.controllers.REPORT first)
    y: np.ndarray  # (N, N_Y) out: the last sensor vector
    rngs: np.ndarray  # (N, 4) uint64 sensor-noise generators (heave_gym.sensors.rng_pointers)
    target: np.ndarray  # (N, 2) the global target X_T the tool error is measured from, m
    clock: np.ndarray  # (N,) controller ticks since the episode's start (whole numbers)
    fs: np.ndarray  # (N, K, ·) fault states (heave_gym.faults.FAULT_STATE and its rings)
    st: np.ndarray  # (N, N_ST) the physics stepper's state (:data:`STEPPER`)


class LoopParams(NamedTuple):
    """The closed loop's parameter rows, one per environment, and its rates."""

    mech: np.ndarray  # (N, MECH_SIZE) the plant's mechanics
    hyd: np.ndarray  # (N, 3, N_HYD) the plant's hydraulics
    sp: np.ndarray  # (N, N_SP) sensors
    ctl: np.ndarray  # (N, 2) uint64 the controller step's addresses (controllers.handles)
    cp: np.ndarray  # (N, ·) controller parameters (its layout)
    fp: np.ndarray  # (N, K, N_FP) faults (heave_gym.faults.FAULT; kind 0: an empty slot)
    dt_ctrl: float  # s
    n_sub: int  # :class:`StepParams`
    dt_min: float
    tolerance: float
    pressure_tolerance: float
    fixed: int | None
    #: None while no episode of the batch has had faults: a type, so that numba compiles the
    #: fault hooks only for a loop that runs them (:func:`fault_update`); True once one has
    hooks: bool | None


class LoopInput(NamedTuple):
    """What drives one call of the closed loop, besides the wave stream."""

    tables: np.ndarray  # (N, n+1, 6) the base at the ticks: filled from the waves, or given
    res: np.ndarray  # (N, N_RES) the residual, held over the call


@kernel
def copy_row(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for rows of one length, as a loop: numba's slice assignment compiles a
    shape check with its error message for each array type, about 1.5 s each on a cold start."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@kernel
def copy_rows(dst: np.ndarray, src: np.ndarray) -> None:
    """:func:`copy_row` for 2-d arrays of one shape."""
    for i in range(dst.shape[0]):
        copy_row(dst[i], src[i])


# --- the fault hooks (heave_gym.faults), compiled only for a loop that runs them ------------
# ``hooks`` is None (a type) for a batch that has had no faults: numba prunes each hook's body
# by the argument's type, so the default loop compiles none of heave_gym.faults' kernels


@kernel
def fault_start(
    hooks: bool | None, fp: np.ndarray, fs: np.ndarray, mech: np.ndarray, hyd: np.ndarray,
    mech_w: np.ndarray, hyd_w: np.ndarray,
) -> bool:  # fmt: skip
    """The working rows with the active plant faults applied (:func:`heave_gym.faults.apply_rows`;
    the caller has copied the episode's rows into them); whether the episode has faults (they
    fill the first slots)."""
    if hooks is None:
        return False
    faults.apply_rows(fp, fs, mech, hyd, mech_w, hyd_w)
    return fp.shape[0] > 0 and fp[0, faults.FP.KIND] > 0.0


@kernel
def fault_update(
    hooks: bool | None, faulty: bool, fp: np.ndarray, fs: np.ndarray, t: float, half: float,
    x: np.ndarray, mech: np.ndarray, hyd: np.ndarray, mech_w: np.ndarray, hyd_w: np.ndarray,
) -> bool:  # fmt: skip
    """The faults active on the tick starting at ``t`` (:func:`heave_gym.faults.update`) of an
    episode with faults (``faulty``, :func:`fault_start`); when a plant fault started or
    cleared, the working rows again and True."""
    if hooks is None:
        return False
    if faulty and faults.update(fp, fs, t, half, x, X.SD):
        faults.apply_rows(fp, fs, mech, hyd, mech_w, hyd_w)
        return True
    return False


@kernel
def fault_sensors(
    hooks: bool | None, faulty: bool, fp: np.ndarray, fs: np.ndarray, t: float, q: np.ndarray,
    y: np.ndarray, z: np.ndarray, sp: np.ndarray, measured: bool,
) -> None:  # fmt: skip
    """The sensor faults of an episode with faults: on the joint positions the sensors sample
    before the measurement, on the sensor vector ``y`` after it (``measured``)."""
    if hooks is None or not faulty:  # (numba prunes on the first test's type alone)
        return
    if measured:
        faults.after_measure(fp, fs, t, y, z, sp)
    else:
        faults.before_measure(fp, fs, q, z, sp)


@kernel
def fault_command(
    hooks: bool | None, faulty: bool, fp: np.ndarray, fs: np.ndarray, u: np.ndarray,
    u_valve: np.ndarray,
) -> None:  # fmt: skip
    """The commands the valves receive in an episode with faults
    (:func:`heave_gym.faults.command`; without, the controller's ``u`` itself)."""
    if hooks is None:
        return
    if faulty:
        faults.command(fp, fs, u, u_valve)


@entry
def closed_loop_member(
    e: int, state: tuple, params: tuple, inputs: tuple, waves: StreamArrays | None, logs: np.ndarray
) -> None:
    """Environment ``e`` of :func:`advance_closed_loop` (and of the single env's step,
    :func:`heave_gym.task.advance_step`): its base table, then its ticks."""
    # borrowed arrays throughout (no reference counting in the tick loop: heave_gym._jit),
    # owned by the arguments and by the call's own work arrays, kept alive to the end
    s, p, drive = borrow((LoopState(*state), LoopParams(*params), LoopInput(*inputs)))
    log = borrow(logs)[e]
    if waves is not None:
        member_table(waves, e, log.shape[0], drive.tables)
    x, ss, cs, y, table = s.x[e], s.ss[e], s.cs[e], s.y[e], drive.tables[e]
    bits, res, target = bit_generator(s.rngs, e), drive.res[e], s.target[e]
    sp, cp, fp, fs = p.sp[e], p.cp[e], p.fp[e], s.fs[e]
    step = as_controller(p.ctl, e)
    dt_ctrl, n_sub, dt_min, tol, st = p.dt_ctrl, p.n_sub, p.dt_min, p.tolerance, s.st[e]
    # the call's work arrays in one: the workspace, the loop's, the plant's working rows
    # (copies of the episode's, with the active plant faults applied), the faults' commands
    n_mech, n_hyd = p.mech.shape[1], p.hyd.shape[2]
    owned = np.empty(WORKSPACE_SIZE + LOOP_SIZE + n_mech + 3 * n_hyd + 3)
    buf = borrow(owned)
    ws, lp = workspace(buf), loop_scratch(buf[WORKSPACE_SIZE:])
    o = WORKSPACE_SIZE + LOOP_SIZE
    mech, hyd = buf[o : o + n_mech], buf[o + n_mech : o + n_mech + 3 * n_hyd].reshape((3, n_hyd))
    spare = buf[o + n_mech + 3 * n_hyd :]
    copy_row(mech, p.mech[e])
    copy_rows(hyd, p.hyd[e])
    lp.u[:] = 0.0
    hooks = p.hooks
    faulty = fault_start(hooks, fp, fs, p.mech[e], p.hyd[e], mech, hyd)
    rows = (hyd[0], hyd[1], hyd[2])
    if tol > 0.0:
        error_weights(tol, p.pressure_tolerance, rows, ws.w)
    q, qd, pa, pb, base, zk, yk, u = ws.q, ws.qd, lp.pa, lp.pb, ws.base, lp.z, lp.y, lp.u
    u_valve = spare if faulty else u  # without faults the valves get the commands
    for k in range(log.shape[0]):  # copies into the work arrays, not views
        t = s.clock[e] * dt_ctrl
        if fault_update(hooks, faulty, fp, fs, t, 0.5 * dt_ctrl, x, p.mech[e], p.hyd[e],
                        mech, hyd):  # fmt: skip
            st[ST.FRESH] = 0.0  # the rows changed: the stored derivative is stale
            if tol > 0.0:
                error_weights(tol, p.pressure_tolerance, rows, ws.w)
        for i in range(3):
            q[i] = x[X.Q + i]
            qd[i] = x[X.QD + i]
            pa[i] = x[X.PA + i]
            pb[i] = x[X.PB + i]
        for j in range(6):
            base[j] = table[k, j]
        draw_noise(bits, zk)
        fault_sensors(hooks, faulty, fp, fs, t, q, yk, zk, sp, False)
        measure(q, qd, pa, pb, base, zk, sp, ss, yk)
        fault_sensors(hooks, faulty, fp, fs, t, q, yk, zk, sp, True)
        step(yk, res, cp, cs, u)
        fault_command(hooks, faulty, fp, fs, u, u_valve)
        physics_tick(x, st, table, k, u_valve, mech, rows, dt_ctrl, n_sub, dt_min, p.fixed, ws)
        s.clock[e] += 1.0
        _log_tick(x, table, k, cs, target, mech, q, log)
        if not finite(x):
            log[k + 1 :] = np.nan
            break
    copy_row(y, yk)
    keep_alive(owned)


@entry
def advance_closed_loop(
    state: tuple, params: tuple, drive: tuple, waves: StreamArrays | None, log: np.ndarray
) -> None:
    """Advance a batch in place over ``n = log.shape[1]`` controller ticks, closed loop.

    Each tick: the faults active at the tick's start take effect (:mod:`heave_gym.faults`:
    the plant's working rows, what the sensors see and report, what the valves receive), the
    sensors sample the true state and the base at the tick's start
    (:func:`heave_gym.sensors.measure`), the controller computes the valve commands (the
    environment's controller step, :mod:`heave_gym.controllers`, the residual held over the
    call), and the plant advances one tick (:func:`physics_tick`). A non-finite state stops that
    environment (the rest of its log is NaN). ``state``, ``params``, ``drive``: a
    :class:`LoopState`, :class:`LoopParams` and :class:`LoopInput` (shapes there; each
    environment's noise generator must be a different one, kept alive by the caller: N_NOISE
    standard normals are drawn per tick and the generators advance). ``waves``: the batch's
    wave stream (:attr:`heave_gym.waves.BaseMotionStream.arrays`), advanced n ticks into
    ``drive.tables``, or None when the tables are given (a separate argument: numba's
    parallel loops take no nested tuples). ``log`` (N, n, N_LOG), out (:data:`LOG_ROW`).
    """
    for e in range(log.shape[0]):
        closed_loop_member(e, state, params, drive, waves, log)


@entry_parallel
def advance_closed_loop_parallel(
    state: tuple, params: tuple, drive: tuple, waves: StreamArrays | None, log: np.ndarray
) -> None:
    """:func:`advance_closed_loop` with the batch spread over threads (the same numbers)."""
    for e in prange(log.shape[0]):  # prange's index is unsigned: int64 keeps one signature
        closed_loop_member(np.int64(e), state, params, drive, waves, log)
