"""Saturation handler: transparent without active limits; exact pipeline forecast; the
penalised QP against scipy; the steady-state re-assignment of a constant over-demand."""
import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.signal import lfilter

from hfd_control.core.errors import DesignError
from hfd_control.core.filters import lowpass_ba, lowpass_block
from hfd_control.core.forecast import PipelineForecaster
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.plant import PlantParams, TwoMassPlant
from hfd_control.core.saturation import (ForceLimits, RecedingHorizon, SaturationHandler,
                                         diag2, penalised_qp)

DT = 1e-4
WEIGHTS = (380.8 ** -2, 21.0 ** -2)           # R of the thesis' motors (§2.3.2)


def _null():
    return dynamic_null_space(TwoMassPlant(PlantParams(), DT))


def _handler(limit, **kw):
    horizon = RecedingHorizon.from_seconds(DT, **kw)
    return SaturationHandler(_null(), ForceLimits.symmetric(limit), lowpass_block(16.0, DT),
                             horizon, WEIGHTS)


def _smooth_step(n, start, rise):
    t = np.arange(n)
    return np.clip((t - start) / rise, 0, 1) ** 2 * (3 - 2 * np.clip((t - start) / rise, 0, 1))


def test_without_limits_forces_are_u0_plus_null_space_map():
    sat, ref = SaturationHandler(_null()), _null()
    rng = np.random.default_rng(0)
    for u01, u02, v in rng.normal(0, 50, (500, 3)):
        u1, u2, vh = sat.step(u01, u02, v)
        du = ref.step((v,))
        assert vh == v
        assert (u1, u2) == (u01 + du[0], u02 + du[1])


def test_limits_need_a_calibrated_forecast():
    sat = _handler(100.0)
    with pytest.raises(DesignError, match='not calibrated'):
        sat.step(1.0, 0.0, 0.0)


def test_inactive_limits_change_nothing_bit_for_bit():
    rng = np.random.default_rng(1)
    w = rng.normal(0, 50, (3000, 3))
    free, wide = SaturationHandler(_null()), _handler(1e6)
    wide.forecaster.fit(w[:, :2], w[:, 2])
    for u01, u02, v in w:
        assert free.step(u01, u02, v) == wide.step(u01, u02, v)
    assert wide.delta == 0.0 and wide.infeasible_count == 0


def test_pipeline_is_the_lowpass_of_u0_plus_null_space_map():
    # independent path: scipy.signal.lfilter of the Butterworth on u0 + N v
    rng = np.random.default_rng(2)
    w = rng.normal(0, 50, (4000, 3))
    fc = PipelineForecaster(_null(), diag2(lowpass_block(16.0, DT)), [10, 100])
    null = _null()
    u = w[:, :2] + np.array([null.step((v,)).copy() for v in w[:, 2]])
    b, a = lowpass_ba(16.0, DT)
    ref = lfilter(b, a, u, axis=0)
    out = np.array([fc.S.step(x).copy() for x in w])
    assert np.max(np.abs(out - ref)) < 1e-9 * np.max(np.abs(ref))


def _forecaster(grid):
    return PipelineForecaster(_null(), diag2(lowpass_block(16.0, DT)), grid)


def test_forecast_free_part_is_the_exact_response_to_zero_future_inputs():
    rng = np.random.default_rng(3)
    w = rng.normal(0, 50, (3000, 3))
    grid = [1, 10, 100, 400]
    fc = _forecaster(grid)
    fc._coef = np.zeros((2 * len(grid), fc.n_features))       # inputs term off
    for x in w:
        fc.update(x)
    truth = fc.S.copy()
    truth.x = fc.S.x.copy()                                     # state after the last sample
    y = np.array([truth.step((0.0, 0.0, 0.0)).copy() for _ in range(400)])
    f = fc.forecast()
    for i, j in enumerate(grid):
        # A^j against j steps: rounding grows with j
        assert f[:, i] == pytest.approx(y[j - 1], abs=1e-6 * np.max(np.abs(y))), j


def test_fit_learns_the_response_to_held_inputs():
    # inputs held for 20,000 samples (a 100-sample horizon straddles a change in 0.5 % of the
    # training samples): the least-squares term must give the future inputs' response, so the
    # forecast of a new held input is right to 1 % of the force
    grid = [10, 50, 100]
    levels = np.repeat(np.random.default_rng(4).normal(0, 80, (8, 3)), 20000, axis=0)
    fc = _forecaster(grid)
    fc.fit(levels[:, :2], levels[:, 2])
    test = np.repeat(np.array([[40.0, -70.0, 120.0], [-30.0, 90.0, -60.0]]), 5000, axis=0)
    truth = fc.S.copy()
    y = np.array([truth.step(x).copy() for x in test])
    fc.reset()
    for k in range(6000):
        fc.update(test[k])
    f = fc.forecast()
    for i, j in enumerate(grid):
        assert f[:, i] == pytest.approx(y[5999 + j], abs=0.01 * np.max(np.abs(y)))


def test_fit_refuses_a_too_short_calibration():
    with pytest.raises(DesignError, match='too short'):
        _forecaster([10, 400]).fit(np.zeros((300, 2)), np.zeros(300))


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_penalised_qp_matches_scipy_on_a_feasible_problem(seed):
    # with a large penalty the soft problem's minimiser approaches the hard-constrained QP,
    # solved independently by SLSQP
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(6, 6))
    H = M @ M.T + 6 * np.eye(6)
    q = rng.normal(size=6) * 10
    A = rng.normal(size=(20, 6))
    lo, hi = -np.ones(20), np.ones(20)
    theta, viol, converged = penalised_qp(H, q, A, lo, hi, rho=1e8)
    assert converged
    res = minimize(lambda x: 0.5 * x @ H @ x + q @ x, np.zeros(6), jac=lambda x: H @ x + q,
                   constraints=[{'type': 'ineq', 'fun': lambda x: hi - A @ x, 'jac': lambda x: -A},
                                {'type': 'ineq', 'fun': lambda x: A @ x - lo, 'jac': lambda x: A}],
                   method='SLSQP', options={'ftol': 1e-12, 'maxiter': 500})
    assert res.success
    assert theta == pytest.approx(res.x, abs=1e-5)
    assert viol < 1e-5


def test_penalised_qp_reaches_the_minimum_of_the_penalised_objective():
    # reference: BFGS started from our answer on the same convex, continuously differentiable
    # objective; 600 random problems over wide scales (2-7 unknowns, 2-39 bounds, ρ 1..1e8). A
    # backtracking line search left 1.6 % of such problems short of the minimum (review).
    def f(x, H, q, A, lo, hi, rho):
        r = A @ x
        eu, ed = np.maximum(r - hi, 0), np.maximum(lo - r, 0)
        return (0.5 * x @ H @ x + q @ x + rho * (eu @ eu + ed @ ed),
                H @ x + q + 2 * rho * A.T @ (eu - ed))

    for seed in range(600):
        rng = np.random.default_rng(seed)
        m, c = rng.integers(2, 8), rng.integers(2, 40)
        M = rng.normal(size=(m, m))
        H = M @ M.T * 10 ** rng.uniform(-3, 1) + 1e-3 * np.eye(m)
        q = rng.normal(size=m) * 10 ** rng.uniform(-1, 3)
        A = rng.normal(size=(c, m)) * 10 ** rng.uniform(-2, 1)
        lo, hi = -rng.uniform(0, 5, c), rng.uniform(0, 5, c)
        rho = 10 ** rng.uniform(0, 8)
        args = (H, q, A, lo, hi, rho)
        theta, _, converged = penalised_qp(*args)
        ref = minimize(f, theta, args=args, jac=True, method='BFGS',
                       options={'gtol': 1e-10, 'maxiter': 5000})
        assert converged, seed
        assert f(theta, *args)[0] <= ref.fun + 1e-6 * max(1.0, abs(ref.fun)), seed


def test_penalised_qp_gives_least_violation_when_infeasible():
    # two contradicting bounds on one variable: x <= -1 and x >= 1 -> x = 0, violation 1
    theta, viol, converged = penalised_qp(np.eye(1) * 1e-9, np.zeros(1),
                                          np.array([[1.0], [1.0]]), np.array([-np.inf, 1.0]),
                                          np.array([-1.0, np.inf]), rho=1e3)
    assert converged
    assert theta[0] == pytest.approx(0.0, abs=1e-9)
    assert viol == pytest.approx(1.0, abs=1e-9)


def test_constant_over_demand_is_moved_to_the_linear_motor():
    # 150 N on the screw drive against a 100 N limit: in steady state the low-passed screw force
    # sits at the tightened bound (100 − margin) and the rest goes to the linear motor through
    # the null space, which is [−1, 1] at DC (nullspace.py)
    n = 20000
    ramp = _smooth_step(n, 1000, 2000)
    u0 = np.column_stack([150.0 * ramp, np.zeros(n)])
    sat = _handler(100.0, margin=1.5)
    sat.forecaster.fit(u0, np.zeros(n))
    for u01, u02 in u0:
        u1, u2, _ = sat.step(u01, u02, 0.0)
    assert u1 == pytest.approx(98.5, abs=0.5)
    assert u2 == pytest.approx(51.5, abs=0.5)
    assert u1 + u2 == pytest.approx(150.0, abs=0.01)    # still settling by ~2 mN


def test_static_null_space_without_lowpass_bounds_the_raw_force():
    # B⊥ = [1, −1]/√2 (SMB's map) and no filter: the bound acts on u itself, through the
    # feedthrough of the map; every grid point of the horizon is reachable (the last move is
    # held on), so no solve is left infeasible
    from hfd_control.core.nullspace import static_null_space
    n = 20000
    u0 = np.column_stack([150.0 * _smooth_step(n, 1000, 2000), np.zeros(n)])
    sat = SaturationHandler(static_null_space(DT), ForceLimits.symmetric(100.0), None,
                            RecedingHorizon.from_seconds(DT), WEIGHTS)
    sat.forecaster.fit(u0, np.zeros(n))
    out = np.array([sat.step(a, b, 0.0) for a, b in u0])
    assert np.max(out[:, 0]) <= 100.0
    assert out[-1, 0] == pytest.approx(98.5, abs=0.1)
    assert out[-1, 0] + out[-1, 1] == pytest.approx(150.0, abs=1e-9)   # B⊥ keeps u1 + u2
    assert sat.infeasible_count == 0
