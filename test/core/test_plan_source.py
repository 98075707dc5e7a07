"""The optimal allocator's plan source (``allocator.optimal.plan``, docs/allocator_node.md).

* ``topic``: the plan given by ``set_plan`` before sample 0 is the allocator built with it:
  the run equals ``scenario`` bit for bit;
* ``hold``: :func:`~hfd_control.core.optimal.hold_preview`'s closed forms equal the backward
  recursion ``c[k] = A_cᵀ c[k+1] + W r[k]`` (:func:`~hfd_control.core.optimal.backward_preview`)
  over the extrapolated reference, and a run reads ``r[k]`` only (no plan at all);
* bad input: one clear error each.
"""
import dataclasses

import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.factory import build_loop, planned_reference
from hfd_control.core.optimal import OptimalDesign, backward_preview, hold_preview
from hfd_control.core.sample_order import run_loop
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics


def _scenario(plan: str, duration_s: float = 0.3, hold_order: int = 2):
    # the cut moved to 0.05 s: the run covers its onset and the first controller fits
    sc = load_scenario(allocator='optimal', duration_s=duration_s)
    return sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.05),
                      optimal=dataclasses.replace(sc.optimal, plan=plan, hold_order=hold_order))


def _run(sc):
    loop = build_loop(sc)
    log = run_loop(loop)
    return loop, log, loop_metrics(loop, log, None)


def test_hold_preview_equals_the_recursion_over_the_extrapolated_reference():
    loop = build_loop(_scenario('hold'))
    alloc = loop.allocator
    lp, Ac, dt = alloc.loop, alloc.Ac, loop.dt
    W = alloc._CtR @ lp.D_r + Ac.T @ alloc._S_cl @ lp.B_r
    r0 = np.array([0.02, 0.01, 0.02])          # [m, m/s, m/s²], the cruise of Table 3.1's move
    m = np.arange(1, 200_001)[:, None] * dt    # 20 s ahead: A_c decays in ~5 ms
    moves = {0: np.tile(r0, (len(m), 1)),
             1: np.hstack([r0[0] + m * r0[1], np.full_like(m, r0[1]), 0 * m]),
             2: np.hstack([r0[0] + m * r0[1] + m ** 2 / 2 * r0[2], r0[1] + m * r0[2],
                           np.full_like(m, r0[2])])}
    for order, ahead in moves.items():
        c1 = backward_preview(Ac, ahead, W)[0]              # c[k+1] = Σ_j M^j W r[k+1+j]
        closed = hold_preview(Ac, W, dt, order) @ r0
        assert np.max(np.abs(closed - c1)) <= 1e-9 * np.max(np.abs(c1)), order


def test_topic_plan_equals_the_scenario_plan_bit_for_bit():
    loop_s, log_s, m_s = _run(_scenario('scenario'))
    loop_t, log_t, m_t = _run(_scenario('topic'))
    assert loop_t.allocator.needs_plan is False                 # run_loop gave it the plan
    np.testing.assert_array_equal(loop_t.trajectory.plan(), planned_reference(loop_t.scenario))
    for name in ('u', 'v', 'z'):
        np.testing.assert_array_equal(getattr(log_t, name), getattr(log_s, name), name)
    assert m_t == m_s
    assert m_s['controller_switches'] >= 1                       # the fits switched in the run


def test_hold_reads_only_the_reference_of_each_sample():
    loop, log, m_h = _run(_scenario('hold'))
    alloc = loop.allocator
    assert alloc.needs_reference and alloc._n_ref == 0 and alloc._ref.size == 0
    # tracking is the nominal loop's: equal to no allocator to 1e-9 relative (it moves only in
    # the null space)
    _, _, m_n = _run(_scenario('hold').replace(allocator='none'))
    assert abs(m_h['rms_err_um'] / m_n['rms_err_um'] - 1) <= 1e-9
    assert abs(m_h['max_err_um'] / m_n['max_err_um'] - 1) <= 1e-9
    # the constant-acceleration preview within 1 % of the plan's on this short run (the whole
    # reference run: +6e-6, docs/allocator_node.md); the held reference (order 0) far off
    _, _, m_s = _run(_scenario('scenario'))
    assert abs(m_h['P_total_W'] / m_s['P_total_W'] - 1) <= 1e-2
    _, _, m_0 = _run(_scenario('hold', hold_order=0))
    assert m_0['P_total_W'] > 1.5 * m_s['P_total_W']     # measured 1.77x on this run


def test_bad_plan_source_input():
    with pytest.raises(ConfigError, match='allocator.optimal.plan must be one of scenario, '
                                          'topic, hold'):
        OptimalDesign(plan='file')
    with pytest.raises(ConfigError, match='hold_order must be 0'):
        OptimalDesign(hold_order=3)
    alloc = build_loop(_scenario('topic', 0.01)).allocator
    z = (0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match='no plan yet'):
        alloc.output(z)
    with pytest.raises(ConfigError, match=r'shape \(n >= 1, 3\)'):
        alloc.set_plan(np.zeros((10, 2)))
    alloc = build_loop(_scenario('hold', 0.01)).allocator
    with pytest.raises(ConfigError, match='needs the reference'):
        alloc.output(z)
    with pytest.raises(ConfigError, match='takes no plan'):
        alloc.set_plan(np.zeros((10, 3)))
    sc = _scenario('hold', 0.01).with_force_limit(100.0)
    sc = sc.replace(saturation=dataclasses.replace(sc.saturation, bound='qp'))
    with pytest.raises(ConfigError, match='plan hold with saturation.bound qp'):
        build_loop(sc).allocator
