"""The lock-step ROS graph reproduces the offline core bit for bit (issue 3, "Must show").

Same blocks, same calls in the same order, float64 on the wire: every metric is *equal* to the
offline run's (the issue asks for P_total_W within 1e-9 relative and the errors within 1e-6 µm;
equality is the stronger check and holds). Short runs keep the suite fast; the full 5.62 s run
is ``test/bench/bench_ros_rtf.py``.
"""
import dataclasses
import signal

import pytest

from hfd_control.core.simulation import run_offline
from hfd_sim.graph import run_inprocess, run_processes
from node_helpers import short_scenario

RUN_KEYS_ONLY = {'wall_s', 'rtf', 'backend', 'exit_codes', 'unclean_exit'}


def assert_same(ros, off):
    assert set(off) - set(ros) == set()
    for key, value in off.items():
        if key not in RUN_KEYS_ONLY:
            assert ros[key] == value, key
    # the tolerances the issue states, explicitly
    assert abs(ros['P_total_W'] - off['P_total_W']) <= 1e-9 * abs(off['P_total_W'])
    assert abs(ros['max_err_um'] - off['max_err_um']) <= 1e-6
    assert abs(ros['rms_err_um'] - off['rms_err_um']) <= 1e-6
    assert ros['rtf'] > 0


@pytest.mark.parametrize('allocator,limit', [('none', None), ('smb', None), ('pb', None),
                                             ('pb', 100.0)])
def test_in_process_equals_offline(ros, allocator, limit):
    # 0.3 s = 3000 samples at 10 kHz: the PB filters and the saturation bound are active
    sc = short_scenario(allocator, 0.3).with_force_limit(limit)
    off = run_offline(sc).metrics
    out = run_inprocess(sc, domain_id=ros.domain_id)
    assert out['steps'] == 3000
    assert_same(out, off)


def test_optimal_in_process_equals_offline(ros):
    # the cut moved to 0.1 s so that 0.35 s cover its onset and the identification of its
    # harmonic (issue 9: "lock-step graph equal to offline to 1e-9"); the allocator node also
    # reads /hfd/joint_states
    sc = short_scenario('optimal', 0.35)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.1))
    off = run_offline(sc).metrics
    out = run_inprocess(sc, domain_id=ros.domain_id)
    assert_same(out, off)
    assert out['raw_governed_samples'] == off['raw_governed_samples']


@pytest.mark.parametrize('allocator', ['none', 'smb', 'pb', 'optimal'])
def test_processes_equal_offline(ros, allocator):
    sc = short_scenario(allocator, 0.05)
    off = run_offline(sc).metrics
    out = run_processes(sc, domain_id=ros.domain_id, timeout_s=180.0)
    assert_same(out, off)
    # every node process ended: by its own SIGINT shutdown, or (known gap, docs/ros_graph.md:
    # about one run in 30 under pytest a node's shutdown does not finish within the 8 s bounded
    # wait) by the runner's SIGKILL after it, which the JSON reports as unclean_exit; the run's
    # data were complete before the stop, so the figures above are unaffected
    ok = (0, -signal.SIGINT, -signal.SIGKILL)
    assert all(code in ok for code in out['exit_codes'].values()), out['exit_codes']
    assert set(out.get('unclean_exit', {}).values()) <= {-signal.SIGKILL}


@pytest.mark.parametrize('controller,allocator', [('ee_direct', 'none'), ('full', 'pb')])
def test_ch2_state_feedback_in_process_equals_offline(ros, controller, allocator):
    # thesis Ch. 2 machining cut with a state feedback (the controller node takes the whole
    # joint state; under PB it also waits for u[k-1]): the graph equals the offline loop
    from pathlib import Path

    from hfd_control.core.nominal_ch2 import with_controller
    from hfd_control.core.scenario import load_scenario
    path = Path(__file__).resolve().parents[2] / 'config/scenarios/thesis_ch2_machining.yaml'
    sc = with_controller(load_scenario(path, allocator=allocator, duration_s=0.2), controller)
    off = run_offline(sc).metrics
    out = run_inprocess(sc, domain_id=ros.domain_id)
    assert out['steps'] == 2000
    assert out['feedback'] == controller
    assert_same(out, off)
