"""Causal limit P_causal (hfd_control/core/causal_limit.py, docs/design_basis.md §6): the least
heat of a causal allocator through the exact null space, computed from a run's logged u0 and
d."""
import dataclasses

import numpy as np
import pytest
from scipy import signal

from hfd_control.core.causal_limit import LIMIT_EPSILON, causal_limit
from hfd_control.core.disturbance import disturbance_sequence
from hfd_control.core.errors import ConfigError
from hfd_control.core.metrics import energy_floor
from hfd_control.core.nominal import NominalController
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.nominal_loop import NominalLoop
from hfd_control.core.optimal import null_space_lq
from hfd_control.core.plant import TwoMassPlant
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline
from hfd_control.core.trajectory import TrajectoryGenerator


def _run(sc):
    sc = sc.replace(allocator='none')
    return sc, run_offline(sc).log, TwoMassPlant(sc.plant, sc.dt)


@pytest.fixture(scope='module')
def reference():
    """The reference run (docs/design_basis.md §3: 10 kHz, seed 0, 50 mm), no allocator
    (u = u0)."""
    return _run(load_scenario())


def test_oracle_reaches_the_non_causal_floor(reference):
    # With the true future of d (Δ = 0) the LQ preview is the non-causal optimum, which the
    # frequency-domain projection energy_floor (docs/design_basis.md §3) computes independently.
    # 1 %: the LQ
    # starts from rest at k = 0 and its heat is counted inside the run, the floor's FFT
    # horizon also holds what the projection spreads outside it (measured: < 0.01 %).
    sc, log, plant = reference
    out = causal_limit(sc, log.u0, log.d, plant, oracle=True)
    floor = energy_floor(log.u0, plant, sc.motors) / sc.duration
    assert out['P_causal_W'] == pytest.approx(floor, rel=0.01)
    assert out['P_floor_W'] == pytest.approx(floor, rel=1e-12)


def test_reference_run_near_the_independent_computation(reference):
    # docs/design_basis.md §6: an independent computation, seed 0, disturbance structure known:
    # 0.114 W.
    # Information monotone: the loop's delay (info_lag 2: v[k+1] chosen at k from d up to k-1)
    # costs more than a one-sample-better informed policy (lag 1, lag 0), all above the floor.
    # lag 0 (v[m] knowing d up to m, i.e. a null space with feedthrough informed one sample
    # late, the spectral-factor formulation of docs/design_basis.md §6) is the independent's
    # convention: 2 %
    # covers the independent's rounding (3 digits) and its own horizon/penalty choices.
    sc, log, plant = reference
    p = {lag: causal_limit(sc, log.u0, log.d, plant, info_lag=lag) for lag in (0, 1, 2)}
    floor = p[2]['P_floor_W']
    assert floor < p[0]['P_causal_W'] < p[1]['P_causal_W'] < p[2]['P_causal_W']
    assert p[0]['P_causal_W'] == pytest.approx(0.114, rel=0.02)
    # the loop's own delay is the definition: "near 0.114-0.116 W" (issue 9); each
    # sample of delay adds ~1.2 % here, so 5 % above 0.114 bounds two samples
    assert 0.114 * 0.98 < p[2]['P_causal_W'] < 0.116 * 1.05
    # docs/design_basis.md §6: the noise share of the DARE/LQ and FIR computations is
    # 0.033-0.035 W (lag 0)
    assert 0.033 * 0.95 < p[0]['P_noise_share_W'] < 0.035 * 1.05
    assert p[2]['P_noise_share_W'] == pytest.approx(p[2]['P_causal_W'] - floor, abs=1e-15)
    assert p[2]['P1_causal_W'] + p[2]['P2_causal_W'] == pytest.approx(p[2]['P_causal_W'],
                                                                      rel=1e-12)


def test_without_noise_the_causal_limit_is_the_floor():
    # With noise_sigma 0 the whole disturbance is deterministic and previewed: nothing is
    # unknown, so P_causal = P_opt (1 %, as for the oracle).
    sc = load_scenario()
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, noise_sigma=0.0))
    sc, log, plant = _run(sc)
    out = causal_limit(sc, log.u0, log.d, plant)
    assert out['P_causal_W'] == pytest.approx(out['P_floor_W'], rel=0.01)


def test_logged_u0_is_the_nominal_loop_response(reference):
    # The limit subtracts the model's response of u0 to the unpredicted noise, so the model
    # (NominalLoop: ZOH plant + Tustin PID + rigid-body FF, eq. 3.37-3.38) must be the loop
    # that produced u0: re-simulated from the reference and d it matches to 1e-6 N (float
    # round-off over 56,200 samples of a marginally stable PID integrator; forces ~ 200 N).
    sc, log, plant = reference
    loop = NominalLoop.build(plant.model, NominalController(sc.plant, sc.controller, sc.dt))
    traj = TrajectoryGenerator(sc.trajectory, sc.dt, sc.n_steps)
    r = np.array([traj.sample(k) for k in range(sc.n_steps)])
    B = np.hstack([loop.B_r, loop.B_d[:, None]])
    D = np.hstack([loop.D_r, np.zeros((2, 1))])
    _, u0, _ = signal.dlsim((loop.A, B, loop.C, D, sc.dt), np.column_stack([r, log.d]))
    assert np.max(np.abs(u0 - log.u0)) < 1e-6


def _brute_force(sc, u0, d, plant, lag):
    """The same definition, one sample at a time: for each v[m] the predicted future d
    (true up to j = m - lag, then d_det + w p^(i-j) d_noise[j]), u0's predicted future from
    the nominal loop's response to the prediction error, b̂[m+1] summed directly."""
    n, dt = len(d), sc.dt
    null = dynamic_null_space(plant)
    R = sc.motors.R
    K, Ac, g = null_space_lq(null, R, LIMIT_EPSILON)
    loop = NominalLoop.build(plant.model, NominalController(sc.plant, sc.controller, dt))
    cfg = sc.disturbance
    quiet = dataclasses.replace(cfg, noise_sigma=0.0)
    d_det = disturbance_sequence(quiet, dt, n, sc.seed)
    w = disturbance_sequence(dataclasses.replace(quiet, dc=1.0, harmonics=()), dt, n, 0)
    dn = d - d_det
    p = np.exp(-2 * np.pi * cfg.noise_cutoff * dt)
    # impulse response of u0 to d: h[0] = 0, h[q] = C A^(q-1) B_d (d[k] acts on u0[k+1])
    _, h, _ = signal.dlsim((loop.A, loop.B_d[:, None], loop.C, np.zeros((2, 1)), dt),
                           np.eye(1, n, 0)[0])
    CtR = null.C.T @ R
    weights = np.array([np.linalg.matrix_power(Ac.T, q) for q in range(n + 1)])
    x = np.zeros(Ac.shape[0])
    u = np.empty_like(u0)
    for m in range(n):
        j = m - lag
        i = np.arange(n)
        known = dn[j] if j >= 0 else 0.0
        pred = np.where(i > j, d_det + w * p ** np.clip(i - j, 0, None) * known, d)
        du0 = np.column_stack([np.convolve(h[:, c], pred - d)[:n] for c in range(2)])
        u0p = u0 + du0
        q = np.arange(m + 1, n)
        bhat = np.einsum('qab,qb->a', weights[q - m - 1], u0p[q] @ CtR.T)
        u[m] = u0[m] + null.C @ x
        x = Ac @ x - null.B[:, 0] * (g @ bhat)
    return dt * np.sum(u ** 2 * np.diag(R)) / (n * dt)


@pytest.mark.parametrize('lag', [0, 2])
def test_vectorised_recursions_equal_the_definition(lag):
    # A short cut (10 ms of noise ending 30 ms before the run does, so the finite run and
    # the model's infinite horizon agree to far below the tolerance): the closed-form
    # recursions of the module (Stein S, backward c_dn and ψ) give the heat of the
    # sample-by-sample definition to 1e-6 relative (float round-off of two different sums).
    sc = load_scenario(duration_s=0.06, seed=3)
    cut = dataclasses.replace(sc.disturbance, t_on=0.01, t_off=0.02)
    sc, log, plant = _run(sc.replace(disturbance=cut))
    brute = _brute_force(sc, log.u0, log.d, plant, lag)
    out = causal_limit(sc, log.u0, log.d, plant, info_lag=lag)
    assert out['P_causal_W'] == pytest.approx(brute, rel=1e-6)
    # and the unknown noise costs something here (not a vacuous comparison)
    assert out['P_causal_W'] > causal_limit(sc, log.u0, log.d, plant, oracle=True)[
        'P_causal_W'] * 1.001


def test_bad_input_names_the_field(reference):
    sc, log, plant = reference
    with pytest.raises(ConfigError, match=r'u0 must have shape \(56200, 2\), got \(56200, 3\)'):
        causal_limit(sc, np.zeros((len(log.d), 3)), log.d, plant)
    d = log.d.copy()
    d[7] = np.nan
    with pytest.raises(ConfigError, match='d must be finite, got nan at sample 7'):
        causal_limit(sc, log.u0, d, plant)
    with pytest.raises(ConfigError, match='info_lag must be an integer in 0..1000'):
        causal_limit(sc, log.u0, log.d, plant, info_lag=-1)
