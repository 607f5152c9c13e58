"""Base motion: spectra against quadrature, synthesis statistics, exact derivatives, the
compiled phasor table against direct summation, the envelope rule, and every source."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from heave_gym import ConfigError, load_config
from heave_gym import waves as W

SEAS = [(1.0, 5.5), (2.5, 7.5), (4.0, 9.0), (0.1, 1.5)]  # (H, T1), full and lab scale
DEG = math.pi / 180.0


def moment(spectrum, n, lo=0.0, hi=math.inf):
    """∫ ω^n S(ω) dω by adaptive quadrature (scipy), split at 1 rad/s for the peak."""
    f = lambda w: w**n * float(spectrum(w))  # noqa: E731
    mid = min(max(lo, 1.0), hi)
    return quad(f, lo, mid, limit=400, epsabs=0)[0] + quad(f, mid, hi, limit=400, epsabs=0)[0]


def argmax(spectrum, lo, hi):
    return minimize_scalar(lambda w: -spectrum(w), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-10}).x  # fmt: skip


def fd(f, t, h=1e-5):
    """Central difference of an array-valued f at t."""
    return (f(t + h) - f(t - h)) / (2.0 * h)


# --- spectra -----------------------------------------------------------------------------


@pytest.mark.parametrize(("hs", "t1"), SEAS)
def test_mpm_m0_peak_and_mean_period(hs, t1):
    spec = lambda w: W.mpm_spectrum(w, hs, t1)  # noqa: E731
    m0 = moment(spec, 0)
    assert 16.0 * m0 / hs**2 == pytest.approx(1.0, abs=1e-3)
    b = 689.97 / t1**4  # (26)
    wp = (4.0 * b / 5.0) ** 0.25
    assert argmax(spec, 0.3 * wp, 3.0 * wp) == pytest.approx(wp, rel=1e-3)
    assert W.SeaState(hs, t1).peak_frequency() == pytest.approx(wp, rel=1e-12)
    # the constants of (25)-(26) make T1 the mean period 2π m0/m1
    assert 2.0 * math.pi * m0 / moment(spec, 1) == pytest.approx(t1, rel=1e-3)


def test_mpm_is_zero_and_finite_at_and_below_zero():
    s = W.mpm_spectrum(np.array([-1.0, 0.0, 1e-300, 1e-3]), 2.5, 7.5)
    assert np.array_equal(s, np.zeros(4))


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
@pytest.mark.parametrize(("hs", "t1"), SEAS[:3])
def test_jonswap_m0_mean_and_peak_period(hs, t1, gamma):
    by_t1 = lambda w: W.jonswap_spectrum(w, hs, t1, gamma=gamma)  # noqa: E731
    m0 = moment(by_t1, 0)
    assert 16.0 * m0 / hs**2 == pytest.approx(1.0, abs=1e-3)
    assert 2.0 * math.pi * m0 / moment(by_t1, 1) == pytest.approx(t1, rel=1e-3)
    tp = 1.2 * t1
    by_tp = lambda w: W.jonswap_spectrum(w, hs, tp=tp, gamma=gamma)  # noqa: E731
    assert 16.0 * moment(by_tp, 0) / hs**2 == pytest.approx(1.0, abs=1e-3)
    wp = 2.0 * math.pi / tp
    assert argmax(by_tp, 0.5 * wp, 2.0 * wp) == pytest.approx(wp, rel=1e-3)


def test_jonswap_gamma_one_is_pierson_moskowitz():
    hs, tp = 2.5, 9.0
    wp = 2.0 * math.pi / tp
    w = np.linspace(0.2, 5.0, 500)
    closed = 5.0 / 16.0 * hs**2 * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)
    np.testing.assert_allclose(W.jonswap_spectrum(w, hs, tp=tp, gamma=1.0), closed, rtol=1e-6)
    # and the MPM of (24)-(26) is the same spectrum written in T1 (up to its rounded constants)
    t1 = 7.5
    mpm = W.mpm_spectrum(w, hs, t1)
    significant = mpm > 1e-3 * mpm.max()
    np.testing.assert_allclose(
        W.jonswap_spectrum(w, hs, t1, gamma=1.0)[significant], mpm[significant], rtol=2e-2
    )


@pytest.mark.parametrize("gamma", [2.0, 3.3, 7.0])
def test_jonswap_peak_enhancement_shape(gamma):
    """J(ω)/PM(ω) ∝ γ^r, r = exp(-(ω-ω_p)²/(2σ²ω_p²)), σ = 0.07 below and 0.09 above ω_p."""
    hs, tp = 2.0, 8.0
    wp = 2.0 * math.pi / tp
    w = wp * np.linspace(0.6, 1.8, 241)
    ratio = W.jonswap_spectrum(w, hs, tp=tp, gamma=gamma) / W.jonswap_spectrum(
        w, hs, tp=tp, gamma=1.0
    )
    sigma = np.where(w <= wp, 0.07, 0.09)
    shape = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    np.testing.assert_allclose(ratio / ratio[80], shape / gamma, rtol=1e-12)  # w[80] = ω_p
    # its normalisation is close to the usual approximation 1 - 0.287 ln γ
    assert ratio[80] / gamma == pytest.approx(1.0 - 0.287 * math.log(gamma), rel=0.02)


def test_jonswap_needs_exactly_one_period():
    with pytest.raises(ValueError, match="exactly one"):
        W.jonswap_spectrum(1.0, 2.0)
    with pytest.raises(ValueError, match="exactly one"):
        W.jonswap_spectrum(1.0, 2.0, 7.0, tp=9.0)


# --- synthesis (27)-(28) -----------------------------------------------------------------


def test_synthesis_bins_amplitudes_and_band():
    sea = W.SeaState(2.5, 7.5)
    lo, hi = sea.energy_band(0.99)
    m0_band = quad(lambda w: float(sea.density(w)), lo, hi)[0]
    assert m0_band / (2.5**2 / 16.0) == pytest.approx(0.99, abs=1e-3)
    comp = W.synthesize(sea, np.random.default_rng(3), 100, 0.99)
    dw = (hi - lo) / 100
    bins = np.floor((comp.omega - lo) / dw)
    assert np.array_equal(bins, np.arange(100))  # one frequency inside each bin (28)
    # corrected (27): a = sqrt(2 S(ω*) Δω), not sqrt(2 S ω* Δω)
    np.testing.assert_allclose(comp.amplitude**2, 2.0 * sea.density(comp.omega) * dw, rtol=1e-14)
    assert np.all((comp.phase >= 0.0) & (comp.phase < 2.0 * math.pi))


@pytest.mark.parametrize("spectrum", ["mpm", "jonswap"])
def test_ensemble_variance_is_hs2_over_16(spectrum):
    sea = W.SeaState(2.5, 7.5, spectrum)
    rng = np.random.default_rng(20240)
    times = rng.uniform(0.0, 3000.0, 250)
    zeta = [W.synthesize(sea, np.random.default_rng(s), 100, 0.99).elevation(times)
            for s in range(400)]  # fmt: skip
    var = np.mean(np.square(zeta))  # ζ has zero mean: random phases
    assert var / (2.5**2 / 16.0) == pytest.approx(1.0, abs=0.03)
    assert var / (2.5**2 / 16.0) == pytest.approx(0.99, abs=0.02)  # the band's share


def test_same_seed_same_series_bit_for_bit():
    cfg = load_config()
    a = W.make_base_motion(cfg, np.random.default_rng(7))
    b = W.make_base_motion(cfg, np.random.default_rng(7))
    c = W.make_base_motion(cfg, np.random.default_rng(8))
    t = np.linspace(0.0, 30.0, 301)
    assert np.array_equal(a(t), b(t))
    assert np.array_equal(a.table(0.0, 1e-3, 5000), b.table(0.0, 1e-3, 5000))
    assert not np.array_equal(a(t), c(t))


# --- ramp window and analytic derivatives ------------------------------------------------


def test_ramp_window_is_c2_and_zero_at_start():
    T = 2.0
    win = lambda t: np.array(W.ramp_window(t, T))  # noqa: E731
    assert np.array_equal(win(0.0), [0.0, 0.0, 0.0])
    assert np.array_equal(win(-1.0), [0.0, 0.0, 0.0])
    assert np.array_equal(win(T), [1.0, 0.0, 0.0])
    assert np.array_equal(win(5.0), [1.0, 0.0, 0.0])
    assert np.array_equal(W.ramp_window(0.3, 0.0), (1.0, 0.0, 0.0))  # no ramp
    for t in np.linspace(0.01, T - 0.01, 17):
        w = win(t)
        assert fd(win, t)[0] == pytest.approx(w[1], rel=1e-7, abs=1e-9)
        assert fd(win, t)[1] == pytest.approx(w[2], rel=1e-6, abs=1e-8)
    # C2: value, slope and curvature are continuous at both ends
    eps = 1e-6
    np.testing.assert_allclose(win(eps), win(0.0), atol=1e-5)
    np.testing.assert_allclose(win(T - eps), win(T), atol=1e-5)


def sea(seed=0, ramp=3.0, **overrides):
    cfg = load_config(overrides={"waves.ramp_time": ramp, **overrides})
    return W.make_base_motion(cfg, np.random.default_rng(seed))


def assert_derivatives_match(motion, times):
    """Central differences of h, ḣ, φ, φ̇ match ḣ, ḧ, φ̇, φ̈ (avoid the ramp's end: only C2)."""
    base = motion(times)
    slope = fd(motion, times)
    for q in (0, 1, 3, 4):  # ḣ = d/dt h, ḧ = d/dt ḣ, and the same for φ
        scale = np.abs(base[:, q + 1]).max()
        np.testing.assert_allclose(slope[:, q], base[:, q + 1], atol=2e-7 * scale)


def test_sea_derivatives_match_finite_differences_in_and_after_the_ramp():
    motion = sea(seed=1)
    assert np.array_equal(motion(0.0), np.zeros(6))
    assert motion(np.zeros((2, 3))).shape == (2, 3, 6)
    assert_derivatives_match(motion, np.linspace(0.0123, 20.0, 400))


def test_sea_heave_is_the_elevation_and_pitch_its_scaled_derivative():
    cfg = load_config(overrides={"waves.ramp_time": 0.0})
    lab = W.preset_sea(cfg)
    motion = W.make_base_motion(cfg, np.random.default_rng(5))
    zeta = W.synthesize(lab, np.random.default_rng(5), 100, cfg.waves.band_energy)
    t = np.linspace(0.0, 10.0, 201)
    np.testing.assert_allclose(motion(t)[:, 0], zeta.elevation(t), atol=1e-12)  # no down-scaling
    c_p = W.STANDARD_GRAVITY / lab.peak_frequency()
    zeta_dot = fd(zeta.elevation, t)
    np.testing.assert_allclose(motion(t)[:, 3], cfg.waves.pitch_scale * zeta_dot / c_p, atol=1e-9)


# --- the compiled table ------------------------------------------------------------------


def test_kernel_matches_direct_summation_60s_batched():
    dt, seconds = 1e-3, 60.0
    members = [sea(seed=s) for s in (11, 12, 13)]
    members.append(W.sinusoid_motion(0.05, 0.7, 0.3, 0.02, 1.3, -1.0, ramp_time=1.0))  # K = 2
    stream = W.make_stream(members, dt)
    assert isinstance(stream, W.BaseMotionStream) and stream.omega.shape == (4, 100)
    previous = stream.next(0)
    chunks = [previous]
    for n in [1, 37, 31, 32, 33] + [20] * 3000:
        table = stream.next(n)
        assert np.array_equal(table[:, 0], previous[:, -1])  # row 0 repeats the last row
        chunks.append(table[:, 1:])
        previous = table
    got = np.concatenate(chunks, axis=1)
    ticks = np.arange(got.shape[1]) * dt
    assert ticks[-1] >= seconds
    np.testing.assert_allclose(stream.t, ticks[-1], rtol=0, atol=1e-12)
    for i, member in enumerate(members):
        ref = member(ticks)
        err = np.abs(got[i] - ref).max(axis=0) / np.abs(ref).max(axis=0)
        assert err.max() < 1e-10, (i, err)


def test_member_table_gives_the_batched_numbers():
    """A compiled step advances each member alone (member_table, in parallel): the same bits
    as the batched call, and the other members untouched."""
    members = [sea(seed=s) for s in (21, 22, 23)]
    batched = W.BaseMotionStream(members, 1e-3)
    alone = W.BaseMotionStream(members, 1e-3)
    for n in (20, 20, 37, 1, 20):
        want = batched.next(n)
        got = np.full_like(want, np.nan)
        for b in (2, 0, 1):
            before = got.copy()
            W.member_table(alone.arrays, b, n, got)
            others = [i for i in range(3) if i != b]
            np.testing.assert_array_equal(got[others], before[others])
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(alone.tick, batched.tick)


def test_table_continues_and_to_arrays_round_trip():
    motion = sea(seed=2)
    arrays = motion.to_arrays()
    assert arrays.omega.shape == arrays.c_heave.shape == arrays.c_pitch.shape == (100,)
    assert arrays.c_heave.dtype == np.complex128 and arrays.ramp_time == 3.0
    arrays.omega[0] = -1.0  # a copy: the source is untouched
    assert motion.omega[0] > 0.0
    rebuilt = W.CosineSeries(motion.omega, motion.c_heave, motion.c_pitch, motion.ramp_time)
    np.testing.assert_array_equal(rebuilt.table(1.5, 1e-3, 40), motion.table(1.5, 1e-3, 40))
    t = 1.5 + np.arange(41) * 1e-3
    np.testing.assert_allclose(motion.table(1.5, 1e-3, 40), motion(t), rtol=0, atol=1e-12)


def test_stream_reset_starts_a_member_over():
    a, b = sea(seed=3), sea(seed=4)
    stream = W.BaseMotionStream([a, b], 1e-3)
    stream.next(500)
    stream.reset(0, b, t0=2.0)
    table = stream.next(10)
    np.testing.assert_allclose(table[0], b(2.0 + np.arange(11) * 1e-3), atol=1e-12)
    np.testing.assert_allclose(table[1], b(0.5 + np.arange(11) * 1e-3), atol=1e-12)
    with pytest.raises(ValueError, match="components"):
        W.BaseMotionStream([W.sinusoid_motion(0.1, 1, 0, 0, 1, 0)], 1e-3).reset(0, a)


# --- envelope ----------------------------------------------------------------------------

TIGHT = {
    "platform.heave_max": 0.02,
    "platform.heave_accel_max": 1.0,
    "platform.pitch_rate_max": 3.0 * DEG,
    "platform.pitch_accel_max": 60.0 * DEG,
}


def test_envelope_rule_is_seed_independent_and_predicts_the_statistics():
    cfg = load_config(overrides={**TIGHT, "waves.preset": "rough"})
    env = W.Envelope.from_config(cfg)
    lab = W.preset_sea(cfg)
    sig_h, sig_p = W.sea_sigmas(lab, cfg.waves.band_energy, cfg.waves.pitch_scale)
    s_h = W.envelope_factor(sig_h, env.heave, env.sigmas)
    s_p = W.envelope_factor(sig_p, env.pitch, env.sigmas)
    assert s_h < 1.0 and s_p < 1.0
    # k σ of the binding quantity meets its limit, the others stay inside
    assert np.max(env.sigmas * s_h * sig_h / env.heave) == pytest.approx(1.0, rel=1e-12)
    assert np.max(env.sigmas * s_p * sig_p / env.pitch) == pytest.approx(1.0, rel=1e-12)
    kw = {"n_components": 100, "band_energy": cfg.waves.band_energy,
          "pitch_scale": cfg.waves.pitch_scale, "ramp_time": 0.0}  # fmt: skip
    samples = []
    for seed in range(300):
        m = W.sea_motion(lab, np.random.default_rng(seed), env, **kw)
        zeta = W.synthesize(lab, np.random.default_rng(seed), 100, cfg.waves.band_energy)
        np.testing.assert_allclose(m.c_heave, s_h * zeta.coefficients(), rtol=1e-13)
        samples.append(m(np.random.default_rng(seed + 1000).uniform(0.0, 2000.0, 100)))
    std = np.sqrt(np.mean(np.concatenate(samples) ** 2, axis=0))
    np.testing.assert_allclose(std, np.concatenate([s_h * sig_h, s_p * sig_p]), rtol=0.03)


@pytest.mark.parametrize("preset", ["calm", "moderate", "rough"])
@pytest.mark.parametrize("tight", [False, True])
def test_envelope_respected_at_every_tick(preset, tight):
    cfg = load_config(overrides={"waves.preset": preset, **(TIGHT if tight else {})})
    env = W.Envelope.from_config(cfg)
    limits = np.array(env.heave + env.pitch)
    n = round(cfg.sim.episode_duration / cfg.sim.dt_ctrl)
    for seed in range(5):
        motion = W.make_base_motion(cfg, np.random.default_rng(seed))
        peaks = np.abs(motion.table(0.0, cfg.sim.dt_ctrl, n)).max(axis=0)
        assert np.all(peaks <= limits * (1.0 + 1e-12)), (seed, peaks / limits)


def test_sinusoid_beyond_the_envelope_is_scaled_to_it():
    over = {"waves.kind": "sinusoid", "waves.sinusoid.heave_amplitude": 0.3,
            "waves.ramp_time": 0.0, "sim.episode_duration": 10.0}  # fmt: skip
    cfg = load_config(overrides=over)
    motion = W.make_base_motion(cfg, np.random.default_rng(0))
    peak = np.abs(motion.table(0.0, 1e-3, 10000)).max(axis=0)
    assert peak[0] == pytest.approx(cfg.platform.heave_max, rel=1e-12)
    assert peak[3] == pytest.approx(cfg.waves.sinusoid.pitch_amplitude, rel=1e-9)  # untouched


# --- other sources -----------------------------------------------------------------------


def test_sinusoid_closed_form():
    a_h, f_h, ph_h, a_p, f_p, ph_p = 0.05, 0.4, 0.2, 0.03, 0.9, -0.7
    motion = W.sinusoid_motion(a_h, f_h, ph_h, a_p, f_p, ph_p)
    t = np.linspace(0.0, 7.0, 99)
    wh, wp = 2 * math.pi * f_h, 2 * math.pi * f_p
    ch, sh = np.cos(wh * t + ph_h), np.sin(wh * t + ph_h)
    cp, sp = np.cos(wp * t + ph_p), np.sin(wp * t + ph_p)
    ref = np.stack([a_h * ch, -a_h * wh * sh, -a_h * wh**2 * ch,
                    a_p * cp, -a_p * wp * sp, -a_p * wp**2 * cp], axis=1)  # fmt: skip
    np.testing.assert_allclose(motion(t), ref, atol=1e-14)
    np.testing.assert_allclose(motion.table(0.0, 7.0 / 98, 98), ref, atol=1e-14)


@pytest.mark.parametrize("kind", ["jonswap", "sinusoid"])
def test_config_kinds_build_their_source(kind):
    motion = sea(seed=0, **{"waves.kind": kind})
    assert isinstance(motion, W.CosineSeries)
    assert motion.omega.size == (100 if kind == "jonswap" else 2)
    assert_derivatives_match(motion, np.linspace(0.0123, 10.0, 200))


def write_csv(path, t, h, phi, header="t,h,phi"):
    rows = "\n".join(f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, h, phi, strict=True))
    path.write_text(f"{header}\n{rows}\n")
    return path


def recording(n=400, duration=80.0):
    steps = np.random.default_rng(0).uniform(0.5, 1.5, n - 1)  # uneven sampling
    t = 100.0 + duration * np.concatenate([[0.0], np.cumsum(steps)]) / steps.sum()  # not at 0
    return t, 0.05 * np.sin(0.9 * t) + 0.01 * np.cos(2.3 * t), 0.03 * np.cos(0.7 * t)


def test_csv_matches_natural_cubic_spline(tmp_path):
    t, h, phi = recording()
    motion = W.RecordedMotion.from_csv(write_csv(tmp_path / "m.csv", t, h, phi))
    assert motion.duration == pytest.approx(80.0)
    s_h = CubicSpline(t - t[0], h, bc_type="natural")
    s_p = CubicSpline(t - t[0], phi, bc_type="natural")
    q = np.linspace(0.0, 80.0, 1001)
    ref = np.stack([s_h(q), s_h(q, 1), s_h(q, 2), s_p(q), s_p(q, 1), s_p(q, 2)], axis=1)
    np.testing.assert_allclose(motion(q), ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(motion.table(1.0, 0.01, 100), motion(1.0 + np.arange(101) * 0.01))
    stream = W.make_stream([motion], 0.01)
    assert isinstance(stream, W.TableStream)
    first, second = stream.next(50), stream.next(50)
    both = np.concatenate([first[0], second[0, 1:]])
    np.testing.assert_allclose(both, motion(np.arange(101) * 0.01), rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="outside the recording"):
        motion(81.0)


def test_csv_degrees_ramp_and_derivatives(tmp_path):
    t, h, phi = recording()
    path = write_csv(tmp_path / "deg.csv", t, h, np.degrees(phi), header=" T , H , Phi_Deg ")
    deg = W.RecordedMotion.from_csv(path, ramp_time=2.0)
    rad = W.RecordedMotion(t - t[0], h, phi, ramp_time=2.0)
    q = np.linspace(0.0, 79.0, 300)
    np.testing.assert_allclose(deg(q), rad(q), atol=1e-14)
    assert np.array_equal(deg(0.0), np.zeros(6))
    assert_derivatives_match(deg, np.linspace(0.0123, 79.0, 300))


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("time,h,phi\n0,0,0\n", "header"),
        ("t,h\n0,0\n", "header"),
        ("t,h,phi\n0,0,0\n1,0,0\n2,x,0\n3,0,0\n4,0,0\n", "line 4: expected 3 finite numbers"),
        ("t,h,phi\n0,0,0\n1,0,0,0\n2,0,0\n3,0,0\n", "line 3: expected 3"),
        ("t,h,phi\n0,0,0\n1,0,nan\n2,0,0\n3,0,0\n", "line 3: expected 3 finite"),
        ("t,h,phi\n0,0,0\n1,0,0\n2,0,0\n", "3 data rows, need at least 4"),
        ("t,h,phi\n0,0,0\n1,0,0\n# note\n1,0,0\n3,0,0\n", "line 5: time 1.0 does not increase"),
        ("", "header"),
    ],
)
def test_csv_errors_name_file_and_line(tmp_path, text, needle):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=needle) as info:
        W.RecordedMotion.from_csv(path)
    assert str(path) in str(info.value)


def test_csv_from_config(tmp_path):
    t, h, phi = recording(duration=80.0)
    path = write_csv(tmp_path / "m.csv", t, h, phi)
    motion = sea(**{"waves.kind": "csv", "waves.csv_path": str(path)})
    assert isinstance(motion, W.RecordedMotion) and motion.ramp_time == 3.0
    with pytest.raises(ConfigError, match=r"waves\.csv_path: empty"):
        sea(**{"waves.kind": "csv"})
    with pytest.raises(ConfigError, match=r"shorter than sim\.episode_duration"):
        sea(**{"waves.kind": "csv", "waves.csv_path": str(path), "sim.episode_duration": 90.0})
    with pytest.raises(ConfigError, match="cannot read"):
        sea(**{"waves.kind": "csv", "waves.csv_path": str(tmp_path / "none.csv")})


# --- presets -----------------------------------------------------------------------------


def test_presets_are_froude_scaled_and_ordered():
    cfg = load_config()
    rows = {r["preset"]: r for r in W.seastate_summary(cfg)}
    assert set(rows) == {"calm", "moderate", "rough"}
    for name, row in rows.items():
        p = cfg.waves.presets[name]
        lab = W.preset_sea(cfg, name)
        assert lab.hs == pytest.approx(p.hs / p.scale) == row["hs_lab"]
        assert lab.t1 == pytest.approx(p.t1 / math.sqrt(p.scale)) == row["t1_lab"]
        tp_over_t1 = 2.0 * math.pi / (0.8 * 689.97) ** 0.25  # MPM
        assert row["tp_lab"] == pytest.approx(tp_over_t1 * lab.t1, rel=1e-12)
        assert row["heave_factor"] == row["pitch_factor"] == 1.0  # defaults fit the envelope
        assert row["std_h"] == pytest.approx(lab.hs / 4.0, rel=0.01)  # 99 % band: σ = 0.995 H/4
    assert rows["calm"]["std_h"] < rows["moderate"]["std_h"] < rows["rough"]["std_h"]
    assert rows["calm"]["std_hd"] < rows["moderate"]["std_hd"] < rows["rough"]["std_hd"]
    assert 0.1 <= rows["moderate"]["std_hd"] <= 0.3  # tool-point speeds of order 0.1-0.3 m/s
    with pytest.raises(ConfigError, match=r"waves\.preset"):
        W.preset_sea(cfg, "hurricane")


# --- command line ------------------------------------------------------------------------


def test_cli_seastates_writes_the_png_atomically(tmp_path, capsys):
    from heave_gym.cli import main

    out = tmp_path / "figs"
    assert main(["seastates", "--out", str(out), "--seed", "3", "--duration", "4"]) == 0
    printed = capsys.readouterr().out
    png = out / "seastates.png"
    assert f"wrote {png}" in printed and "| moderate | 2.5 | 7.5 | 25 |" in printed
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in out.iterdir()] == ["seastates.png"]  # no temporary left behind
    assert png.stat().st_mode & 0o644 == 0o644  # readable by all, as a normal file


def test_cli_usage_errors(tmp_path, capsys):
    from heave_gym.cli import main

    with pytest.raises(SystemExit) as info:
        main(["seastates", "--help"])
    assert info.value.code == 0 and "--duration" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["seastates", "--duration", "-1"])
    bad = tmp_path / "bad.yaml"
    bad.write_text("waves:\n  preset: hurricane\n")
    assert main(["seastates", "--config", str(bad), "--out", str(tmp_path)]) == 2
    assert "waves.preset" in capsys.readouterr().err
