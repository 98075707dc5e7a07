"""MIMO proxy (thesis §4.2, §4.4): coprime fraction, Π, Ψ, β against eq. (4.33)-(4.36), and
the HFD as the n = 2 case of the same code (against core/ratio.py, eq. 3.3/3.33)."""
import numpy as np
import pytest

from hfd_control.core.mimo import polymat as pm
from hfd_control.core.mimo.coprime import numerator_matrix, right_coprime_fraction
from hfd_control.core.mimo.spectral import cancel, proxy_design
from hfd_control.core.plant import MotorParams, PlantParams
from hfd_control.core.ratio import proxy_factors

# eq. (4.31)
A = np.array([[-0.157, -0.094], [-0.416, -0.45]])
B = np.array([[0.87, 0.253, 0.743], [0.39, 0.354, 0.65]])
C = np.array([[0.0, 1.0]])
R = np.diag([100.0, 1.0, 1.0])       # §4.4, from [68]


@pytest.fixture(scope='module')
def design():
    NG, _ = numerator_matrix(A, B, C, np.zeros((1, 3)))
    return NG, proxy_design(right_coprime_fraction(NG), R)


def close(ours, thesis, rel=0.01):
    """Coefficient-wise within 1 % (the thesis prints 4-5 digits)."""
    ours, thesis = np.atleast_1d(ours), np.atleast_1d(thesis)
    assert ours.shape == thesis.shape, (ours, thesis)
    assert np.allclose(ours, thesis, rtol=rel, atol=rel * np.max(np.abs(thesis))), (ours, thesis)


def test_null_space_and_fraction_eq_4_33(design):
    NG, d = design
    X = d.fraction.X
    for s in (0.3, 2j, -1 + 0.5j):       # G [N; −D] = 0 (eq. 4.10 ⇔ G_p N = G_r D)
        assert np.abs(pm.evaluate(pm.mul(NG, X), s)).max() < 1e-12
    D = d.fraction.D                      # eq. (4.33): D = [[−1.3173, s − 0.77], [1, 0]]
    close(np.trim_zeros(D[0, 0], 'f'), [-1.3173])
    close(np.trim_zeros(D[0, 1], 'f'), [1.0, -0.77])
    close(np.trim_zeros(D[1, 0], 'f'), [1.0])
    assert np.all(D[1, 1] == 0)
    N = d.fraction.N                      # eq. (4.33): N = [0.4793, 0.90769 (s − 0.1403)]
    close(np.trim_zeros(N[0, 1], 'f'), [0.90769, -0.90769 * 0.1403])
    # N11 = 0.4709, not the printed 0.4793: with the printed D, N D⁻¹ = G_p⁻¹G_r of eq. (4.33)
    # needs N11 = 1.6667 − 1.3173·0.90769 = 0.4710 (the s coefficient of the second entry).
    close(np.trim_zeros(N[0, 0], 'f'), [1.6667 - 1.3173 * 0.90769])


def test_pi_eq_4_34_and_spectral_factor_eq_4_35(design):
    _, d = design
    pi, psi = d.pi, d.psi
    # eq. (4.34): Π = [[24.913, 41.429(s − 0.1203)], [−41.429(s + 0.1203), −83.39(s² − 0.163²)]]
    close(np.trim_zeros(pi[0, 0], 'f'), [24.913])
    close(np.trim_zeros(pi[0, 1], 'f'), [41.429, -41.429 * 0.1203])
    close(np.trim_zeros(pi[1, 0], 'f'), [-41.429, -41.429 * 0.1203])
    close(np.trim_zeros(pi[1, 1], 'f'), [-83.39, 0.0, 83.39 * 0.163 ** 2])
    # eq. (4.35): Ψ = [[4.9913, 0], [−8.3002(s + 0.1203), 3.8075(s + 0.2901)]]
    close(np.trim_zeros(psi[0, 0], 'f'), [4.9913])
    assert np.all(psi[0, 1] == 0)
    close(np.trim_zeros(psi[1, 0], 'f'), [-8.3002, -8.3002 * 0.1203])
    close(np.trim_zeros(psi[1, 1], 'f'), [3.8075, 3.8075 * 0.2901])
    # Π = Ψ Ψ* (eq. 4.22) to rounding, and det Ψ minimum phase
    for s in (0.7j, 1 + 2j, -0.2):
        lhs = pm.evaluate(psi, s) @ pm.evaluate(pm.adjoint(psi), s)
        assert np.abs(lhs - pm.evaluate(pi, s)).max() < 1e-10 * np.abs(pm.evaluate(pi, s)).max()
    assert np.all(np.roots(d.den).real < 0)


def test_beta_eq_4_36(design):
    _, d = design
    bp = [cancel(d.beta_p_num[i, 0], d.den) for i in range(2)]
    br = [[cancel(d.beta_r_num[i, j], d.den) for j in range(2)] for i in range(2)]
    # β_p = [9.4351, −(3.272 s + 0.8715)/(s + 0.2901)]ᵀ
    close(bp[0][0], [9.4351])
    close(bp[1][0], [-3.272, -0.8715])
    close(bp[1][1], [1.0, 0.2901])
    # β_r = [[−0.2639, 0.2], [−(0.838 s + 0.2717)/(s + 0.2901), (0.4368 s + 0.05252)/(s + 0.2901)]]
    close(br[0][0][0], [-0.2639])
    close(br[0][1][0], [0.2])
    close(br[1][0][0], [-0.838, -0.2717])
    close(br[1][1][0], [0.4368, 0.05252])
    close(br[1][0][1], [1.0, 0.2901])


def test_proxy_energy_identity_eq_4_21(design):
    """For δu in the null space, |u_D|² = δuᵀ R δu frequency by frequency (eq. 4.17-4.21):
    δu = X w for any w, u_D = [β_p, −β_r] δu."""
    _, d = design
    rng = np.random.default_rng(0)
    for w in (0.1, 1.0, 7.0):
        s = 1j * w
        du = pm.evaluate(d.fraction.X, s) @ (rng.normal(size=2) + 1j * rng.normal(size=2))
        ud = d.proxy_response(s) @ du
        assert abs(np.vdot(ud, ud) - np.vdot(du, R @ du)) < 1e-10 * abs(np.vdot(du, R @ du))


def test_hfd_is_the_n2_case_of_the_same_code():
    """The HFD (u1 = screw drive as u_p, eq. 3.30 numerators): the general code's β_p, β_r
    equal core/ratio.py's β2, β1 (u_D = β2 u1 − β1 u2, eq. 3.2) to 1e-9 relative."""
    plant, motors = PlantParams(), MotorParams()
    NG = np.zeros((1, 2, 3))
    NG[0, 0, 1:] = plant.g1n
    NG[0, 1] = plant.g2n
    d = proxy_design(right_coprime_fraction(NG), motors.R)
    ref = proxy_factors(plant, motors)
    for w in (1.0, 2 * np.pi * 10, 2 * np.pi * 60, 2 * np.pi * 300):
        s = 1j * w
        ours = d.proxy_response(s)[0]
        b2 = np.polyval(ref.beta2_num, s) / np.polyval(ref.psi, s)
        b1 = np.polyval(ref.beta1_num, s) / np.polyval(ref.psi, s)
        assert abs(ours[0] - b2) < 1e-9 * abs(b2)
        assert abs(ours[1] + b1) < 1e-9 * abs(b1)
    # Ψ is ψ(s) up to the scale of D (Popov: monic G1n), eq. (3.33)
    psi = np.trim_zeros(d.psi[0, 0], 'f')
    assert np.allclose(psi * plant.g1n[0], ref.psi, rtol=1e-9)


def test_general_plant_two_outputs_four_inputs_full_R():
    """Any n_u > n_y and any SPD R (here 2 outputs, 4 inputs, R with off-diagonal terms, a
    seeded random stable plant): G [N; −D] = 0, Π = ΨΨ* (eq. 4.22), [β_p, −β_r][N; −D] = Ψ*
    (eq. 4.19 with 4.13: Ψ⁻¹ X* R X = Ψ⁻¹ Π), and |u_D|² = δuᵀRδu on the null space (eq. 4.21)."""
    rng = np.random.default_rng(3)
    n, nu, ny = 4, 4, 2
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    B, C = rng.normal(size=(n, nu)), rng.normal(size=(ny, n))
    M = rng.normal(size=(nu, nu))
    R = M @ M.T + nu * np.eye(nu)
    NG, _ = numerator_matrix(A, B, C, np.zeros((ny, nu)))
    d = proxy_design(right_coprime_fraction(NG, ny), R)
    X = d.fraction.X
    assert X.shape[:2] == (nu, nu - ny)
    for s in (0.3j, 1.5 + 0.7j, 4j):
        Xs = pm.evaluate(X, s)
        assert np.abs(pm.evaluate(NG, s) @ Xs).max() < 1e-9 * np.abs(pm.evaluate(NG, s)).max()
        psi, psi_adj = pm.evaluate(d.psi, s), pm.evaluate(pm.adjoint(d.psi), s)
        pi = pm.evaluate(d.pi, s)
        assert np.abs(psi @ psi_adj - pi).max() < 1e-8 * np.abs(pi).max()
        assert np.abs(d.proxy_response(s) @ Xs - psi_adj).max() < 1e-8 * np.abs(psi_adj).max()
        if s.real == 0:
            du = Xs @ (rng.normal(size=2) + 1j * rng.normal(size=2))
            ud = d.proxy_response(s) @ du
            ref = np.vdot(du, R @ du).real
            assert abs(np.vdot(ud, ud).real - ref) < 1e-8 * ref
    assert np.all(np.roots(d.den).real < 0)
