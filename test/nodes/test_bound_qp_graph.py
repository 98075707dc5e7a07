"""The force bound in the optimal allocator's own QP (``saturation.bound: qp``, issue 19): the
lock-step in-process graph equals the offline loop bit for bit (issue 3's check, with the
tolerances it states: P_total_W within 1e-9 relative, the errors within 1e-6 µm)."""
import dataclasses

from hfd_control.core.simulation import run_offline
from hfd_sim.graph import run_inprocess
from node_helpers import short_scenario
from test_graph_equals_offline import assert_same


def test_bound_qp_in_process_equals_offline(ros):
    # the cut moved to 0.05 s so that 0.3 s cover its onset and the bound's activity (the
    # low-passed screw force reaches the ±100 N bound ~0.1 s after the onset)
    sc = short_scenario('optimal', 0.3).with_force_limit(100.0)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.05),
                    saturation=dataclasses.replace(sc.saturation, bound='qp'))
    off = run_offline(sc).metrics
    assert off['bound_qp_solves'] > 0            # the QP acted in the run
    out = run_inprocess(sc, domain_id=ros.domain_id)
    assert_same(out, off)
    for key in ('bound_qp_solves', 'bound_infeasible_samples', 'bound_max_excess_N'):
        assert out[key] == off[key], key
