"""Hydraulic kernels against closed forms: orifice law, steady speed, bulk-modulus law,
natural frequency, oil conservation, end stops and limits, feed-forward inverse (22)."""

import math

import numpy as np
import pytest

from heave_gym import ConfigError, load_config
from heave_gym import hydraulics as hy

STROKES = (0.35, 0.15, 0.22)
CFG = load_config()
DT = 1.0 / 3000.0  # the fixed RK4 step these parameters were sized for (params.yaml)
NO_LOSSES = {
    "hydraulics.cylinder.leakage_coefficient": [0.0, 0.0, 0.0],
    "hydraulics.friction.coulomb": [0.0, 0.0, 0.0],
    "hydraulics.friction.viscous": [0.0, 0.0, 0.0],
}


def _rows(overrides=None):
    return hy.pack_hydraulics(load_config(overrides=overrides), STROKES)


ROWS = _rows()


def _rig_rhs(y, u, row, mass, f_ext):
    """Cylinder + point mass + spool: y = (x, ẋ, p_A, p_B, s, ṡ)."""
    dpa, dpb, force = hy.cylinder_rates(y[0], y[1], y[2], y[3], y[4], row)
    ds, dsd = hy.spool_rates(y[4], y[5], u, row)
    return np.array([y[1], (force + f_ext) / mass, dpa, dpb, ds, dsd])


def _rk4(rhs, y, t_end, dt=DT):
    """Fixed-step RK4 of dy/dt = rhs(t, y); returns times and states (n + 1, len(y))."""
    n = round(t_end / dt)
    out = np.empty((n + 1, len(y)))
    out[0] = y
    for k in range(n):
        t = k * dt
        k1 = rhs(t, y)
        k2 = rhs(t + dt / 2, y + dt / 2 * k1)
        k3 = rhs(t + dt / 2, y + dt / 2 * k2)
        k4 = rhs(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = y
    return np.arange(n + 1) * dt, out


def _rig(row, mass, f_ext, y0, t_end, command):
    """Integrate the rig with the spool command ``command(t)``."""
    return _rk4(lambda t, y: _rig_rhs(y, command(t), row, mass, f_ext), np.array(y0, float), t_end)


def _areas(i):
    bore = CFG.hydraulics.cylinder.bore_diameter[i]
    rod = CFG.hydraulics.cylinder.rod_diameter[i]
    return math.pi / 4 * bore**2, math.pi / 4 * (bore**2 - rod**2)


def test_orifice_is_sqrt_law_above_laminar_and_smooth_odd_through_zero():
    p_tr = CFG.hydraulics.valve.laminar_pressure
    dp = np.geomspace(10 * p_tr, 3e7, 200)
    f = np.array([hy.orifice(d, p_tr**2) for d in dp])
    rel = np.abs(f / np.sqrt(dp) - 1.0)
    assert np.all(rel <= 0.25 * (p_tr / dp) ** 2 * 1.01)
    assert all(hy.orifice(-d, p_tr**2) == -hy.orifice(d, p_tr**2) for d in dp)
    # C1 through 0 with the laminar slope 1/√p_tr there, and that slope is the largest.
    h = 1e-3 * p_tr
    right = (hy.orifice(h, p_tr**2) - hy.orifice(0.0, p_tr**2)) / h
    left = (hy.orifice(0.0, p_tr**2) - hy.orifice(-h, p_tr**2)) / h
    assert right == pytest.approx(1 / math.sqrt(p_tr), rel=1e-5)
    assert left == pytest.approx(right, rel=1e-9)
    grid = np.linspace(0.0, 50 * p_tr, 2001)
    slopes = np.diff([hy.orifice(g, p_tr**2) for g in grid]) / np.diff(grid)
    assert np.all(np.diff(slopes) < 0) and slopes[0] <= 1 / math.sqrt(p_tr)


def test_valve_nominal_point_edges_reversal_and_saturation():
    row, v = ROWS[0], CFG.hydraulics.valve
    p_s, p_t, dp_n = (
        CFG.hydraulics.supply_pressure,
        CFG.hydraulics.tank_pressure,
        v.nominal_pressure_drop,
    )
    q_n = v.nominal_flow[0]
    # Full opening with the nominal drop on each edge gives Q_N (eq 20), sign by direction.
    q_a, q_b = hy.valve_flows(p_s - dp_n, p_t + dp_n, 1.0, row)
    assert q_a == pytest.approx(q_n, rel=1e-3) and q_b == pytest.approx(-q_n, rel=1e-3)
    q_a, q_b = hy.valve_flows(p_t + dp_n, p_s - dp_n, -1.0, row)
    assert q_a == pytest.approx(-q_n, rel=1e-3) and q_b == pytest.approx(q_n, rel=1e-3)
    # Opening scales linearly, spool saturates at ±1, closed valve passes nothing.
    half = hy.valve_flows(4e6, 3e6, 0.5, row)
    full = hy.valve_flows(4e6, 3e6, 1.0, row)
    assert half[0] == pytest.approx(full[0] / 2) and half[1] == pytest.approx(full[1] / 2)
    assert hy.valve_flows(4e6, 3e6, 1.7, row) == full
    assert hy.valve_flows(4e6, 3e6, 0.0, row) == (0.0, 0.0)
    # Flow reverses with the drop: chamber above supply pushes back into P; below tank draws.
    assert hy.valve_flows(p_s + 1e6, 3e6, 0.5, row)[0] < 0.0
    assert hy.valve_flows(4e6, p_t - 5e4, 0.5, row)[1] > 0.0


@pytest.mark.parametrize(
    ("cyl", "u", "mass", "f_ext"),
    [
        (0, 0.6, 300.0, -2500.0),
        (0, -0.5, 300.0, -2500.0),
        (2, 0.4, 20.0, -150.0),
    ],
)
def test_steady_speed_matches_orifice_equation(cyl, u, mass, f_ext):
    row = ROWS[cyl]
    _, p_a0, p_b0 = hy.steady_motion(0.0, -f_ext, row)
    x0 = 0.15 * STROKES[cyl] if u > 0 else 0.85 * STROKES[cyl]
    t, y = _rig(row, mass, f_ext, [x0, 0.0, p_a0, p_b0, 0.0, 0.0], 0.4, lambda t: u)
    v_sim = y[t > 0.35, 1].mean()
    # Closed form: edges in series with the load balance, friction at the steady speed.
    v = 0.0
    for _ in range(50):
        v = hy.steady_motion(u, hy.friction_force(v, row) - f_ext, row)[0]
    _, p_a, p_b = hy.steady_motion(u, hy.friction_force(v, row) - f_ext, row)
    assert abs(v) > 0.02
    assert v_sim == pytest.approx(v, rel=0.01)
    assert y[-1, 2] == pytest.approx(p_a, abs=0.01 * CFG.hydraulics.supply_pressure)
    assert y[-1, 3] == pytest.approx(p_b, abs=0.01 * CFG.hydraulics.supply_pressure)


def test_blocked_chambers_follow_bulk_modulus_law():
    row = _rows(NO_LOSSES)[0]
    beta, a_a, a_b = CFG.hydraulics.bulk_modulus, *_areas(0)
    x0, amp, omega, p0 = 0.15, 5e-4, 20.0, 5e6

    def rhs(t, y):
        x, xd = x0 + amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
        dpa, dpb, _ = hy.cylinder_rates(x, xd, y[0], y[1], 0.0, row)
        return np.array([dpa, dpb])

    t, p = _rk4(rhs, np.array([p0, p0]), 0.5, dt=DT / 4)
    x = x0 + amp * np.sin(omega * t)
    v_a = CFG.hydraulics.cylinder.dead_volume_a[0] + a_a * x
    v_b = CFG.hydraulics.cylinder.dead_volume_b[0] + a_b * (STROKES[0] - x)
    assert np.ptp(p[:, 0]) > 1e6  # the law is exercised, not a flat line
    np.testing.assert_allclose(p[:, 0], p0 + beta * np.log(v_a[0] / v_a), rtol=1e-7)
    np.testing.assert_allclose(p[:, 1], p0 + beta * np.log(v_b[0] / v_b), rtol=1e-7)


@pytest.mark.parametrize(
    ("cyl", "mass", "x_frac"), [(0, 300.0, 0.5), (1, 1000.0, 0.2), (2, 20.0, 0.7)]
)
def test_locked_valve_natural_frequency(cyl, mass, x_frac):
    row = _rows(NO_LOSSES)[cyl]
    x0 = x_frac * STROKES[cyl]
    _, p_a0, p_b0 = hy.steady_motion(0.0, 2000.0, row)
    a_a, a_b = _areas(cyl)
    f_ext = -(p_a0 * a_a - p_b0 * a_b)
    t, y = _rig(row, mass, f_ext, [x0, 1e-3, p_a0, p_b0, 0.0, 0.0], 0.3, lambda t: 0.0)
    crossings = t[1:][np.diff(np.sign(y[:, 1])) != 0]
    omega_sim = math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])
    v_a = CFG.hydraulics.cylinder.dead_volume_a[cyl] + a_a * x0
    v_b = CFG.hydraulics.cylinder.dead_volume_b[cyl] + a_b * (STROKES[cyl] - x0)
    omega = math.sqrt(CFG.hydraulics.bulk_modulus * (a_a**2 / v_a + a_b**2 / v_b) / mass)
    assert len(crossings) > 6
    assert omega_sim == pytest.approx(omega, rel=0.05)
    assert hy.oil_stiffness(x0, row) / mass == pytest.approx(omega**2, rel=1e-12)


def test_oil_volume_is_conserved():
    """∫ q dt = ΔV + ∫ V/β dp per chamber, through valve steps, relief and cavitation."""
    row, beta = ROWS[0], CFG.hydraulics.bulk_modulus
    a_a, a_b = _areas(0)
    _, p_a0, p_b0 = hy.steady_motion(0.0, 2000.0, row)

    def command(t):
        return 0.8 if t < 0.1 else (-0.7 if t < 0.2 else 0.0)

    def rhs(t, y):
        q_a, q_b = hy.chamber_flows(y[2], y[3], y[4], row)
        return np.concatenate([_rig_rhs(y[:6], command(t), row, 1000.0, -2000.0), [q_a, q_b]])

    _, y = _rk4(rhs, np.array([0.1, 0.0, p_a0, p_b0, 0.0, 0.0, 0.0, 0.0]), 0.35, dt=DT / 2)
    x, pa, pb = y[:, 0], y[:, 2], y[:, 3]
    assert pa.max() > CFG.hydraulics.limits.relief_pressure  # the slam at t = 0.2 s hits relief
    v_a = CFG.hydraulics.cylinder.dead_volume_a[0] + a_a * x
    v_b = CFG.hydraulics.cylinder.dead_volume_b[0] + a_b * (STROKES[0] - x)
    for vol, p, q_int in ((v_a, pa, y[:, 6]), (v_b, pb, y[:, 7])):
        storage = np.concatenate([[0.0], np.cumsum(0.5 * (vol[1:] + vol[:-1]) * np.diff(p))]) / beta
        balance = vol - vol[0] + storage
        assert np.max(np.abs(q_int - balance)) < 1e-4 * np.max(np.abs(vol - vol[0]))


@pytest.mark.parametrize("cyl", [0, 1, 2])
@pytest.mark.parametrize("u", [1.0, -1.0])
def test_full_opening_against_end_stop_stays_in_stroke_and_pressure_limits(cyl, u):
    row = ROWS[cyl]
    mass = CFG.hydraulics.check.min_reflected_mass[cyl]
    _, p_a0, p_b0 = hy.steady_motion(0.0, 0.0, row)
    _, y = _rig(row, mass, 0.0, [0.5 * STROKES[cyl], 0.0, p_a0, p_b0, 0.0, 0.0], 1.0, lambda t: u)
    x, pa, pb = y[:, 0], y[:, 2], y[:, 3]
    stop = CFG.hydraulics.end_stop
    a_a, _ = _areas(cyl)
    # Documented tolerance: the static squeeze of the stop under full supply force.
    tol_x = CFG.hydraulics.supply_pressure * a_a / stop.stiffness[cyl] * 1.05
    lim = CFG.hydraulics.limits
    end = 0.0 if u < 0 else STROKES[cyl]
    assert abs(x[-1] - end) < tol_x  # it got there and rests on the stop
    assert x.min() > -tol_x and x.max() < STROKES[cyl] + tol_x
    # Documented tolerance for the pressures: 1 bar beyond the floor (anti-cavitation lag).
    assert min(pa.min(), pb.min()) > lim.floor_pressure - 1e5
    assert max(pa.max(), pb.max()) < lim.relief_pressure


@pytest.mark.parametrize("cyl", [0, 2])
def test_valve_slam_limits_pressures_by_relief_and_anti_cavitation(cyl):
    """A heavy load moving at 0.2 m/s when the valve shuts: the relief valve and the
    anti-cavitation valve bound the pressures by the flow they must pass, Q/G (closed form)."""
    row, lim = ROWS[cyl], CFG.hydraulics.limits
    a_a, a_b = _areas(cyl)
    v0, mass = 0.2, 3000.0
    _, p_a0, p_b0 = hy.steady_motion(0.0, 0.0, row)
    _, y = _rig(row, mass, 0.0, [0.3 * STROKES[cyl], v0, p_a0, p_b0, 0.0, 0.0], 0.3, lambda t: 0.0)
    pa, pb = y[:, 2], y[:, 3]
    eps = lim.ramp_width
    assert pb.max() > lim.relief_pressure and pa.min() < lim.floor_pressure
    assert pb.max() < lim.relief_pressure + a_b * v0 / lim.relief_gain[cyl] + eps
    assert pa.min() > lim.floor_pressure - a_a * v0 / lim.cavitation_gain[cyl] - eps
    guard = hy.HYD
    assert pa.min() > row[guard.P_GUARD_LO] and pb.max() < row[guard.P_GUARD_HI]  # never acts


def test_clamp_pressure_guard():
    row, lim = ROWS[1], CFG.hydraulics.limits
    assert hy.clamp_pressure(5e6, row) == 5e6
    assert hy.clamp_pressure(-1e8, row) == lim.floor_pressure - lim.guard_band
    assert hy.clamp_pressure(1e9, row) == lim.relief_pressure + lim.guard_band


def test_spool_step_response_is_second_order_and_command_clipped():
    row, v = ROWS[0], CFG.hydraulics.valve
    omega, zeta = 2 * math.pi * v.bandwidth[0], v.damping[0]

    def rhs(t, y):
        return np.array(hy.spool_rates(y[0], y[1], 3.0, row))

    t, y = _rk4(rhs, np.zeros(2), 0.05, dt=DT / 4)
    wd = omega * math.sqrt(1 - zeta**2)
    exact = 1 - np.exp(-zeta * omega * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    np.testing.assert_allclose(y[:, 0], exact, atol=1e-6)


def test_friction_and_end_stop_shapes():
    row, fr = ROWS[0], CFG.hydraulics.friction
    for v in (1e-4, 0.01, 0.2):
        assert hy.friction_force(-v, row) == -hy.friction_force(v, row)
    v = 0.2
    assert hy.friction_force(v, row) == pytest.approx(fr.coulomb[0] + fr.viscous[0] * v, rel=1e-3)
    on = _rows({"hydraulics.friction.stribeck": True})[0]
    v = fr.stribeck_velocity[0]
    peak = fr.coulomb[0] + 0.5 * (fr.static[0] - fr.coulomb[0]) + fr.viscous[0] * v
    smooth_sign_error = 0.5 * (fr.smoothing_velocity[0] / v) ** 2  # 1 − v/√(v² + v_ε²) bound
    assert hy.friction_force(v, on) == pytest.approx(peak, rel=smooth_sign_error + 1e-3)
    k, c = CFG.hydraulics.end_stop.stiffness[0], CFG.hydraulics.end_stop.damping[0]
    stroke = STROKES[0]
    assert hy.end_stop_force(0.5 * stroke, -1.0, row) == 0.0
    assert hy.end_stop_force(0.0, -1.0, row) == 0.0  # continuous at contact
    assert hy.end_stop_force(-1e-3, 0.0, row) == pytest.approx(k * 1e-3)
    assert hy.end_stop_force(-1e-3, -0.01, row) == pytest.approx(k * 1e-3 + c * 0.01)
    assert hy.end_stop_force(-1e-3, 10.0, row) == 0.0  # leaving fast: no sticking pull
    assert hy.end_stop_force(stroke + 1e-3, 0.01, row) == pytest.approx(-(k * 1e-3 + c * 0.01))


def test_feedforward_inverse_round_trips_with_orifice_equation():
    rng = np.random.default_rng(3)
    p_s, p_t = CFG.hydraulics.supply_pressure, CFG.hydraulics.tank_pressure
    dp_n, dp_min = (
        CFG.hydraulics.valve.nominal_pressure_drop,
        CFG.hydraulics.valve.feedforward_min_drop,
    )
    for cyl in range(3):
        row, (a_a, _) = ROWS[cyl], _areas(cyl)
        q_n = CFG.hydraulics.valve.nominal_flow[cyl]
        for u, p_a in zip(
            rng.uniform(-1, 1, 50), rng.uniform(p_t + dp_min, p_s - dp_min, 50), strict=True
        ):
            dp = p_s - p_a if u >= 0 else p_a - p_t  # eq (21)
            v = q_n * u * math.sqrt(dp / dp_n) / a_a  # eqs (19)-(20)
            assert hy.valve_opening_for_speed(v, p_a, row) == pytest.approx(u, rel=1e-12)
        # Guarded as Δp → 0 or reverses: finite, with the sign of the speed.
        u_max = a_a * 0.1 / (q_n / math.sqrt(dp_n) * math.sqrt(dp_min))
        assert hy.valve_opening_for_speed(0.1, p_s + 1e6, row) == pytest.approx(u_max)
        assert hy.valve_opening_for_speed(-0.1, p_t, row) == pytest.approx(-u_max)


def _rig_jacobian(y, row, mass):
    """Central-difference Jacobian of the rig's right-hand side at state y."""
    scale = np.array([1e-6, 1e-5, 1e2, 1e2, 1e-6, 1e-4])
    jac = np.empty((6, 6))
    for j in range(6):
        dy = np.zeros(6)
        dy[j] = scale[j]
        jac[:, j] = (
            _rig_rhs(y + dy, 0.0, row, mass, 0.0) - _rig_rhs(y - dy, 0.0, row, mass, 0.0)
        ) / (2 * scale[j])
    return jac


@pytest.mark.parametrize("cyl", [0, 1, 2])
def test_eigenvalues_fit_the_fixed_step(cyl):
    """Each |λ| estimate × dt_phys < 1.5, and they bound the rig's true eigenvalues (< 2)."""
    row, mass = ROWS[cyl], CFG.hydraulics.check.min_reflected_mass[cyl]
    bounds = hy.eigenvalue_bounds(row, mass)
    assert max(bounds.values()) * DT < 1.5
    lim, p_s, p_t = (
        CFG.hydraulics.limits,
        CFG.hydraulics.supply_pressure,
        CFG.hydraulics.tank_pressure,
    )
    stroke = STROKES[cyl]
    worst = 0.0
    # Corners: laminar edge (both spool signs), at the floor, at relief, on each end stop.
    for x in (-5e-4, 0.0, 0.5 * stroke, stroke, stroke + 5e-4):
        for p_a, p_b in (
            (p_s, p_t),
            (p_t, p_s),
            (lim.floor_pressure, lim.relief_pressure + 1e5),
            (lim.relief_pressure + 1e5, lim.floor_pressure - 1e5),
            (5e6, 5e6),
        ):
            for s in (1.0, -1.0, 0.0):
                for xd in (0.0, -1e-3, 1e-3):
                    jac = _rig_jacobian(np.array([x, xd, p_a, p_b, s, 0.0]), row, mass)
                    worst = max(worst, np.abs(np.linalg.eigvals(jac)).max())
    assert worst * DT < 2.0
    assert worst <= 1.05 * max(bounds.values())


def test_pack_layout_and_validation():
    assert ROWS.shape == (3, hy.N_HYD) and ROWS.flags.c_contiguous
    a_a, a_b = _areas(2)
    assert ROWS[2, hy.HYD.AREA_A] == pytest.approx(a_a)
    assert ROWS[2, hy.HYD.AREA_B] == pytest.approx(a_b)
    assert tuple(ROWS[:, hy.HYD.STROKE]) == STROKES
    with pytest.raises(ConfigError, match="rod_diameter"):
        _rows({"hydraulics.cylinder.rod_diameter": [0.05, 0.02, 0.012]})
    with pytest.raises(ConfigError, match="relief_pressure"):
        _rows({"hydraulics.limits.relief_pressure": 9.0e6})
    with pytest.raises(ConfigError, match="strokes"):
        hy.pack_hydraulics(CFG, (0.3, 0.1))
