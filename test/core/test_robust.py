"""The measured null-space leak and its counter (core.robust)."""
import pytest

from hfd_control.core.robust import leak_tolerance
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline

#: 2.5 s: the cut (1 s on) and its 10 Hz harmonic are running for 1.5 s
SHORT = 2.5


def _run(allocator, machine=None):
    sc = load_scenario(allocator=allocator, duration_s=SHORT)
    if machine is not None:
        import dataclasses
        from hfd_control.core.machine import MachineParams
        sc = sc.replace(machine=MachineParams(plant=dataclasses.replace(sc.plant, **machine)))
    return run_offline(sc).metrics


def test_no_leak_on_the_model():
    m = _run('optimal')
    # the rotary balance closes on the ZOH model to the trapezoid rule (< 3e-3 N, measured)
    assert m['null_space_leak_max_um'] < 1e-3 and m['null_space_leak_samples'] == 0
    assert m['accuracy_promise_kept'] is True


def test_leak_counted_where_the_model_is_wrong_and_not_without_allocator():
    m = _run('optimal', {'m1': 0.7 * 616.2})
    # issue 18's yardstick: optimal's RMS on m1 -30 % is 1.36x the nominal loop's on 5.62 s
    assert m['null_space_leak_samples'] > 0 and m['null_space_leak_max_um'] > 0.03 * 8.9
    assert m['accuracy_promise_kept'] is False
    assert 'null_space_leak_samples' not in _run('none', {'m1': 0.7 * 616.2})


def test_table_side_errors_do_not_leak():
    # the allocation does not move the model's table, so m2 enters only at second order:
    # measured RMS 8.894 um with and without optimal on m2 +30 % (5.62 s run)
    m = _run('optimal', {'m2': 1.3 * 46.3})
    assert m['null_space_leak_samples'] == 0 and m['accuracy_promise_kept'] is True
    assert m['null_space_leak_max_um'] == pytest.approx(0.0, abs=1e-3)


def test_stability_margin_reports_the_stable_end_of_the_bisection(monkeypatch):
    # a stand-in for the loop runs: diverges exactly below 0.6x m1 (a margin of -40 %) and
    # never on increase; the margin reported must be one seen stable (<= 40 %), the divergent
    # end (>= 40 %) reported beside it, within one bisection step (log(0.02) / 2^7)
    import numpy as np

    from hfd_control.core import robust
    sc = load_scenario(allocator='pb')
    monkeypatch.setattr(robust, 'diverges',
                        lambda s: s.machine.plant.m1 < 0.6 * sc.plant.m1)
    res = robust.stability_margin(sc, names=('m1',), steps=7)['m1']
    assert res['decrease'] <= 0.4 <= res['decrease_diverges']
    assert np.log((1 - res['decrease']) / (1 - res['decrease_diverges'])) == pytest.approx(
        -np.log(0.02) / 2 ** 7, rel=1e-9)
    assert res['increase'] is None and 'increase_diverges' not in res


def test_a_fast_current_loop_is_not_counted_as_leak():
    # a 1 kHz current loop lags both motors alike: L (u0 + N v) keeps the lagged allocation in
    # the null space (G L N v = L G N v = 0). Without the tau*du1 regressor its term was taken
    # for a wrong m1: 3963 samples counted, max 0.31 um (2.5 s run); with it 0, max 0.10 um
    m = _run_machine('optimal', {'current_loop_hz': 1000.0})
    assert m['null_space_leak_samples'] == 0 and m['null_space_leak_max_um'] < 0.2
    assert m['accuracy_promise_kept'] is True


def test_the_tolerance_is_a_share_of_the_runs_error_and_short_runs_are_undefined():
    from hfd_control.core.robust import leak_metrics
    # 3 % of the run's RMS error: the reference run's 8.896 um gives 0.267 um
    assert leak_tolerance(8.896e-6) == pytest.approx(0.2669e-6, rel=1e-3)
    assert leak_tolerance(1.0e-6) == pytest.approx(0.03e-6, rel=1e-12)
    sc = load_scenario(allocator='optimal', duration_s=0.001)            # 10 samples
    log = run_offline(sc).log
    m = leak_metrics(sc, log.z, log.u, log.u0, log.y_d)
    assert m == {'null_space_leak_rms_um': None, 'null_space_leak_max_um': None,
                 'null_space_leak_samples': None, 'accuracy_promise_kept': None}


def _run_machine(allocator, machine):
    from hfd_control.core.scenario import scenario_from_dict
    return run_offline(scenario_from_dict({'duration_s': SHORT,
                                           'allocator': {'kind': allocator},
                                           'machine': machine})).metrics
