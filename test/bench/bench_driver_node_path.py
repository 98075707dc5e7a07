"""CPU time of the driver node's own per-cycle code, without the graph (issue 20, driver-node).

What the driver node does each free-running cycle besides the bus and the chain: publish the
sample (``/clock``, ``/hfd/joint_states``), take the force command (writer guard, stamp gate,
supervisor) and ask whether it came late. This bench calls exactly that, ``--cycles`` times
per repetition, on a constructed ``Cia402DriverNode`` (bus not opened, one matched writer of
``/hfd/force_cmd`` so commands are accepted), and prints the CPU time per cycle [µs] of each
repetition and the least of them. The soak (``bench_soak_cia402.py``) measures the whole cycle
(~450 µs here) with the chain and the drives; this isolates the part the node's refactoring
touched, whose change would be lost in the soak's noise on a shared machine.

It runs against another checkout too (``PYTHONPATH=<checkout>``: main's code before the
driver-node split, whose run record was on the node itself), so a before/after ratio is
measured in one session. Figures, not assertions; the suite does not run this file.
Run: ``.venv/bin/python test/bench/bench_driver_node_path.py [--cycles N] [--repeat R]
[--domain-id D]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

#: Private domain (outside the test suites' 20..99 and the other benches' 98, 100, 101).
DOMAIN = 97


def measure(cycles: int, repeat: int, domain_id: int) -> list:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    import hfd_control
    from hfd_control.cia402.driver import Feedback
    from hfd_control.core.scenario import load_scenario
    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes import messages as m
    from hfd_control.nodes.cia402_driver import Cia402DriverNode

    root = os.path.dirname(os.path.dirname(os.path.abspath(hfd_control.__file__)))
    loop = build_loop(load_scenario(os.path.join(root, 'config', 'scenarios',
                                                 'cia402_1khz.yaml'), allocator='none'))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = writer = None
    try:
        node = Cia402DriverNode(loop=loop, context=ctx, parameter_overrides=[
            Parameter('interface', value='virtual'),
            Parameter('channel', value=f'bench_node_path_{os.getpid()}'),
            Parameter('lockstep', value=False), Parameter('cycle', value='thread')])
        # the run's record: the node's time owner (before the split: the node itself)
        record = getattr(node, 'owner', node)
        writer = Node('fake_controller', context=ctx)
        writer.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        executor.add_node(writer)
        sub = getattr(record, 'sub_cmd', None) or getattr(node, '_sub_cmd')
        deadline = time.monotonic() + 20.0
        while sub.get_publisher_count() < 1:
            if time.monotonic() > deadline:
                raise RuntimeError('the writer of /hfd/force_cmd did not match within 20 s')
            executor.spin_once(timeout_sec=0.05)
        dt_ns = node.dt_ns
        data = [m.FORCE.encode(k * dt_ns, 20.0, 10.0) for k in range(cycles)]
        fbs = [Feedback(k=k, position_m=(0.0, 0.0), velocity_m_s=(0.0, 0.0), force_N=None,
                        states=None, statuswords=None) for k in range(cycles)]
        gate = record.command_gate
        max_age = node.config.safety.watchdog_cycles * dt_ns
        run = node.run
        record.running = True
        out = []
        for _ in range(repeat):
            gate.__init__(max_age)              # a fresh stamp order for the repetition
            c0 = time.thread_time()
            for k in range(cycles):
                node.publish_sample(fbs[k])
                node._on_force_cmd(data[k])
                run.command_late()
            out.append((time.thread_time() - c0) / cycles * 1e6)
        accepted = node.counters.accepted.get(m.TOPIC_FORCE_CMD, 0)
        if accepted != cycles * repeat or node.counters.rejected:
            raise RuntimeError(f'commands not all accepted: {accepted} of {cycles * repeat}, '
                               f'rejected {dict(node.counters.rejected)}')
        record.running = False
        return out
    finally:
        for n in (writer, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--cycles', type=int, default=20000, help='cycles per repetition')
    ap.add_argument('--repeat', type=int, default=7, help='repetitions (the least is reported)')
    ap.add_argument('--domain-id', type=int, default=DOMAIN, help=f'ROS domain (default {DOMAIN})')
    args = ap.parse_args(argv)
    if args.cycles < 100 or args.repeat < 1:
        ap.error(f'--cycles must be >= 100 and --repeat >= 1, got {args.cycles}, {args.repeat}')
    per = measure(args.cycles, args.repeat, args.domain_id)
    print(f'driver node per-cycle code: {min(per):.2f} us CPU per cycle (least of {args.repeat}: '
          + ' '.join(f'{p:.2f}' for p in per) + f'; {args.cycles} cycles each)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
