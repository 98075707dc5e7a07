"""Write the bag of an offline core run, laid out as the recorder writes a lock-step run.

``python -m hfd_control.bag.offline OUT [--duration S] [--allocator pb] [--force-limit N]``

Per sample k, in the order the graph publishes them: ``/clock``, ``/hfd/joint_states``,
``/hfd/disturbance``, ``/hfd/reference``, ``/hfd/nominal_force``, ``/hfd/allocation``,
``/hfd/force_cmd``, ``/hfd/allocation_applied``, ``/hfd/proxy`` (PB only), each stamped
``k * dt`` with channel names of the topic contract; MCAP ``sequence`` = k + 1 (as the recorder's
``stamp`` sequence source) and receive time = ``k * dt`` (there is no wall clock offline). The CDR
bytes come from ``rosbags``' serializer (exact; rclpy's ``serialize_message`` appends padding).
Used to make the reference bag without ROS, and by the tests.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hfd_control.bag.run_data import run_data
from hfd_control.bag.writer import BagWriter

JS = 'sensor_msgs/msg/JointState'


def write_offline_bag(sc: Any, path: str | Path, compression: str = 'zstd') -> dict[str, Any]:
    """Run scenario ``sc`` offline and write its bag to ``path``; returns the run's metrics."""
    from rosbags.typesys import Stores, get_typestore

    from hfd_control.core.simulation import build_loop, run_offline
    from hfd_control.nodes import messages as m

    res = run_offline(sc)
    trajectory = build_loop(sc).trajectory
    log = res.log
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    joint_state, header, stamp_t = (types[JS], types['std_msgs/msg/Header'],
                                    types['builtin_interfaces/msg/Time'])
    clock_t = types['rosgraph_msgs/msg/Clock']
    empty = np.zeros(0)

    def js(stamp: Any, names: list[str], position=empty, velocity=empty, effort=empty) -> bytes:
        msg = joint_state(header=header(stamp=stamp, frame_id=''), name=names,
                          position=np.asarray(position, float),
                          velocity=np.asarray(velocity, float), effort=np.asarray(effort, float))
        return bytes(store.serialize_cdr(msg, JS))

    pb = sc.allocator == 'pb'
    topics = [m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES, m.TOPIC_DISTURBANCE, m.TOPIC_REFERENCE,
              m.TOPIC_NOMINAL_FORCE, m.TOPIC_ALLOCATION, m.TOPIC_FORCE_CMD,
              m.TOPIC_ALLOCATION_APPLIED] + ([m.TOPIC_PROXY] if pb else [])
    writer = BagWriter(path, compression=compression, run_data=run_data(
        sc, origin='offline', infeasible_samples=str(res.metrics['infeasible_samples'])))
    for topic in topics:
        writer.add_topic(topic, 'rosgraph_msgs/msg/Clock' if topic == m.TOPIC_CLOCK else JS)
    dt_ns = m.dt_to_ns(sc.dt)
    for k in range(len(log.t)):
        t_ns = k * dt_ns
        stamp = stamp_t(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        reference = trajectory.sample(k)   # (y_d, v_d, a_d)
        data = [
            bytes(store.serialize_cdr(clock_t(clock=stamp), 'rosgraph_msgs/msg/Clock')),
            js(stamp, m.JOINT_NAMES, log.z[k, :2], log.z[k, 2:]),
            js(stamp, m.DISTURBANCE_NAMES, effort=[log.d[k]]),
            js(stamp, m.REFERENCE_NAMES, [reference[0]], [reference[1]], [reference[2]]),
            js(stamp, m.FORCE_NAMES, effort=log.u0[k]),
            js(stamp, m.ALLOCATION_NAMES, effort=[log.v[k, 0]]),
            js(stamp, m.FORCE_NAMES, effort=log.u[k]),
            js(stamp, m.APPLIED_NAMES, effort=[log.v[k, 1]]),
        ] + ([js(stamp, m.PROXY_NAMES, effort=log.proxy[k])] if pb else [])
        for topic, payload in zip(topics, data):
            writer.write(topic, payload, t_ns, t_ns, k + 1)
    writer.close()
    return res.metrics


def main(argv: list[str] | None = None) -> int:
    """Command line (see module doc)."""
    from hfd_control.core.scenario import load_scenario

    parser = argparse.ArgumentParser(prog='python -m hfd_control.bag.offline',
                                     description='Bag of an offline core run.')
    parser.add_argument('out', help='bag directory to create')
    parser.add_argument('--scenario', help='scenario YAML (default: the reference scenario)')
    parser.add_argument('--allocator', default='pb', choices=('none', 'smb', 'pb'))
    parser.add_argument('--force-limit', type=float, help='force limit [N]')
    parser.add_argument('--duration', type=float, help='simulated duration [s]')
    args = parser.parse_args(argv)
    sc = load_scenario(args.scenario, allocator=args.allocator, force_limit=args.force_limit)
    if args.duration:
        sc = sc.replace(duration_s=args.duration)
    metrics = write_offline_bag(sc, args.out)
    print(f'wrote {args.out}: {metrics["steps"]} samples, P_total {metrics["P_total_W"]:.4f} W')
    return 0


if __name__ == '__main__':
    sys.exit(main())
