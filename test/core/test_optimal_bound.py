"""The low-passed force bound inside the optimal allocator's own QP (``saturation.bound: qp``,
issue 19; hfd_control/core/optimal_bound.py).

Runs at the 1 kHz preset (a few thousand samples) keep the file fast. The infeasible case: a
DC cut force the two bounded low-passed forces cannot carry together.
"""
import dataclasses
from pathlib import Path

import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.filters import lowpass_apply
from hfd_control.core.scenario import SaturationConfig, load_scenario
from hfd_control.core.simulation import run_offline

PRESET_1K = Path(__file__).resolve().parents[2] / 'config/scenarios/cia402_1khz.yaml'


def _qp(sc, limit=100.0):
    sc = sc.with_force_limit(limit)
    return sc.replace(saturation=dataclasses.replace(sc.saturation, bound='qp'))


def test_bound_choice_is_checked():
    with pytest.raises(ConfigError, match='saturation.bound must be one of handler, qp'):
        SaturationConfig(bound='lp')
    sc = load_scenario(PRESET_1K, allocator='pb', duration_s=0.1)
    with pytest.raises(ConfigError, match='needs allocator optimal'):
        _qp(sc)
    # without a force limit the choice changes nothing: the scenario's repr (bags) neither
    assert "bound='" not in repr(SaturationConfig())
    assert "bound='qp'" in repr(SaturationConfig(bound='qp'))


def _dc_cut(allocator, limit, dc):
    sc = load_scenario(PRESET_1K, allocator=allocator, duration_s=2.5)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, dc=dc, harmonics=(),
                                                    noise_sigma=0.0, t_on=0.5, t_off=10.0))
    return _qp(sc, limit) if limit else sc


def test_infeasible_bound_keeps_raw_limit_and_counts():
    # A −300 N DC cut on the table: at DC the null space moves force between the motors only
    # as (Δu1, Δu2) = (δ, −δ) (both act on the same rigid body, the DC gains of G1 and G2 are
    # equal: docs/design_basis.md §3), so F(u1) + F(u2) -> 300 N whatever v is, and no v keeps
    # both low-passed forces under 100 N. The raw limit stays hard (444 N), the solves that
    # cannot meet the bound are counted, and tracking is the nominal loop's.
    run = run_offline(_dc_cut('optimal', 100.0, -300.0))
    none = run_offline(_dc_cut('none', None, -300.0)).metrics
    m = run.metrics
    assert m['max_raw_force_N'][0] <= 444.0 + 1e-9
    assert m['raw_clamped_samples'] == 0
    assert m['bound_infeasible_samples'] > 1000          # of the 2000 samples in the cut
    assert m['bound_max_excess_N'] > 50.0                # at least (300 − 200) / 2 N
    assert abs(m['max_err_um'] - none['max_err_um']) <= 1e-3 * none['max_err_um']
    assert abs(m['rms_err_um'] - none['rms_err_um']) <= 1e-3 * none['rms_err_um']
    lp = lowpass_apply(run.log.u, 16.0, 1e-3)
    end = lp[-200:].mean(axis=0)
    assert abs(end.sum() - 300.0) <= 15.0                # the DC balance, ±5 %
    assert end.min() > 100.0                             # both over: the excess is shared


def test_plan_forms():
    # Two forms of the QP (docs/optimal_allocator_agnostic.md, "The force bound in the
    # allocator's own optimisation"): before the cut model has harmonics, the saturation
    # handler's moves (RecedingHorizon.from_seconds: 2, 2, 4, 8, 16, 8 samples at 1 kHz for
    # 40 ms) over the rows up to 40 ms; after it, 2 ms moves over the plan's length, which
    # follows from the model: the 2 % settling time of F N (checked below against an
    # independent simulation), 117 ms at the 1 kHz preset -> 59 moves (118 ms).
    import numpy as np
    from hfd_control.core.optimal_bound import SETTLE_TOL
    from hfd_control.core.simulation import offline_loop
    loop = offline_loop(_qp(load_scenario(PRESET_1K, allocator='optimal', duration_s=0.1)))
    al = loop.allocator
    assert tuple(al.near_blocks) == (2, 2, 4, 8, 16, 8)
    assert tuple(al.blocks) == (2,) * 59
    whole, near = al._views[True], al._views[False]
    assert whole.nlp == 2 * 118 and near.nlp == 2 * 40     # rows every 1 ms, two channels
    lp = whole.A[:whole.nlp].sum(axis=1)
    # One unit of c held over the whole plan, cross-checked against an independent
    # simulation: the handler's copy of the null-space map N stepped sample by sample, then
    # the metrics' 16 Hz low-pass (lfilter): Γ's rows are the response of F N to the held
    # moves, to 1e-9 of the largest. Its sign is the DC normalisation of the null space,
    # [Δu1, Δu2] → [−1, +1] per N of v (docs/design_basis.md: [−G2; G1]H_v → [−1; 1] at DC):
    # F u1 < −0.9 and F u2 > 0.9 at 100 ms
    # (the chain of two 16 Hz third-order filters and G2's lightly damped zeros at 11.4 Hz
    # overshoots by ~5 % there).
    null = loop.saturation.null
    null.reset()
    du = np.array([null.step((1.0,)).copy() for _ in range(400)])
    want = lowpass_apply(du, 16.0, 1e-3)[1:401]          # outputs 1..400 ms after the start
    got = np.stack([lp[:118], lp[118:236]], axis=1)
    assert np.max(np.abs(got - want[:118])) <= 1e-9 * np.max(np.abs(want))
    assert lp[99] < -0.9 and lp[217] > 0.9
    # the plan's length: the last sample the step response is outside ±2 % of its final
    # value (the 400 ms value, settled to 1e-4) lies inside the plan, within one move of its end
    out = np.flatnonzero(np.any(np.abs(want - want[-1]) > SETTLE_TOL * np.abs(want[-1]),
                                axis=1))
    last_ms = int(out[-1]) + 1
    assert 118 - 2 < last_ms + 1 <= 118
    # a slow harmonic is planned over its whole period: 4 Hz -> 250 ms of 2 ms moves
    slow = al._whole_view((4.0, 45.0))
    assert slow.nlp == 2 * 250 and len(slow.x0) == 125
    assert al._whole_view((10.0,)) is whole                # 100 ms < the settling: unchanged


def test_whole_plan_saves_energy_once_the_cut_is_identified():
    # The 1 kHz preset's reference cut (10 Hz from 1.0 s), first 2.2 s. Once the allocator's
    # cut model has its 10 Hz harmonic, the 100 ms plan sees the next low-passed peaks and
    # shapes the correction for them; held against the same run with the near form throughout
    # (the issue-19 design of main, c514000). Measured (offline, seed 0): 1.530 W at 98.70 N
    # against 2.899 W at 99.09 N (−47 %; with the 100 ms plan of bound-qp2 1.760 W); the test
    # asks for at least −20 %.
    from hfd_control.core.simulation import offline_loop, loop_metrics, run_loop
    sc = _qp(load_scenario(PRESET_1K, allocator='optimal', duration_s=2.2))
    runs = {}
    for whole in (True, False):
        loop = offline_loop(sc)
        if not whole:
            near = loop.allocator._views[False]
            loop.allocator._whole_view = lambda frequencies, near=near: near
        log = run_loop(loop)
        runs[whole] = (loop_metrics(loop, log, None), loop.allocator)
    none = run_offline(load_scenario(PRESET_1K, allocator='none', duration_s=2.2)).metrics
    m, al = runs[True]
    assert al.plan_solves > 0 and 9.5 < al.last_frequencies[0] < 10.5
    assert m['max_lowpass_force_N'] <= 100.0              # the bound (aimed at 98.5 N)
    assert m['max_raw_force_N'][0] <= 444.0 and m['raw_clamped_samples'] == 0
    # the allocator moves in the null space only: tracking is the nominal loop's
    assert abs(m['max_err_um'] - none['max_err_um']) <= 1e-3 * none['max_err_um']
    assert abs(m['rms_err_um'] - none['rms_err_um']) <= 1e-3 * none['rms_err_um']
    assert m['P_total_W'] < 0.8 * runs[False][0]['P_total_W']


def test_settling_time_checks_its_map():
    # The plan's length is the 2 % settling of F N (core/optimal_bound.settling_time). A first
    # order N (pole 0.9 per 1 ms, DC gain [1, −1]) through the 16 Hz low-pass: the time
    # against a direct simulation (lfilter of the metrics), within one sample; a map that does
    # not settle within the longest plan (pole 1 − 1e-5: 100 s) is refused by name.
    import numpy as np
    from scipy.signal import lfilter
    from hfd_control.core.filters import lowpass_block
    from hfd_control.core.optimal_bound import settling_time
    from hfd_control.core.saturation import diag2
    dt = 1e-3
    F = diag2(lowpass_block(16.0, dt))
    An, Bn, Cn = np.array([[0.9]]), np.array([0.1]), np.array([[1.0], [-1.0]])
    t = settling_time(An, Bn, Cn, F, dt, 0.02, 1.0)
    x = lfilter([0.0, 0.1], [1.0, -0.9], np.ones(1000))          # N's step response
    y = lowpass_apply(np.stack([x, -x], axis=1), 16.0, dt)[:, 0]
    out = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    assert abs(t - (out[-1] + 1) * dt) <= 1.5 * dt
    with pytest.raises(ConfigError, match='does not settle'):
        settling_time(np.array([[1 - 1e-5]]), np.array([1e-5]), Cn, F, dt, 0.02, 1.0)
