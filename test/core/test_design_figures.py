"""Design figures against thesis Chapters 2-3 (issue 2: within 1 %) and closed forms."""
import numpy as np
import pytest

from hfd_control.core.allocator_design import PbDesign, design_pb, theta_polynomial
from hfd_control.core.lti import poly_mirror
from hfd_control.core.plant import MotorParams, PlantParams
from hfd_control.core.ratio import (beta_causal, beta_star, efficiency_ratio, feedforward_zeros,
                                    kff_min, proxy_factors, proxy_factors_general, psi_closed_form)
from hfd_control.design import design_figures
from hfd_control.core.scenario import Scenario

P, M = PlantParams(), MotorParams()


def test_beta_magnitudes():
    # thesis §2.3.4 / docs/design_basis.md §3: |β(0)| = 50.3 dB, |β(j120π)| = 23.5 dB
    b = beta_causal(P, M, np.array([0.0, 120 * np.pi]))
    assert 20 * np.log10(abs(b[0])) == pytest.approx(50.3, rel=0.01)
    assert 20 * np.log10(abs(b[1])) == pytest.approx(23.5, rel=0.01)
    # β(0) = γ exactly (eq. 2.14: G21(0) = G22(0) = k/...), γ = 328.8 (§2.3.2)
    assert abs(b[0]) == pytest.approx(M.gamma, rel=1e-12)
    assert M.gamma == pytest.approx(328.8, rel=1e-3)


def test_beta_star_is_adjoint_of_beta():
    # eq. (2.14): β* = γ (G22⁻¹ G21)* -> on jω the complex conjugate of β
    w = 2 * np.pi * np.array([0.5, 10.0, 43.0, 200.0])
    np.testing.assert_allclose(beta_star(P, M, w), np.conj(beta_causal(P, M, w)), rtol=1e-12)


def test_gff_zeros_and_kff():
    # thesis §2.4.1: NMP zeros of G_ff at 196 ± 314j; G_ff-neo⁻¹ stable for K_ff >= 30.3
    z = feedforward_zeros(P, M)
    nmp = z[z.real > 0]
    assert len(nmp) == 2
    assert nmp.real.max() == pytest.approx(196, rel=0.01)
    assert np.abs(nmp.imag).max() == pytest.approx(314, rel=0.01)
    assert kff_min(P, M) == pytest.approx(30.3, rel=0.01)


def test_psi_matches_closed_form_and_factorises_pi():
    f = proxy_factors(P, M)
    # eq. (3.34) closed form, relative agreement to rounding
    np.testing.assert_allclose(f.psi, psi_closed_form(P, M), rtol=1e-9)
    # ψ(−s) ψ(s) = Π (eq. 3.33)
    # (odd coefficients are 0: compare to 1e-9 of the largest coefficient)
    np.testing.assert_allclose(np.polymul(poly_mirror(f.psi), f.psi), f.pi, rtol=0,
                               atol=1e-9 * np.abs(f.pi).max())
    # thesis §3.4.1: poles of β1, β2 at −226 ± 204j rad/s
    r = f.psi_roots
    assert r.real.max() == pytest.approx(-226, rel=0.01)
    assert np.abs(r.imag).max() == pytest.approx(204, rel=0.01)


def test_general_factorisation_with_cross_weight():
    # R with R12 != 0: Π(jω) = |G2n|² R11 − 2 R12 Re(G2n* G1n) + |G1n|² R22 > 0 and ψ*ψ = Π
    R = np.array([[2.0, 0.3], [0.3, 1.0]])
    f = proxy_factors_general([1.0, 2.0], [1.0, 1.0, 5.0], R)
    np.testing.assert_allclose(np.polymul(poly_mirror(f.psi), f.psi), f.pi, rtol=0,
                               atol=1e-12 * np.abs(f.pi).max())
    assert np.all(f.psi_roots.real < 0)


def test_proxy_energy_identity_in_frequency_domain():
    # eq. (3.12)-(3.13): for δu in the null space, δuᴴ R δu = |u_D|² with u_D = β2 δu1 − β1 δu2
    f = proxy_factors(P, M)
    w = 2 * np.pi * np.logspace(-1, 3, 50)
    s = 1j * w
    alpha = np.exp(1j * w / 7) * (1 + w / 100)          # arbitrary null-space coordinate
    du1 = -np.polyval(P.g2n, s) * alpha
    du2 = np.polyval(P.g1n, s) * alpha
    b1 = np.polyval(f.beta1_num, s) / np.polyval(f.psi, s)
    b2 = np.polyval(f.beta2_num, s) / np.polyval(f.psi, s)
    ud = b2 * du1 - b1 * du2
    R = M.R
    dj = R[0, 0] * abs(du1) ** 2 + R[1, 1] * abs(du2) ** 2
    np.testing.assert_allclose(abs(ud) ** 2, dj, rtol=1e-9)


def test_mode_and_rbeta_differences_from_thesis_are_stable():
    # docs/design_basis.md §3: model mode 43.0 Hz (thesis quotes the *measured* 41 Hz); worst
    # R_β = 0.66 near
    # 66 Hz (thesis: 0.85 at 89 Hz) — reproduced by an independent check, not fitted.
    assert P.mode_hz() == pytest.approx(43.0, abs=0.05)
    w = 2 * np.pi * np.logspace(-1, 3, 40001)
    rb = efficiency_ratio(P, M, w)
    assert rb.min() == pytest.approx(0.66, abs=0.005)
    assert w[np.argmin(rb)] / (2 * np.pi) == pytest.approx(66, abs=1.0)
    assert np.all(rb <= 1 + 1e-12)   # β* is optimal: never worse than β


def test_kal_from_theta_roots():
    # docs/design_basis.md §3: with D_d(0) = k, K_AL = 270 puts a root of θ at +0.48 ± 55j
    d = design_pb(P, M, PbDesign())
    r270 = np.roots(theta_polynomial(d.d_d, d.w_d_den, 20 * np.pi, d.psi, 270.0))
    top = r270[np.argmax(r270.real)]
    assert top.real == pytest.approx(0.48, abs=0.01)
    assert abs(top.imag) == pytest.approx(55.3, abs=0.5)
    # the chosen gain has the stated 6 dB margin and a stable θ
    assert d.k_al == pytest.approx(d.k_crit / 2, rel=1e-12)
    assert np.all(d.theta_roots.real < 0)
    rc = np.roots(theta_polynomial(d.d_d, d.w_d_den, 20 * np.pi, d.psi, d.k_crit * 1.001))
    assert rc.real.max() > 0


def test_design_cli_keys():
    fig = design_figures(Scenario())
    for key in ('beta_dc_db', 'beta_60hz_db', 'gff_zeros', 'kff_min', 'psi_roots', 'mode_hz',
                'rbeta_min', 'rbeta_min_hz', 'K_AL', 'theta_roots'):
        assert key in fig
    assert all(len(z) == 2 for z in fig['psi_roots'])
