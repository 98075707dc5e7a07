"""The controller-agnostic optimal allocator (issue 19): it learns u0's future from the data.

``allocator.optimal.forecast: agnostic`` (the default) identifies the nominal controller online
as an ARX map from the nominal-state error and the reference to u0 (core/controller_id.py) and
reads nothing of the scenario's ``controller:`` section. Figures are the issue's "What it must
show" on the reference cut (10 kHz, raw limit 444 N, seed 0); the Ch. 2 controllers' rows take a
state-feedback design each (~30 s) and are in test/bench/bench_agnostic.py.
"""

import numpy as np
import pytest

from hfd_control.core.controller_id import (REF_STATE, ArxEstimator, ArxLayout, arx_loop,
                                            fit_arx, residual)
from hfd_control.core.errors import ConfigError
from hfd_control.core.factory import build_allocator, build_plant, planned_reference
from hfd_control.core.nominal import NominalController
from hfd_control.core.optimal import OptimalDesign, stein, stein_doubling
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics, offline_loop, run_loop, run_offline
from hfd_control.nodes.examples.foreign_controller import SplitLoop

RAW_U1 = 444.0          # N, the Roh'lix nut (thesis §2.3.1)


def _pid_data(n=3000, seed=5):
    """Rows (u0, e, r) of the Table 3.1 controller driven by a reference with acceleration and
    a random table position (the loop is open: any z2 is a valid input of the controller)."""
    sc = load_scenario()
    ctrl = NominalController(sc.plant, sc.controller, sc.dt)
    r = planned_reference(sc)[:n]
    rng = np.random.default_rng(seed)
    z = r @ REF_STATE.T + np.cumsum(rng.normal(0.0, 1e-7, (n, 4)), axis=0)
    u0 = np.array([ctrl.step(*r[k], z[k, 1]) for k in range(n)])
    return np.hstack([u0, z - r @ REF_STATE.T, r])


def test_arx_finds_the_table_3_1_controller_exactly():
    # The Tustin PID is 2nd order in e and the RB feedforward static in r (eq. 3.37-3.38), so
    # u0[k] = Σ_{i=1,2} a_i u0[k−i] + Σ_{i=0..2} (b_i e2[k−i] + c_iᵀ r[k−i]) holds exactly: the
    # least squares of order 2 and 3 leave only rounding (u0 ~ 1e2 N, double precision:
    # < 1e-6 N), on the fitted window and on later samples it never saw.
    rows = _pid_data()
    for order in (2, 3):
        layout = ArxLayout(order)
        fit = fit_arx(rows[:1500], layout)
        assert np.all(fit.residual <= 1e-6), fit.residual
        assert np.all(residual(rows[1500:], layout, fit.theta) <= 1e-6)
        # the recursive square-root form gives the same fit in batches
        est = ArxEstimator(layout, 1.0)
        for a in range(0, 1500, 100):
            est.add(rows[max(0, a - order):a + 100])
        assert np.all(residual(rows[1500:], layout, est.fit()) <= 1e-6)


def test_arx_loop_forecasts_like_the_loop():
    # closed with the plant model, the identified controller's loop is the nominal loop: its
    # free response from a measured state equals the true loop's (the Table 3.1 model)
    from hfd_control.core.nominal_loop import NominalLoop
    sc = load_scenario()
    plant = build_plant(sc).model
    rows = _pid_data()
    layout = ArxLayout(3)
    loop = arx_loop(plant.A, plant.B[:, :2], plant.B[:, 2], fit_arx(rows, layout).theta, layout)
    true = NominalLoop.build(plant, NominalController(sc.plant, sc.controller, sc.dt))
    # the poles of the true closed loop are among the identified loop's (the extra ARX lags
    # add poles at 0 and common factors)
    found = np.linalg.eigvals(loop.A)
    for p in np.linalg.eigvals(true.A):
        assert np.min(np.abs(found - p)) <= 1e-5 * max(1.0, abs(p)), p


def test_stein_doubling_equals_the_kronecker_solve():
    rng = np.random.default_rng(1)
    Ac = np.diag([0.9, 0.95, -0.5]) + 0.01 * rng.normal(size=(3, 3))
    Ae = np.eye(4) + 0.001 * rng.normal(size=(4, 4))
    Ae /= 1.001 * np.max(np.abs(np.linalg.eigvals(Ae)))     # ρ(A_e) < 1: the series converges
    Q = rng.normal(size=(3, 4))
    S, S_ref = stein_doubling(Ac, Ae, Q), stein(Ac, Ae, Q)
    assert np.max(np.abs(S - S_ref)) <= 1e-10 * np.max(np.abs(S_ref))


class _Forbidden:
    """Stands for the scenario's controller sections: any use of them fails the test."""

    def __getattr__(self, name):
        raise AssertionError(f'the agnostic allocator read controller.{name}')


def test_agnostic_allocator_reads_nothing_of_the_controller_section():
    sc = load_scenario(allocator='optimal')
    assert sc.optimal.forecast == 'agnostic'                  # the default (issue 19)
    blind = sc.replace(controller=_Forbidden(), nominal=_Forbidden())
    alloc, _ = build_allocator(blind, build_plant(sc))
    assert alloc.layout is not None and alloc.controller_switches == 0


def test_forecast_choice_is_checked():
    with pytest.raises(ConfigError, match='allocator.optimal.forecast must be one of '
                                          'agnostic, model'):
        OptimalDesign(forecast='oracle')
    with pytest.raises(ConfigError, match='controller_order must be an integer in 1..8'):
        OptimalDesign(controller_order=0)


@pytest.fixture(scope='module')
def reference():
    return {a: run_offline(load_scenario(allocator=a)).metrics for a in ('optimal', 'none')}


def test_reference_cut_with_the_table_3_1_pid(reference):
    opt, none = reference['optimal'], reference['none']
    assert opt['P_total_W'] <= 0.25                  # issue 19 (measured 0.178 W; model 0.190)
    assert opt['max_raw_force_N'][0] <= RAW_U1
    assert opt['raw_clamped_samples'] == 0
    # tracking is the nominal loop's (issue: equal to none to 1e-3 relative; holds to 1e-9)
    for key in ('max_err_um', 'rms_err_um'):
        assert abs(opt[key] - none[key]) <= 1e-3 * none[key]
    assert opt['controller_switches'] >= 1           # it identified the controller
    # better than PB (9.54 W) and SMB (11.9 W) with the raw limit (README "optimal allocator")
    assert opt['P_total_W'] <= 0.1 * 9.54
    assert opt['P_total_W'] >= opt['P_causal_W']     # no causal allocator beats the limit


def test_a_foreign_controller_structure():
    # the example's SplitLoop (not a PID on u2 alone: it feeds back on both drives) replaces
    # the controller block; the allocator is built as for any scenario
    sc = load_scenario(allocator='optimal')
    loop = offline_loop(sc)
    loop.controller = SplitLoop(sc.dt)
    opt = loop_metrics(loop, run_loop(loop), None)
    none_loop = offline_loop(load_scenario(allocator='none'))
    none_loop.controller = SplitLoop(sc.dt)
    none = loop_metrics(none_loop, run_loop(none_loop), None)
    # measured 0.181 W, 2.14x its floor 0.085 W; SMB 17.7 W, PB 11.5 W (bench_agnostic.py)
    assert opt['P_total_W'] <= 2.5 * opt['P_opt_W']
    assert opt['max_raw_force_N'][0] <= RAW_U1
    for key in ('max_err_um', 'rms_err_um'):
        assert abs(opt[key] - none[key]) <= 1e-3 * none[key]


# ---------------------------------------------------------------------------------------------
# controller fits off the sample path (fit delay D, worker thread)
# ---------------------------------------------------------------------------------------------
def _short_cut():
    # the cut moved to 0.1 s so that 0.3 s cover its onset and several controller fits
    import dataclasses
    sc = load_scenario(allocator='optimal', duration_s=0.3)
    return sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.1))


def _record_fits(alloc):
    """Wrap the allocator's fit start and join: [(sample k started, sample applied)]."""
    starts, joins = [], []
    ident = alloc.identifier                        # the fits are its (core/optimal_identify)
    start, join = ident._identify_controller, ident._join_fit

    def start_w(early=False):
        ok = start(early)
        if ok:
            starts.append(alloc._k - 1)             # update(k) ran: _k is k + 1
        return ok

    def join_w():
        join()
        if ident._pending is None:
            joins.append(alloc._k)
    ident._identify_controller, ident._join_fit = start_w, join_w
    return starts, joins


def test_a_fit_started_at_k_takes_effect_at_k_plus_D_the_same_inline_and_on_a_worker():
    # the fit of the data up to sample k is applied at the output of sample k + D (D = 2 ms at
    # 10 kHz = 20 samples, OptimalDesign.controller_fit_delay_s); computed at once (offline)
    # or on the worker thread joined at k + D (the lock-step nodes): the same run bit for bit
    sc = _short_cut()
    runs = {}
    for mode in ('inline', 'lockstep'):
        loop = offline_loop(sc)
        alloc = loop.allocator
        alloc.set_fit_mode(mode)
        starts, joins = _record_fits(alloc)
        log = run_loop(loop)
        assert alloc.fit_delay == 20
        assert len(starts) >= 2 and alloc.controller_switches >= 1
        assert joins == [k + 20 for k in starts][:len(joins)]
        assert len(starts) - len(joins) <= 1          # the last may start after the run ends
        assert alloc.late_fits == 0
        runs[mode] = (log, alloc)
    (a, al_a), (b, al_b) = runs['inline'], runs['lockstep']
    assert np.array_equal(a.u, b.u) and np.array_equal(a.v, b.v)
    assert np.array_equal(al_a._X, al_b._X)
    assert al_a.controller_fits == al_b.controller_fits


def test_a_free_running_fit_not_ready_at_k_plus_D_keeps_the_old_model_and_counts_late():
    # free-running (hardware): the worker of each fit is held until LATE samples after its
    # due sample; each of those samples keeps the old model and counts one late fit, and the
    # fit applies at the first sample it is ready
    import threading
    LATE = 3
    loop = offline_loop(_short_cut())
    alloc = loop.allocator
    alloc.set_fit_mode('free')
    starts, joins = _record_fits(alloc)
    gates = []
    ident = alloc.identifier
    start, fit, output = ident._identify_controller, ident._fit, alloc.output

    def start_w(early=False):
        gates.append(threading.Event())
        ok = start(early)
        if not ok:
            gates.pop()
        return ok

    def fit_w(*args):
        assert gates[-1].wait(10.0)
        return fit(*args)

    def output_w(z=None):
        p = ident._pending
        if p is not None and alloc._k == p[0] + LATE:
            gates[-1].set()
            p[1].result(10.0)
        return output(z)
    ident._identify_controller, ident._fit, alloc.output = start_w, fit_w, output_w
    run_loop(loop)
    assert len(joins) >= 2 and alloc.controller_switches >= 1
    assert joins == [k + 20 + LATE for k in starts][:len(joins)]
    assert alloc.late_fits == LATE * len(joins)


def test_fit_mode_and_delay_are_checked():
    with pytest.raises(ConfigError, match='controller_fit_delay_s must be a finite number > 0'):
        OptimalDesign(controller_fit_delay_s=0.0)
    alloc = offline_loop(load_scenario(allocator='optimal', duration_s=0.01)).allocator
    with pytest.raises(ConfigError, match='fit mode must be one of inline, lockstep, free'):
        alloc.set_fit_mode('async')
