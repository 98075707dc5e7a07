"""The optimal allocator's disturbance identifications off the sample path (issue 17).

Every ``reidentify_s`` the allocator identifies the cut force's structure from its window of
measured ``d`` (FFT, least squares, a Kalman design and the per-sample maps: ~2 ms at 1 kHz on
this machine, on the 1 ms cycle). ``reidentify_delay_s`` moves it: started at sample k, applied
at the output of k + D, computed at once offline (``fit_mode`` inline) or on the worker thread
(lockstep: joined at k + D, the same run bit for bit; free: applied at the first sample it is
done, ``late_identifications`` counting the samples it was not). D = 0 (the default) is the
sample itself, as before.
"""
import dataclasses
import threading

import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.optimal import OptimalDesign
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import offline_loop, run_loop

DELAY_S = 0.005         # 50 samples at 10 kHz


def _cut(delay_s=0.0):
    """10 kHz, model forecast (no controller fits in the pool), the cut moved to 0.05 s so that
    0.25 s hold several identifications of it (every 50 ms = 500 samples)."""
    sc = load_scenario(allocator='optimal', duration_s=0.25)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.05))
    return sc.replace(optimal=dataclasses.replace(sc.optimal, forecast='model',
                                                  reidentify_delay_s=delay_s))


def _record(alloc):
    """Wrap the start and the application: samples started, (sample applied, lag) per result."""
    starts, applied = [], []
    ident = alloc.identifier                        # the identifications are its
    start, apply_ = ident._identify, ident._apply_identification

    def start_w():
        starts.append(alloc._k)
        start()

    def apply_w(result, lag, loop):
        if result is not None:
            applied.append((alloc._k, lag))
        apply_(result, lag, loop)
    ident._identify, ident._apply_identification = start_w, apply_w
    return starts, applied


def _run(sc, mode, hook=None):
    loop = offline_loop(sc)
    alloc = loop.allocator
    alloc.set_fit_mode(mode)
    starts, applied = _record(alloc)
    if hook is not None:
        hook(alloc)
    log = run_loop(loop)
    return log, alloc, starts, applied


def test_an_identification_started_at_k_applies_at_k_plus_D_the_same_inline_and_on_a_worker():
    # D = round(5 ms * 10 kHz) = 50 samples; inline (offline) and on the worker joined at k + D
    # (the lock-step nodes) give the same run bit for bit
    runs = {mode: _run(_cut(DELAY_S), mode) for mode in ('inline', 'lockstep')}
    for log, alloc, starts, applied in runs.values():
        assert alloc.identify_delay == 50
        assert len(applied) >= 3 and alloc.redesigns >= 1
        # (the first windows, before the cut, find nothing: no result to apply)
        assert all(lag == 50 and k - lag in starts for k, lag in applied)
        assert alloc.late_identifications == 0
    (a, al_a, *_), (b, al_b, *_) = runs['inline'], runs['lockstep']
    assert np.array_equal(a.u, b.u) and np.array_equal(a.v, b.v)
    assert np.array_equal(al_a._X, al_b._X)
    assert al_a.identifications == al_b.identifications
    assert al_a.last_frequencies == al_b.last_frequencies


def test_delay_zero_applies_in_its_own_sample_with_no_worker():
    # the default: applied in the output that started it (lag 0), lock-step too
    log, alloc, starts, applied = _run(_cut(0.0), 'lockstep')
    assert applied and all(lag == 0 and k in starts for k, lag in applied)
    assert alloc.identifier._id_pending is None


def test_the_delayed_model_state_is_the_immediate_ones_carried_forward():
    # The model installed D samples late starts from the window's fit one sample on and runs
    # the new model's predictor over the D - 1 forces measured since: the state the immediate
    # identification (D = 0) has reached by then with its own outputs. The measured forces of
    # the two runs are the same up to rounding (the null space leaves the table's motion
    # unchanged), so the first redesign's states agree to 1e-9 of their size.
    seen = {}

    def at_first_redesign(key):
        def hook(alloc):
            apply_ = alloc.identifier._apply_identification
            output = alloc.output

            def apply_w(result, lag, loop):
                apply_(result, lag, loop)
                if alloc.redesigns == 1 and key not in seen:
                    seen[key] = (alloc._k, lag)

            def output_w(z=None):
                v = output(z)
                # after sample k's output: the prior for k + 1 (what D = 50 installs at k + 1)
                if alloc.redesigns == 1 and (key, 'x') not in seen:
                    seen[(key, 'x')] = {}
                if (key, 'x') in seen:
                    seen[(key, 'x')][alloc._k] = alloc._X[alloc._sd].copy()
                return v
            alloc.identifier._apply_identification, alloc.output = apply_w, output_w
        return hook
    _run(_cut(0.0), 'inline', at_first_redesign('now'))
    _run(_cut(DELAY_S), 'inline', at_first_redesign('late'))
    k_now, _ = seen['now']
    k_late, lag = seen['late']
    assert k_late == k_now + 50 and lag == 50
    # state after the output of sample k_late: the immediate run has carried its model since
    # k_now; the late one installed it at the start of that output
    x_now = seen[('now', 'x')][k_late]
    x_late = seen[('late', 'x')][k_late]
    assert x_now.shape == x_late.shape
    assert np.max(np.abs(x_late - x_now)) <= 1e-9 * np.max(np.abs(x_now))


def test_a_free_running_identification_not_done_by_k_plus_D_applies_when_it_is():
    # free-running (hardware): the worker of each identification is held until LATE samples
    # after its due sample (k + max(1, D)); each of those samples keeps the old model and
    # counts one late identification. Applied with the lag it really had, the run is the
    # inline run with D + LATE, bit for bit.
    LATE = 3
    gates = []

    def hold(alloc):
        idf = alloc.identifier
        ident, output = idf._identification, alloc.output

        def ident_w(*args):
            assert gates[-1].wait(10.0)
            return ident(*args)

        start = idf._identify

        def start_w():
            before = idf._id_pending
            if before is None:
                gates.append(threading.Event())
            start()
            if before is None and idf._id_pending is None:
                gates.pop()

        def output_w(z=None):
            p = idf._id_pending
            if p is not None and alloc._k == p[0] + LATE:
                gates[-1].set()
                p[2].result(10.0)
            return output(z)
        idf._identification, idf._identify, alloc.output = ident_w, start_w, output_w
    free = _run(_cut(DELAY_S), 'free', hold)
    log, alloc, starts, applied = free
    assert len(applied) >= 3
    assert all(lag == 50 + LATE for _, lag in applied)
    # every job is late, also those that found nothing yet (before the cut)
    assert len(gates) > len(applied)
    assert alloc.late_identifications == LATE * len(gates)
    ref, al_ref, *_ = _run(_cut(DELAY_S + LATE * 1e-4), 'inline')
    assert np.array_equal(log.u, ref.u) and np.array_equal(log.v, ref.v)


def test_the_delay_is_checked():
    with pytest.raises(ConfigError, match='reidentify_delay_s must be >= 0 and < reidentify_s'):
        OptimalDesign(reidentify_delay_s=-1e-3)
    with pytest.raises(ConfigError, match='reidentify_delay_s must be >= 0 and < reidentify_s'):
        OptimalDesign(reidentify_delay_s=0.05)
