"""P_causal on the run's own nominal loop (hfd_control/core/causal_limit.py, "The run's loop";
docs/optimal_allocator_agnostic.md): the loop of the controller that made the log, for the
Table 3.1 PID, the thesis Ch. 2 state feedbacks and a controller the package has no model of.

Derivation the checks rest on (module docstring of core/causal_limit.py): through the exact
null space ``u0`` does not depend on ``v``, and the causal optimum is the LQ preview with
``b̂ = b − Δ``, ``Δ`` the run's loop's response of ``u0`` to the unpredicted noise. With the true
future of ``d`` the preview is the non-causal optimum; so if a loop is the run's, the ``u0`` it
produces from the planned reference and the logged ``d`` *is* the logged ``u0``, and the
oracle preview on it is the oracle preview on the log (the LQ optimum, = P_opt up to the finite
horizon). A loop that is not the run's fails both.

Short runs (60 ms, noise 10-20 ms, as test_causal_limit.py's brute-force case), no raw limit so
that ``u = u0`` with no allocator (a clamp would drive the plant with something else than the
loop's ``u0``)."""
import dataclasses

import numpy as np
import pytest

from hfd_control.core.causal_limit import REPLAY_RTOL, causal_limit, run_nominal_loop
from hfd_control.core.factory import planned_reference
from hfd_control.core.metrics import energy_floor
from hfd_control.core.nominal import NominalController
from hfd_control.core.nominal_ch2 import with_controller
from hfd_control.core.nominal_loop import NominalLoop
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import LOOP_INFO_LAG, loop_metrics, offline_loop, run_loop
from hfd_control.nodes.examples.foreign_controller import SplitLoop

#: Table 3.1, the Ch. 2 state feedbacks (``--controller``), and the NEO feedforward (eq. 2.26,
#: a filter with its own state, whose reference state z_r the state feedback also reads) with
#: the PID and with `full`
CONTROLLERS = ('pid', 'full', 'ee_direct', 'ee_indirect', 'neo_pid', 'neo_full')


def _scenario(controller: str, noise: bool = True):
    sc = load_scenario(duration_s=0.06, seed=3, allocator='none')
    cut = dataclasses.replace(sc.disturbance, t_on=0.01, t_off=0.02,
                              noise_sigma=sc.disturbance.noise_sigma if noise else 0.0)
    sc = sc.replace(disturbance=cut,
                    saturation=dataclasses.replace(sc.saturation, raw_limit=None))
    if controller.startswith('neo_'):
        sc = sc.replace(nominal=dataclasses.replace(sc.nominal, feedforward='neo'))
        controller = controller[4:]
    return sc if controller == 'pid' else with_controller(sc, controller)


def _run(sc, block=None):
    loop = offline_loop(sc)
    if block is not None:
        loop.controller = block
    log = run_loop(loop)
    return sc, loop, log


@pytest.fixture(scope='module', params=CONTROLLERS)
def run(request):
    return _run(_scenario(request.param))


def _peak(u0):
    return float(np.max(np.abs(u0)))


def test_the_run_loop_is_the_controllers_own(run):
    # The controller's state-space form replays the logged u0 alone (REPLAY_RTOL, measured
    # ~1e-12), and closed with the plant model it reproduces u0 from the planned reference and
    # the logged d: 1e-9 of the peak (float round-off over 600 samples; a wrong loop is off by
    # newtons, test below).
    sc, loop, log = run
    found = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, loop.controller)
    assert found.source == 'model' and found.label == 'model'
    assert found.replay_error_N <= REPLAY_RTOL * _peak(log.u0)
    u0 = found.loop.simulate(planned_reference(sc), log.d)
    assert np.max(np.abs(u0 - log.u0)) < 1e-9 * _peak(log.u0)


def test_true_future_of_d_through_the_run_loop_reproduces_p_opt(run):
    # Module docstring: the oracle preview on the u0 the run's loop makes from the true d equals
    # the oracle preview on the logged u0 (1e-6 relative; measured ~1e-12), and that is the
    # non-causal floor P_opt to test_causal_limit.py's 1 % (the LQ counts the heat inside the
    # run and starts from rest, the FFT floor also holds what its projection spreads past the
    # end; measured on this 60 ms run: 1.8e-4 with the PID, 2.4e-3 with `full`).
    sc, loop, log = run
    found = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, loop.controller)
    u0 = found.loop.simulate(planned_reference(sc), log.d)
    through = causal_limit(sc, u0, log.d, loop.plant, oracle=True)['P_causal_W']
    logged = causal_limit(sc, log.u0, log.d, loop.plant, oracle=True)['P_causal_W']
    floor = energy_floor(log.u0, loop.plant, sc.motors) / sc.duration
    assert through == pytest.approx(logged, rel=1e-6)
    assert through == pytest.approx(floor, rel=1e-2)


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_without_noise_the_limit_is_the_floor(controller):
    # noise_sigma 0: the whole cut is deterministic and previewed, Δ = 0 on any loop, so the
    # causal limit is the oracle preview exactly (1e-12) and the floor (1 %, as above).
    sc, loop, log = _run(_scenario(controller, noise=False))
    m = loop_metrics(loop, log, None)
    assert m['P_causal_loop'] == 'model'
    oracle = causal_limit(sc, log.u0, log.d, loop.plant, oracle=True)['P_causal_W']
    assert m['P_causal_W'] == pytest.approx(oracle, rel=1e-12)
    assert m['P_causal_W'] == pytest.approx(m['P_opt_W'], rel=1e-2)


def test_the_table_3_1_loop_is_not_a_ch2_runs_loop():
    # What P_causal used before for every controller: the Table 3.1 loop. On a Ch. 2 run it does
    # not reproduce u0 (off by > 1 N against a 1e-9 relative match above), and its limit is not
    # the run's; given that block, run_nominal_loop finds its replay wrong and identifies the
    # loop from the log instead, which gives the model's limit (1e-6 relative).
    sc, loop, log = _run(_scenario('full'))
    table31 = NominalController(sc.plant, sc.controller, sc.dt)
    wrong = NominalLoop.build(loop.plant.model, table31)
    assert np.max(np.abs(wrong.simulate(planned_reference(sc), log.d) - log.u0)) > 1.0
    right = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, loop.controller)
    found = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, table31)
    assert found.source == 'identified'
    p = {name: causal_limit(sc, log.u0, log.d, loop.plant, info_lag=LOOP_INFO_LAG,
                            loop=lp)['P_causal_W']
         for name, lp in (('right', right.loop), ('found', found.loop), ('wrong', wrong))}
    assert p['found'] == pytest.approx(p['right'], rel=1e-6)
    assert abs(p['wrong'] / p['right'] - 1.0) > 1e-3


def test_a_controller_without_a_model_is_identified_from_the_log():
    # SplitLoop (examples/foreign_controller.py: 1st-order P on the screw, PI-lead on the
    # motor, Tustin): linear of order 2 per channel, so the ARX of order 2 replays it exactly
    # (u0 is computed, not measured: no noise on the regression's output). Its closed loop
    # reproduces u0 from (r, d) as a model does (1e-6 of the peak), and the identified limit
    # of the Table 3.1 PID equals its model's (1e-6).
    sc = _scenario('pid')
    sc, loop, log = _run(sc, SplitLoop(sc.dt))
    m = loop_metrics(loop, log, None)
    assert m['P_causal_loop'].startswith('identified (ARX order 2,')
    found = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, loop.controller)
    u0 = found.loop.simulate(planned_reference(sc), log.d)
    assert np.max(np.abs(u0 - log.u0)) < 1e-6 * _peak(log.u0)
    assert m['P_opt_W'] < m['P_causal_W']

    sc, loop, log = _run(_scenario('pid'))
    model = loop_metrics(loop, log, None)['P_causal_W']
    ident = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, SplitLoop(sc.dt))
    assert ident.source == 'identified'
    assert causal_limit(sc, log.u0, log.d, loop.plant, info_lag=LOOP_INFO_LAG,
                        loop=ident.loop)['P_causal_W'] == pytest.approx(model, rel=1e-6)


class _Clipped(SplitLoop):
    """SplitLoop with its linear-motor force clipped to ±20 N: not linear."""

    def step(self, y_d, v_d, a_d, z2):
        u1, u2 = super().step(y_d, v_d, a_d, z2)
        return u1, float(np.clip(u2, -20.0, 20.0))


def test_a_nonlinear_controller_has_no_limit_and_says_why():
    sc = _scenario('pid')
    sc, loop, log = _run(sc, _Clipped(sc.dt))
    m = loop_metrics(loop, log, None)
    assert m['P_causal_W'] is None
    assert m['P_causal_loop'].startswith(
        'not computable: no linear controller of order <= 6 replays the logged u0')
