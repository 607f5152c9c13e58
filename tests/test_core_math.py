"""Small pieces of the compiled core checked against closed forms."""

import os
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from heave_gym._jit import borrow, keep_alive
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


def test_borrowed_arrays_share_the_data_and_shape_of_their_owners():
    """heave_gym._jit.borrow: the same memory, shape and strides (writes reach the owner),
    through nested tuples; scalars pass unchanged."""

    @njit
    def write_through(a, pair):
        b, (c, k) = borrow((a, pair))
        owned = np.zeros(4)
        d = borrow(owned)
        d[1:3] = 2.0
        b[0, 1] = 5.0
        c[1::2] = d[1:3]
        total = d.sum()
        keep_alive(owned)
        return b.shape[0] * 100 + b.shape[1] * 10 + k, total, c.strides[0]

    a, c = np.zeros((2, 3)), np.zeros(10)[::2]
    assert write_through(a, (c, 7)) == (237, 4.0, 16)
    assert a[0, 1] == 5.0 and a.sum() == 5.0
    assert c.tolist() == [0.0, 2.0, 0.0, 2.0, 0.0]


CLOSED_LOOP_ALLOCATIONS = """
import sys, gymnasium as gym, numpy as np, heave_gym
from numba.core.runtime import rtsys
env = gym.make("HeaveComp-v0")
faults = [{"kind": "spool_stuck", "target": "2", "onset": 0.1}] if sys.argv[1] == "1" else None
env.reset(seed=0, options={"faults": faults})
a = np.zeros(env.action_space.shape, np.float32)
env.step(a)
before = rtsys.get_allocation_stats()
for _ in range(30):
    env.step(a)
after = rtsys.get_allocation_stats()
print(after.alloc - before.alloc, after.free - before.free,
      after.mi_alloc - before.mi_alloc, after.mi_free - before.mi_free)
"""


@pytest.mark.parametrize("faulty", [False, True])
@pytest.mark.slow(seconds=10)
def test_the_compiled_step_frees_what_it_allocates(faulty):
    """The closed loop runs on borrowed arrays (heave_gym._jit.borrow) beside work arrays it
    allocates: every allocation of a step is freed by its end (numba's allocation counts),
    with and without faults (which use a work array of their own)."""
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    argv = [sys.executable, "-c", CLOSED_LOOP_ALLOCATIONS, str(int(faulty))]
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=900, check=True)
    alloc, free, mi_alloc, mi_free = map(int, done.stdout.split())
    assert alloc > 0 and mi_alloc > 0  # the counts are on: the step allocates its work arrays
    assert (alloc, mi_alloc) == (free, mi_free)
