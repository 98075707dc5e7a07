"""Feedforward of thesis §2.4.1/§2.5 (eq. 2.20-2.29, 2.46; Table 2.2)."""
import numpy as np
import pytest
from scipy import integrate

from hfd_control.core.errors import ConfigError, DesignError
from hfd_control.core.feedforward import (FeedforwardBlock, FeedforwardConfig, FeedforwardDesign,
                                          evaluate, min_damping, table_2_2_limits)
from hfd_control.core.plant import MotorParams, PlantParams
from hfd_control.core.ratio import beta_causal
from hfd_control.core.trajectory import profile

P, M = PlantParams(), MotorParams()
L = table_2_2_limits()


def _run(kind, k_ff=0.0):
    return evaluate(FeedforwardDesign(P, M, FeedforwardConfig(kind, k_ff)), L, 1e-4, 0.1)


def test_rb_table_2_2_and_closed_form():
    r = _run('rb')
    # thesis Table 2.2, RB FF: 3.967 / 7.398 / 11.365 J; the issue asks for 1 % on the total
    assert r.E_J == pytest.approx(11.365, rel=0.01)
    assert r.E1_J == pytest.approx(3.967, rel=0.01)
    assert r.E2_J == pytest.approx(7.398, rel=0.01)
    # independent: eq. (2.46) u_i = m_i a + b_i v from the analytic profile, adaptive quadrature
    # over each snap piece (the integrand is a polynomial there)
    knots = sorted({sum(c) for c in _subsets(L.windows)})
    e = np.zeros(2)
    for a, b in zip(knots[:-1], knots[1:]):
        for i, (m, bb, km) in enumerate(((P.m1, P.b1, M.Km1), (P.m2, P.b2, M.Km2))):
            def f(t):
                _, v, acc = profile(L, np.array([t]))
                return ((m * acc[0] + bb * v[0]) / km) ** 2
            e[i] += integrate.quad(f, a, b, epsabs=0, epsrel=1e-10)[0]
    np.testing.assert_allclose([r.E1_J, r.E2_J], e, rtol=1e-6)
    assert r.max_err_nm < 1e-3          # z_r1 = z_r2 = y_d: the plant moves as one rigid body


def _subsets(w):
    from itertools import combinations
    for r in range(5):
        for c in combinations(w, r):
            yield c


def test_neo_perfect_tracking_and_below_rb():
    rb = _run('rb')
    for k in (50.0, 1000.0):
        r = _run('neo', k)
        # eq. (2.20): perfect tracking on the model; issue: <= 1 nm
        assert r.max_err_nm <= 1.0
        # thesis §2.5: a well-damped K_ff (ζ_min >= 0.07 here) needs less heat than RB FF
        d = FeedforwardDesign(P, M, FeedforwardConfig('neo', k))
        assert min_damping(d.poles) > 0.07
        assert r.E_J < 0.5 * rb.E_J


def test_neo_kff_1000_table_2_2():
    # thesis Table 2.2, NEO FF K_ff = 1000: 3.242 / 0.001 / 3.243 J (not fitted: exact evaluation)
    r = _run('neo', 1000.0)
    assert r.E_J == pytest.approx(3.243, rel=0.01)
    assert r.E2_J == pytest.approx(0.001, abs=0.0005)


def test_neo_kff_30_3_rings():
    # §2.5: K_ff = 30.3 sits at K_ff,min = 30.25: damping ~1e-3, the ringing outlives the move,
    # so the heat to t = ∞ exceeds the heat of the plotted window and RB FF's
    d = FeedforwardDesign(P, M, FeedforwardConfig('neo', 30.3))
    assert min_damping(d.poles) < 0.002
    r = _run('neo', 30.3)
    assert r.E_J > 1.5 * r.e_cum[-1].sum() > 1.5 * 11.365


def test_neo_ratio_is_kff_plus_beta():
    # eq. (2.26): u_ff1 = (K_ff + β) u_ff2 at every frequency
    d = FeedforwardDesign(P, M, FeedforwardConfig('neo', 100.0))
    n = d.n_filter
    for w in (3.0, 2 * np.pi * 43.0, 2000.0):
        s = 1j * w
        x = np.linalg.solve(s * np.eye(n) - d.A[:n, :n], d.B_v[:n])
        u = d.C_u[:, :n] @ x + d.D_v + s * d.D_a
        assert u[0] / u[1] == pytest.approx(100.0 + beta_causal(P, M, np.array([w]))[0],
                                            rel=1e-8)


def test_online_block_matches_exact():
    # the causal Hermite update is exact between snap breakpoints: within 1e-4 of the peak force
    for kind, k in (('rb', 0.0), ('neo', 1000.0)):
        d = FeedforwardDesign(P, M, FeedforwardConfig(kind, k))
        r = evaluate(d, L, 1e-4, 0.05)
        _, v, a = profile(L, r.t)
        b = FeedforwardBlock(d, 1e-4)
        u = np.array([b.step(vi, ai) for vi, ai in zip(v, a)])
        assert np.abs(u - r.u).max() < 1e-4 * np.abs(r.u).max()
        # z_r (eq. 2.29): the plant copy's table position is the reference
        assert abs(b.z_ref[1] - L.stroke) < 1e-9


def test_bad_config():
    with pytest.raises(ConfigError, match='controller.feedforward'):
        FeedforwardConfig('zpetc')
    with pytest.raises(ConfigError, match='controller.k_ff'):
        FeedforwardConfig('neo', -1.0)
    # eq. (2.28): below K_ff,min = 30.25 the inverse has unstable poles
    with pytest.raises(DesignError, match='K_ff must be >= K_ff,min'):
        FeedforwardDesign(P, M, FeedforwardConfig('neo', 20.0))
