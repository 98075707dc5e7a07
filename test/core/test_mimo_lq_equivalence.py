"""Thesis Ch. 5: with known disturbance dynamics the LQ controller's inputs lie in the optimal
control subspace (Theorems 1-3, eq. 5.5, 5.9-5.13, 5.14-5.15, 5.30, 5.38), i.e. they equal
OCS allocation of the same output effort and their proxy u_D (eq. 4.12) is zero."""
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are, solve_sylvester

from hfd_control.core.mimo.coprime import numerator_matrix, right_coprime_fraction
from hfd_control.core.mimo.spectral import proxy_design

A = np.array([[-0.157, -0.094], [-0.416, -0.45]])      # eq. (4.31), Hurwitz
B = np.array([[0.87, 0.253, 0.743], [0.39, 0.354, 0.65]])
C = np.array([[0.0, 1.0]])
Bd = B[:, [0]]                                           # G_d = G(:, 1), §4.4
R = np.diag([100.0, 1.0, 1.0])
Qy = np.array([[1.0]])


def lq_steady_state(E, Bd_exo):
    """Theorem 1: u = −R⁻¹Bᵀ(P1 x + P2 d) with ḋ = E d; steady state x = P4 d (eq. 5.30)."""
    Q = C.T @ Qy @ C                                               # eq. (5.7)
    P1 = solve_continuous_are(A, B, Q, R)                          # eq. (5.10)
    Acl = A - B @ np.linalg.solve(R, B.T @ P1)                     # eq. (5.13)
    P2 = solve_sylvester(Acl.T, E, -P1 @ Bd_exo)                   # eq. (5.11)
    Bcl = Bd_exo - B @ np.linalg.solve(R, B.T @ P2)                # eq. (5.28)
    P4 = solve_sylvester(-Acl, E, Bcl)                             # eq. (5.30): P4 E − Acl P4
    Um = -np.linalg.solve(R, B.T @ (P1 @ P4 + P2))                 # eq. (5.32), steady part
    return Um, C @ P4


@pytest.fixture(scope='module')
def proxy():
    NG, _ = numerator_matrix(A, B, C, np.zeros((1, 3)))
    return proxy_design(right_coprime_fraction(NG), R)


def G(s):
    return C @ np.linalg.solve(s * np.eye(2) - A, B)


def test_step_disturbance_lq_equals_static_ocs(proxy):
    """E = 0 (constant d): the LQ steady input equals the least-energy input with the same
    DC output effort, R⁻¹G(0)ᵀ(G(0)R⁻¹G(0)ᵀ)⁻¹(y − G_d(0) d), and u = R⁻¹G*Q_y(y_d − y)
    (eq. 5.14-5.15 at s = 0, y_d = 0); its proxy is zero (eq. 4.9 ⇔ u_D = 0)."""
    Um, Ym = lq_steady_state(np.zeros((1, 1)), Bd)
    u, y = Um[:, 0], Ym[:, 0]
    G0 = G(0.0)
    Gd0 = C @ np.linalg.solve(-A, Bd)
    target = y - Gd0[:, 0]
    Ri = np.linalg.inv(R)
    u_ocs = Ri @ G0.T @ np.linalg.solve(G0 @ Ri @ G0.T, target)
    assert np.allclose(u, u_ocs, rtol=1e-9, atol=1e-12)
    assert np.allclose(u, Ri @ G0.T @ Qy @ (-y), rtol=1e-9, atol=1e-12)      # eq. (5.38)
    assert np.abs(proxy.proxy_response(0.0) @ u).max() < 1e-9 * np.abs(u).max()


@pytest.mark.parametrize('f_hz', [0.1, 1.0])
def test_sine_disturbance_lq_in_the_ocs(proxy, f_hz):
    """E = [[0, ω], [−ω, 0]], d = [sin ωt, cos ωt] (the first enters the plant): the LQ input
    phasor equals R⁻¹ G*(jω) Q_y (−y) (Theorems 2-3, eq. 5.38) and has a zero proxy."""
    w = 2 * np.pi * f_hz
    E = np.array([[0.0, w], [-w, 0.0]])
    Um, Ym = lq_steady_state(E, np.hstack([Bd, np.zeros((2, 1))]))
    d_phasor = np.array([-1j, 1.0])                  # sin = Re(−j e^{jωt}), cos = Re(e^{jωt})
    u, y = Um @ d_phasor, Ym @ d_phasor
    G_adj = G(-1j * w).T                              # G*(jω) = Gᵀ(−jω), eq. (5.22)
    u_ca = np.linalg.solve(R, G_adj @ Qy @ (-y))
    assert np.allclose(u, u_ca, rtol=1e-9, atol=1e-12 * np.abs(u).max())
    ud = proxy.proxy_response(1j * w) @ u
    assert np.abs(ud).max() < 1e-9 * np.abs(u).max()
    # and it is not trivially so: the no-allocation LQG-like split u = [u1, u2, 0] with the
    # same output has a proxy of the order of the input
    u_bad = np.array([u.sum(), 0, 0])
    assert np.abs(proxy.proxy_response(1j * w) @ u_bad).max() > 0.1 * np.abs(u_bad).max()
