"""Two-mass plant: ZOH discretisation against python-control and scipy; exact null space."""
import control
import pytest
import numpy as np
from scipy import signal

from hfd_control.core.nullspace import dynamic_null_space, static_null_space
from hfd_control.core.plant import PlantParams, TwoMassPlant

P = PlantParams()
DT = 1e-4


def test_matches_transfer_functions_of_eq_2_11():
    # G2 = (m1 s² + (c+b1) s + k)/D_ol, G1 = (c s + k)/D_ol (eq. 2.11/3.30)
    A, B, C, D = P.state_space()
    sys = control.ss(A, B, C[[1]], D[[1]])
    w = np.array([2.0, 60.0, 270.0, 2000.0])
    H = sys(1j * w)          # (1, 3, len(w))
    s = 1j * w
    np.testing.assert_allclose(H[0, 0], np.polyval(P.g1n, s) / np.polyval(P.d_ol, s), rtol=1e-10)
    np.testing.assert_allclose(H[0, 1], np.polyval(P.g2n, s) / np.polyval(P.d_ol, s), rtol=1e-10)


def test_zoh_step_matches_control_forced_response():
    plant = TwoMassPlant(P, DT)
    n = 2000
    rng = np.random.default_rng(3)
    u = rng.normal(0, 50, (n, 3))
    z2 = []
    for k in range(n):
        z2.append(plant.output()[1])
        plant.update(*u[k])
    A, B, C, D = P.state_space()
    dsys = control.c2d(control.ss(A, B, C[[1]], D[[1]]), DT, method='zoh')
    ref = np.ravel(control.forced_response(dsys, U=u.T).outputs)
    # same ZOH matrices computed two ways: agreement to ~1e-9 of the signal's scale
    np.testing.assert_allclose(z2, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_discrete_numerators_match_the_sampled_plant():
    plant = TwoMassPlant(P, DT)
    n1, n2, den = plant.discrete_numerators()
    w = 2 * np.pi * np.array([0.3, 10.0, 43.0, 700.0])
    H = plant.model.freqresp(w)[:, 1, :2]
    z = np.exp(1j * w * DT)
    # near DC, D(z) (a root at z = 1) is evaluated with cancellation: 1e-5 relative there
    np.testing.assert_allclose(H[:, 0], np.polyval(n1, z) / np.polyval(den, z), rtol=1e-5)
    np.testing.assert_allclose(H[:, 1], np.polyval(n2, z) / np.polyval(den, z), rtol=1e-5)
    # equal DC residues (G1n(0) = G2n(0) = k)
    assert abs(np.polyval(n1, 1.0) / np.polyval(n2, 1.0) - 1) < 1e-9


def test_dynamic_null_space_does_not_move_the_table():
    plant = TwoMassPlant(P, DT)
    null = dynamic_null_space(plant)
    np.testing.assert_allclose(null.dcgain().ravel(), [-1.0, 1.0], rtol=1e-9)
    assert np.all(null.D == 0)                      # strictly proper: no algebraic loop
    rng = np.random.default_rng(1)
    zmax = 0.0
    for v in rng.normal(0, 100, 20000):             # 2 s of 100 N white noise in v
        du = null.step((v,))
        plant.update(du[0], du[1], 0.0)
        zmax = max(zmax, abs(plant.output()[1]))
    assert zmax < 1e-12                             # < 1 pm; the screw side moves µm
    assert abs(plant.output()[0]) > 1e-8


def test_static_null_space_is_orthonormal():
    b = static_null_space(DT).D[:, 0]
    np.testing.assert_allclose(b, [2 ** -0.5, -2 ** -0.5])
    # discrete ZOH block against scipy's cont2discrete for one matrix entry
    A, B, C, D = P.state_space()
    Ad, Bd, *_ = signal.cont2discrete((A, B, C, D), DT, method='zoh')
    np.testing.assert_allclose(TwoMassPlant(P, DT).model.A, Ad, rtol=1e-12)


def test_markov_parameters_of_the_null_space_map():
    # saturation.py: the u2 channel's first non-zero Markov parameter is ~3e-6 at 10 kHz (why a
    # one-step bound of eq. 3.26 chatters); the u1 channel's is ~1e-2
    m = dynamic_null_space(TwoMassPlant(P, DT)).markov(3)[:, :, 0]
    assert np.all(m[0] == 0)
    assert abs(m[1, 1]) == pytest.approx(3.1e-6, rel=0.05)
    assert abs(m[1, 0]) == pytest.approx(9.9e-3, rel=0.05)
