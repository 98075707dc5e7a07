"""The lock-step graph of a generic LTI plant (issue 12 part 5): thesis §4.4's example through
plant_sim -> controller (LQG) -> allocator -> plant_sim equals the per-sample offline reference
(core.mimo.loop.run_per_sample), records a bag with channels named from the scenario, and
analyze reads it.

Same blocks, same calls in the same order, float64 on the wire: the graph's signals are *equal*
to the reference's (the issue asks for 1e-9; equality is the stronger check and holds, the
1e-9 bound is asserted too). Short runs (0.1 s = 1000 samples at 10 kHz: the H∞ filter and
the SMB integrator are moving) keep the suite fast.
"""
import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.mimo.loop import build_mimo_loop, loop_metrics, run_per_sample
from hfd_control.core.mimo.scenario import load_scenario
from hfd_control.core.mimo.simulation import build_system
from hfd_sim.lti_graph import run_lti_inprocess

SINE = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'thesis_4_4_sine.yaml'
TOL = 1e-9      # issue 12: the graph equals offline to 1e-9 (absolute, signals of order 1-10)


@pytest.fixture(scope='module')
def system():
    sc = dataclasses.replace(load_scenario(SINE), duration=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return build_system(sc)


def assert_equal_runs(graph, off):
    for key in ('y', 'u0', 'du', 'u') + (('u_D',) if 'u_D' in off else ()):
        assert graph[key].shape == off[key].shape, key
        assert np.abs(graph[key] - off[key]).max() <= TOL, key
        assert np.array_equal(graph[key], off[key]), key


@pytest.mark.parametrize('kind', ['none', 'smb', 'pb'])
def test_lti_graph_equals_per_sample_offline(ros, system, kind):
    off = run_per_sample(build_mimo_loop(system, kind))
    out = run_lti_inprocess(system, kind, domain_id=ros.domain_id)
    assert out['steps'] == 1000 and out['rtf'] > 0
    assert_equal_runs(out['run'], off)
    # the signals move: a test of equality on zeros would prove nothing
    assert np.abs(off['u']).max() > 0.1            # 0.27 (none) after 0.1 s
    if kind != 'none':
        assert np.abs(off['du']).max() > 1e-3


def test_recorded_bag_is_read_by_analyze(ros, system, tmp_path, capfd):
    """``hfd_sim.run --scenario <lti> --backend ros --record DIR --json`` then
    ``hfd_control.analyze DIR --json``: the same Table 4.1 columns, from the bag alone."""
    from hfd_control import analyze
    from hfd_control.bag.reader import BagReader, deserialize
    from hfd_sim import run
    bag = tmp_path / 'pb'
    assert run.main(['--scenario', str(SINE), '--allocator', 'pb', '--duration', '0.1',
                     '--backend', 'ros', '--record', str(bag), '--domain-id',
                     str(ros.domain_id), '--json']) == 0
    out = json.loads(capfd.readouterr().out)
    row = out['pb']
    n = 1000
    sampled = ('/clock', '/hfd/joint_states', '/hfd/nominal_force', '/hfd/allocation',
               '/hfd/force_cmd', '/hfd/proxy', '/hfd/disturbance')
    assert {t: row['bag']['messages'][t] for t in sampled} == dict.fromkeys(sampled, n)
    # Table 4.1's columns equal the offline reference's (same signals, same function)
    off = run_per_sample(build_mimo_loop(system, 'pb'))
    ref = run_per_sample(build_mimo_loop(system, 'none'))
    expected = loop_metrics(system, off, ref['y'])
    for key in ('max_dy', 'P_bar_total_W', 'P_total_W', 'proxy_power'):
        assert row[key] == pytest.approx(expected[key], rel=TOL, abs=0.0), key
    assert row['P_W'] == pytest.approx(expected['P_W'], rel=TOL, abs=0.0)
    # channel names from the scenario: 3 inputs, 1 output, 2 proxy channels
    with BagReader(bag) as reader:
        first = {}
        for raw in reader.messages(['/hfd/joint_states', '/hfd/force_cmd', '/hfd/proxy']):
            first.setdefault(raw.topic, deserialize(raw))
    assert list(first['/hfd/joint_states'].name) == ['y1']
    assert list(first['/hfd/force_cmd'].name) == ['u1', 'u2', 'u3']
    assert list(first['/hfd/proxy'].name) == ['u_D1', 'u_D2']
    assert analyze.main([str(bag), '--json', '--no-progress']) == 0
    res = json.loads(capfd.readouterr().out)
    assert res['allocator'] == 'pb' and res['steps'] == n
    for key in ('max_dy', 'P_bar_total_W', 'P_total_W', 'proxy_power'):
        assert res[key] == pytest.approx(row[key], rel=TOL, abs=0.0), key
    assert res['P_W'] == pytest.approx(row['P_W'], rel=TOL, abs=0.0)
    assert analyze.main([str(bag), '--no-progress']) == 0
    text = capfd.readouterr().out
    assert 'thesis_4_4_sine (lti), pb, 1000 samples' in text and 'P3' in text
    # and without ROS (the bag layer reads the contract, not the nodes)
    import subprocess
    import sys
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'from hfd_control import analyze\n'
            f'sys.exit(analyze.main([{str(bag)!r}, "--json", "--no-progress"]))\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['P_W'] == res['P_W']


@pytest.mark.parametrize('argv,message', [
    (['--force-limit', '100'], '--force-limit: options of the two-mass feed drive'),
    (['--allocator', 'optimal'], "--allocator must be one of none, smb, pb for an lti plant"),
    (['--processes', '--backend', 'ros'], '--processes: options of the two-mass feed drive'),
    (['--record', 'bags/x'], '--record and --domain-id need --backend ros'),
    (['--duration', '0'], '--duration must be > 0 s, got 0.0'),
])
def test_hfd_only_options_are_refused_for_an_lti_plant(argv, message, capsys):
    from hfd_sim import run
    with pytest.raises(SystemExit) as exc:
        run.main(['--scenario', str(SINE)] + argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
