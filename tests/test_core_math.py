"""Small pieces of the compiled core checked against closed forms."""

import numpy as np
import pytest

from heave_gym.core import hermite5, solve_sym3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hermite5_reproduces_any_quintic(seed):
    rng = np.random.default_rng(seed)
    coef = rng.normal(size=6)  # f(t) = sum c_k t^k, a quintic is reproduced exactly
    p = np.polynomial.Polynomial(coef)
    dp, ddp = p.deriv(), p.deriv(2)
    t0, span = 0.3, 1.0e-3 * (1 + seed)
    ends = [(p(t), dp(t), ddp(t)) for t in (t0, t0 + span)]
    for s in np.linspace(0.0, 1.0, 9):
        f, fd, fdd = hermite5(s, span, *ends[0], *ends[1])
        t = t0 + s * span
        assert f == pytest.approx(p(t), rel=1e-12, abs=1e-12)
        assert fd == pytest.approx(dp(t), rel=1e-8, abs=1e-8)
        assert fdd == pytest.approx(ddp(t), rel=1e-6, abs=1e-6)


def test_hermite5_on_a_wave_tick():
    w, span, t0 = 2.0 * np.pi / 1.7, 1.0e-3, 12.345
    ends = [(np.cos(w * t), -w * np.sin(w * t), -w * w * np.cos(w * t)) for t in (t0, t0 + span)]
    for s in (0.125, 0.5, 0.875):
        t = t0 + s * span
        f, fd, fdd = hermite5(s, span, *ends[0], *ends[1])
        assert abs(f - np.cos(w * t)) < 1e-15 * 10
        assert abs(fd + w * np.sin(w * t)) < 1e-11
        assert abs(fdd + w * w * np.cos(w * t)) < 1e-7


def test_solve_sym3_matches_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=(3, 3))
        m = a @ a.T + 0.1 * np.eye(3)
        r = rng.normal(size=3)
        out = solve_sym3(m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2], *r)
        np.testing.assert_allclose(out, np.linalg.solve(m, r), rtol=1e-10, atol=1e-12)
