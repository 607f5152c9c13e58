"""Sensors: quantisation, noise statistics, MRU latency, velocity filter, clean mode."""

import cmath
import math

import numpy as np
import pytest
from numba import njit

from heave_gym import ConfigError, load_config
from heave_gym import sensors as se

CFG = load_config()
DT = CFG.sim.dt_ctrl
QUIET = {
    "sensors.potentiometer_noise": 0.0,
    "sensors.pressure_noise": 0.0,
    "sensors.mru_heave_noise": 0.0,
    "sensors.mru_heave_rate_noise": 0.0,
    "sensors.mru_pitch_noise": 0.0,
    "sensors.mru_pitch_rate_noise": 0.0,
}


def _run(sp, q, qd=None, p_a=None, p_b=None, base=None, z=None):
    """Measure every tick of the given series (arrays with a leading tick axis); returns y."""
    n = len(q)
    qd = np.zeros((n, 3)) if qd is None else qd
    p_a = np.full((n, 3), 5e6) if p_a is None else p_a
    p_b = np.full((n, 3), 3e6) if p_b is None else p_b
    base = np.zeros((n, 6)) if base is None else base
    z = np.zeros((n, se.N_NOISE)) if z is None else z
    ss = se.init_sensor_state(sp, q[0], qd[0], base[0])
    y = np.empty((n, se.N_Y))
    for k in range(n):
        se.measure(q[k], qd[k], p_a[k], p_b[k], base[k], z[k], sp, ss, y[k])
    return y


def test_encoders_quantise_within_half_a_step():
    sp = se.pack_sensors(CFG)
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(1.1, 2.7, 5000), rng.uniform(0.98, 2.2, 5000), np.zeros(5000)])
    y = _run(sp, q)
    for j in range(2):
        res = CFG.sensors.encoder_resolution[j]
        err = y[:, se.Y.Q + j] - q[:, j]
        assert np.abs(err).max() <= 0.5 * res * (1 + 1e-9)
        assert np.abs(err).max() > 0.45 * res  # it really quantises
        counts = y[:, se.Y.Q + j] / res
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_noise_statistics_match_the_configuration():
    sp = se.pack_sensors(CFG)
    n = 20000
    rng = np.random.default_rng(1)
    z = rng.standard_normal((n, se.N_NOISE))
    q = np.tile([1.5, 1.2, 0.1], (n, 1))
    base = np.tile([0.05, 0.01, 0.0, 0.02, -0.01, 0.0], (n, 1))
    y = _run(sp, q, base=base, z=z)
    s = CFG.sensors
    channels = [
        (y[:, se.Y.Q + 2] - 0.1, s.potentiometer_noise),
        (y[:, se.Y.PA : se.Y.PA + 3] - 5e6, s.pressure_noise),
        (y[:, se.Y.PB : se.Y.PB + 3] - 3e6, s.pressure_noise),
        (y[s.mru_latency :, se.Y.H] - 0.05, s.mru_heave_noise),
        (y[s.mru_latency :, se.Y.HD] - 0.01, s.mru_heave_rate_noise),
        (y[s.mru_latency :, se.Y.PHI] - 0.02, s.mru_pitch_noise),
        (y[s.mru_latency :, se.Y.PHID] + 0.01, s.mru_pitch_rate_noise),
    ]
    for err, std in channels:
        err = err.ravel()
        assert abs(err.mean()) < 5 * std / math.sqrt(err.size)
        assert err.std() == pytest.approx(std, rel=0.03)
    # Every channel has its own draw: no correlation between any two (11 channels).
    lag = s.mru_latency
    stacked = np.column_stack([y[: n - lag, : se.Y.H], y[lag:, se.Y.H :]])
    cols = [se.Y.Q + 2, *range(se.Y.PA, se.Y.PB + 3), *range(se.Y.H, se.Y.PHID + 1)]
    corr = np.corrcoef(stacked[:, cols].T)
    assert np.abs(corr - np.eye(len(cols))).max() < 0.05
    # The telescope's velocity estimate is the filtered difference of its noisy positions:
    # std = (1 − a)/dt · σ · √(2/(1 + a)) (white noise through (1 − z⁻¹)(1 − a)/(1 − a z⁻¹)).
    a = math.exp(-2 * math.pi * s.velocity_cutoff[2] * DT)
    v_std = (1 - a) / DT * s.potentiometer_noise * math.sqrt(2 / (1 + a))
    assert y[100:, se.Y.QD + 2].std() == pytest.approx(v_std, rel=0.03)


def test_same_draws_give_the_same_measurements():
    sp = se.pack_sensors(CFG)
    z = np.random.default_rng(5).standard_normal((50, se.N_NOISE))
    q = np.column_stack([np.linspace(1.2, 1.3, 50), np.full(50, 1.5), np.linspace(0, 0.01, 50)])
    np.testing.assert_array_equal(_run(sp, q, z=z), _run(sp, q, z=z))


@pytest.mark.parametrize("latency", [0, 1, 3, 7])
def test_mru_latency_delays_by_exactly_k_ticks(latency):
    sp = se.pack_sensors(load_config(overrides={**QUIET, "sensors.mru_latency": latency}))
    n = 40
    t = np.arange(n) * DT
    base = np.column_stack([np.sin(3 * t), 3 * np.cos(3 * t), 0 * t, t**2, 2 * t, 0 * t]) + 0.1
    y = _run(sp, np.tile([1.5, 1.2, 0.1], (n, 1)), base=base)
    mru = y[:, [se.Y.H, se.Y.HD, se.Y.PHI, se.Y.PHID]]
    truth = base[:, [0, 1, 3, 4]]
    np.testing.assert_array_equal(mru[latency:], truth[: n - latency])
    np.testing.assert_array_equal(mru[:latency], np.tile(truth[0], (latency, 1)))


def test_velocity_estimate_of_a_ramp_converges_to_its_slope():
    sp = se.pack_sensors(load_config(overrides=QUIET))
    a = sp[se.S.ALPHA : se.S.ALPHA + 3]
    n = 400
    t = np.arange(n) * DT
    slope = np.array([0.3, -0.2, 0.15])
    y = _run(sp, 1.5 + t[:, None] * slope)
    # Exact closed form of the filtered difference from rest: v̂_k = slope (1 − a^k).
    k = np.arange(n)[:, None]
    expected = slope * (1 - a**k)
    np.testing.assert_allclose(y[:, 2 + se.Y.QD], expected[:, 2], rtol=1e-9, atol=1e-12)
    # Quantised encoders: the estimate averages the count steps to the slope.
    est = y[n // 2 :, se.Y.QD : se.Y.QD + 2].mean(axis=0)
    np.testing.assert_allclose(est, slope[:2], rtol=0.01)


def test_velocity_estimate_of_a_sinusoid_has_first_order_gain_and_phase():
    sp = se.pack_sensors(
        load_config(overrides={**QUIET, "sensors.encoder_resolution": [1e-12, 1e-12]})
    )
    f_c = CFG.sensors.velocity_cutoff[2]
    a = math.exp(-2 * math.pi * f_c * DT)
    n = 3000
    t = np.arange(n) * DT
    amp = 0.01
    for f in (0.5, 5.0, f_c):
        w = 2 * math.pi * f
        y = _run(sp, 1.5 + amp * np.sin(w * t)[:, None] * np.ones(3))
        v = y[n // 2 :, se.Y.QD + 2]
        tt = t[n // 2 :]
        # Least-squares amplitude and phase of the estimate at frequency w.
        basis = np.column_stack([np.sin(w * tt), np.cos(w * tt)])
        (s_c, c_c), *_ = np.linalg.lstsq(basis, v, rcond=None)
        response = complex(s_c, c_c) / amp  # relative to sin(w t)
        # Exact discrete response: backward difference times the one-pole low-pass.
        zinv = cmath.exp(-1j * w * DT)
        exact = (1 - zinv) / DT * (1 - a) / (1 - a * zinv)
        assert abs(response - exact) < 1e-6 * abs(exact)
        # The continuous first-order low-pass on the derivative: the difference's half-sample
        # delay and the one-pole filter's half-sample lead cancel to O((w dt)^2).
        cont = 1j * w / (1 + 1j * w / (2 * math.pi * f_c))
        assert abs(response) == pytest.approx(abs(cont), rel=0.02)
        assert cmath.phase(response) == pytest.approx(cmath.phase(cont), abs=0.02)


def test_clean_mode_returns_exact_values_and_true_velocities():
    sp = se.pack_sensors(load_config(overrides={"sensors.clean": True}))
    rng = np.random.default_rng(2)
    n = 20
    q, qd = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    p_a, p_b, base = (
        rng.uniform(1e5, 1e7, (n, 3)),
        rng.uniform(1e5, 1e7, (n, 3)),
        rng.normal(size=(n, 6)),
    )
    y = _run(sp, q, qd, p_a, p_b, base, z=100 * rng.normal(size=(n, se.N_NOISE)))
    np.testing.assert_array_equal(y[:, se.Y.Q : se.Y.Q + 3], q)
    np.testing.assert_array_equal(y[:, se.Y.QD : se.Y.QD + 3], qd)
    np.testing.assert_array_equal(y[:, se.Y.PA : se.Y.PA + 3], p_a)
    np.testing.assert_array_equal(y[:, se.Y.PB : se.Y.PB + 3], p_b)
    np.testing.assert_array_equal(
        y[:, [se.Y.H, se.Y.HD, se.Y.PHI, se.Y.PHID]], base[:, [0, 1, 3, 4]]
    )


def test_cutoff_above_nyquist_is_rejected():
    with pytest.raises(ConfigError, match=r"sensors\.velocity_cutoff"):
        se.pack_sensors(load_config(overrides={"sensors.velocity_cutoff": [20.0, 600.0, 20.0]}))


@njit(cache=True)
def _draw(pointers: np.ndarray, row: int, out: np.ndarray) -> None:
    bits = se.bit_generator(pointers, row)
    z = np.empty(out.shape[1])
    for i in range(out.shape[0]):
        se.draw_noise(bits, z)
        out[i] = z


def test_compiled_noise_draws_are_numpys_and_advance_the_generator():
    """draw_noise through a generator's raw pointers gives numpy's own numbers in order and
    leaves the Python generator where numpy's drawing would; other rows' generators are not
    touched."""
    ours = [np.random.default_rng(s) for s in (11, 12)]
    pointers = np.stack([se.rng_pointers(g) for g in ours])
    untouched = ours[0].bit_generator.state
    got = np.full((2000, se.N_NOISE), np.nan)  # ~0.7 % of draws take the ziggurat's slow paths
    _draw(pointers, 1, got)
    ref = np.random.default_rng(12)
    np.testing.assert_array_equal(got, ref.standard_normal(got.shape))
    assert ours[1].bit_generator.state == ref.bit_generator.state
    assert ours[0].bit_generator.state == untouched
    assert ours[1].standard_normal() == ref.standard_normal()  # Python continues the stream
