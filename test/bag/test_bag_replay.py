"""Replay: the recorded nominal forces into the allocator and saturation nodes give the recorded
force commands bit for bit (issue 4, must show)."""
from pathlib import Path

import numpy as np
import pytest

from bag_helpers import spin_until
from hfd_control.bag.reader import BagReader, deserialize
from hfd_control.runs.run_data import scenario_from_run_data

REFERENCE = Path(__file__).resolve().parents[2] / 'bags' / 'reference'


def recorded_forces(bag, topic='/hfd/force_cmd'):
    with BagReader(bag) as reader:
        msgs = [deserialize(m) for m in reader.messages([topic])]
    return [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec,
             np.asarray(m.effort, dtype=np.float64).tobytes()) for m in msgs]


def replay_into_nodes(ros, bag):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hfd_control.nodes.player import PlayerNode
    from hfd_control.nodes.recorder import RECORDER_QOS
    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_sim.graph import scenario_parameters

    with BagReader(bag) as reader:
        sc = scenario_from_run_data(reader.run_data())
    loop = build_loop(sc)
    params = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]
    nodes = [AllocatorNode(loop=loop, context=ros.context, parameter_overrides=params),
             SaturationNode(loop=loop, context=ros.context, parameter_overrides=params)]
    player = PlayerNode(str(bag), topics=['/hfd/nominal_force'], lockstep='/hfd/force_cmd',
                        context=ros.context)
    sink = rclpy.create_node('sink', context=ros.context)
    got = []
    sink.create_subscription(
        JointState, '/hfd/force_cmd',
        lambda m: got.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec,
                              np.asarray(m.effort, dtype=np.float64).tobytes())), RECORDER_QOS)
    executor = EventsExecutor(context=ros.context)
    for node in nodes + [player, sink]:
        executor.add_node(node)
    try:
        assert player.wait_for_subscribers(executor, 10.0)
        assert spin_until(executor, lambda: all(
            n.count_subscribers('/hfd/force_cmd') >= 2 for n in [sink]), 10.0)
        player.play(executor, ack_timeout_s=10.0)
        assert spin_until(executor, lambda: len(got) >= sc.n_steps, 10.0)
    finally:
        executor.shutdown()
        for node in nodes + [player, sink]:
            node.destroy_node()
    return got


def assert_replay_bit_for_bit(ros, bag):
    expected = recorded_forces(bag)
    got = replay_into_nodes(ros, bag)
    assert len(got) == len(expected)
    mismatched = [k for k, (a, b) in enumerate(zip(got, expected)) if a != b]
    assert not mismatched, f'{len(mismatched)} samples differ, first k={mismatched[0]}'


#: Relative bound [of max |u|] for a bag recorded on another machine or library build. The PB
#: design (spectral factor, H∞ synthesis) runs in LAPACK; another CPU kernel or OpenBLAS build
#: rounds it differently in the last bits, and the allocator carries that into its output
#: (measured: the committed reference bag, made on a previous machine, replays on an AMD EPYC
#: with numpy 2.4.6 / scipy 1.17.1 to 2e-11 N of 14.3 N, 1.4e-12 relative). 1e-9 leaves ~700x
#: margin and still fails for any change of the core's numbers (a sample of delay, a coefficient).
CROSS_MACHINE_RTOL = 1e-9


def assert_replay_close(ros, bag, rtol=CROSS_MACHINE_RTOL):
    expected = recorded_forces(bag)
    got = replay_into_nodes(ros, bag)
    assert [k for k, _ in got] == [k for k, _ in expected]
    a = np.array([np.frombuffer(e, dtype=np.float64) for _, e in got])
    b = np.array([np.frombuffer(e, dtype=np.float64) for _, e in expected])
    err = np.max(np.abs(a - b))
    print(f'replay of {bag.name}: max |du| {err:.3g} N of max |u| {np.max(np.abs(b)):.4g} N')
    assert err <= rtol * np.max(np.abs(b)), (
        f'{int(np.sum(np.any(a != b, axis=1)))} samples differ, max {err:.3g} N > '
        f'{rtol:g} x max |u|: the core changed since the recording')


def test_replay_of_a_fresh_offline_bag_reproduces_force_commands_bit_for_bit(ros, tmp_path):
    from hfd_control.runs.offline import write_offline_bag
    from hfd_control.core.scenario import load_scenario
    bag = tmp_path / 'pb'
    write_offline_bag(load_scenario(allocator='pb', duration_s=0.1), bag)
    assert_replay_bit_for_bit(ros, bag)


@pytest.mark.skipif(not (REFERENCE / 'metadata.yaml').is_file(), reason='no reference bag')
def test_replay_of_the_reference_bag_reproduces_force_commands(ros):
    """The committed bag was recorded on another machine: equal to :data:`CROSS_MACHINE_RTOL`
    (bit for bit on the machine that made it; the fresh-bag test above shows bit for bit here).
    Fails with 'the core changed since the recording' after a change of the core's numbers:
    remake the bag as bags/README.md says."""
    assert_replay_close(ros, REFERENCE)
