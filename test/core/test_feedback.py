"""State feedback designs of thesis §2.4.2/§2.5.1 (eq. 2.30-2.50; Tables 2.3-2.4)."""
import numpy as np
import pytest
from scipy import signal

from hfd_control.core.feedback import (W60, ExtendedModel, FeedbackSpec, MatchedStructure,
                                       cached_designs, powers_2_50)
from hfd_control.core.plant import MotorParams, PlantParams
from hfd_control.core.ratio import beta_causal

P, M = PlantParams(), MotorParams()


@pytest.fixture(scope='module')
def designs():
    return cached_designs(P, M)          # ~30 s, once


def test_all_loops_stable(designs):
    for key, f in designs.figures.items():
        assert f['stable'], key                      # model loop (eq. 2.31 with G_m)
        assert f['stable_sampled'], key              # ZOH plant at 10 kHz, u[k] = −K x[k]
    for key in ('full_state', 'ee_direct', 'ee_indirect'):
        assert designs.figures[key]['stable_lowpass'], key     # with the 1 kHz Butterworth


def test_sd_matched(designs):
    # §2.5.1: S_d of EE direct/indirect equal to Ŝ_d; issue: within 1 % from 0.1 Hz to 1 kHz
    for key in ('ee_direct', 'ee_indirect'):
        assert designs.figures[key]['sd_max_rel_dev'] < 0.01
    # eq. (2.36): the numerator fixes K12, K14; the s⁴ coefficient then K25 (as in Table 2.3)
    K = {k: np.array(v) for k, v in designs.gains.items()}
    for key in ('ee_direct', 'ee_indirect'):
        np.testing.assert_allclose(K[key][0, [1, 3]], K['full_state'][0, [1, 3]], rtol=1e-12)
        assert K[key][1, 4] == pytest.approx(K['full_state'][1, 4], rel=1e-8)


def test_ee_direct_meets_beta(designs):
    # eq. (2.39)/(2.41): |S_u1/S_u2| = |β| at ω = 0 (thesis: 50.3 dB) with one gain; the exact
    # solution of all three equations also meets 23.5 dB at 120π but destabilises the design
    # loop, so EE direct is eq. (2.43)'s constrained least squares (thesis: 32 dB at 60 Hz)
    b = 20 * np.log10(np.abs(beta_causal(P, M, np.array([0.0, W60]))))
    f = designs.figures['ee_direct']
    assert f['ratio_db_0'] == pytest.approx(b[0], abs=0.01)
    assert f['stable_lowpass']
    ex = designs.figures['ee_direct_exact']
    assert ex['ratio_db_0'] == pytest.approx(b[0], abs=0.01)
    assert ex['ratio_db_60hz'] == pytest.approx(b[1], abs=0.01)
    assert not ex['stable_lowpass']


def test_ee_designs_use_less_power(designs):
    # Table 2.4: EE direct −60 %, EE indirect −33 % against the full-state design (eq. 2.50)
    p = {k: f['P_W'] for k, f in designs.figures.items()}
    assert p['ee_direct'] < 0.6 * p['full_state']
    assert p['ee_indirect'] < 0.8 * p['full_state']


def test_hinf_norm_grid_vs_exact(designs):
    # the grid peak of |W_e S_d| against python-control's H∞ norm (slycot ab13dd): 1 %
    f = designs.figures['full_state']
    if f['hinf_norm_exact'] is None:
        pytest.skip('slycot not available')
    assert f['hinf_norm'] == pytest.approx(f['hinf_norm_exact'], rel=0.01)


def test_powers_2_50_against_time_simulation(designs):
    # eq. (2.50) is the steady-state mean heat power for d2 = 200 + 200 sin(120πt) (eq. 2.48):
    # simulate the model loop (scipy lsim) and average the last 0.5 s (30 periods)
    model = designs.model
    K = designs.gains['ee_direct']
    A, Bd, _ = model.closed_loop(K)
    t = np.arange(0, 1.5, 1e-5)
    d2 = 200 + 200 * np.sin(W60 * t)
    sys = signal.StateSpace(A, Bd[:, None], -K, np.zeros((2, 1)))
    _, u, _ = signal.lsim(sys, d2, t)
    tail = t >= 1.0
    p_sim = np.mean((u[tail] / np.array([M.Km1, M.Km2])) ** 2, axis=0)
    np.testing.assert_allclose(powers_2_50(model, M, K), p_sim, rtol=0.005)


def test_charpoly_constant_term_eq_2_37(designs):
    # eq. (2.37): â_cl,0 = k (K11 + K21) − K11 K22 + K12 K21, over â_cl,5 = m1 m2
    model = ExtendedModel(P, FeedbackSpec())
    K = designs.gains['full_state']
    a0 = P.k * (K[0, 0] + K[1, 0]) - K[0, 0] * K[1, 1] + K[0, 1] * K[1, 0]
    assert model.charpoly(K)[-1] * P.m1 * P.m2 == pytest.approx(a0, rel=1e-6)


def test_matched_structure_keeps_poles(designs):
    # any first row (K11, K13, K15) with the solved second row keeps the benchmark's poles
    ms = MatchedStructure(designs.model, designs.gains['full_state'])
    K = ms.gains([0.3, -0.2, 0.5])
    np.testing.assert_allclose(np.sort_complex(designs.model.poles(K)),
                               np.sort_complex(designs.model.poles(ms.K_hat)), rtol=1e-6)
