"""Write the bag of an offline core run, laid out as the recorder writes a lock-step run.

``python -m hfd_control.runs.offline OUT [--duration S] [--allocator pb] [--force-limit N]``

Per sample k, in the order the graph publishes them: ``/clock``, ``/hfd/joint_states``,
``/hfd/disturbance``, ``/hfd/reference``, ``/hfd/nominal_force``, ``/hfd/allocation``,
``/hfd/force_cmd``, ``/hfd/allocation_applied``, ``/hfd/proxy`` (PB only), each stamped
``k * dt`` with the types and channel names of the topic contract (:mod:`hfd_control.contract`);
MCAP ``sequence`` = k + 1 (as the recorder's ``stamp`` sequence source) and receive time =
``k * dt`` (there is no wall clock offline). The CDR bytes come from the contract's codecs, the
ones the nodes publish with; no rclpy is needed. Used to make the reference bag without a running
graph, and by the tests.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hfd_control import contract as c
from hfd_control.runs.run_data import run_data
from hfd_control.bag.writer import BagWriter
from hfd_control.core.choices import PROXY_ALLOCATORS


def write_offline_bag(sc: Any, path: str | Path, compression: str = 'zstd') -> dict[str, Any]:
    """Run scenario ``sc`` offline and write its bag to ``path``; returns the run's metrics.

    The messages are serialized with the nodes' own codecs (:mod:`hfd_control.contract`), so
    they are the bytes the graph would publish for the same samples.
    """
    from hfd_control.core.simulation import run_offline
    from hfd_control.core.trajectory import TrajectoryGenerator

    res = run_offline(sc)
    log = res.log
    trajectory = TrajectoryGenerator(sc.trajectory, sc.dt, sc.n_steps)
    clock = c.ClockCodec()
    pb = sc.allocator in PROXY_ALLOCATORS
    topics = [c.TOPIC_CLOCK, c.TOPIC_JOINT_STATES, c.TOPIC_DISTURBANCE, c.TOPIC_REFERENCE,
              c.TOPIC_NOMINAL_FORCE, c.TOPIC_ALLOCATION, c.TOPIC_FORCE_CMD,
              c.TOPIC_ALLOCATION_APPLIED] + ([c.TOPIC_PROXY] if pb else [])
    from hfd_control.core.simulation import SATURATION_COUNTERS
    writer = BagWriter(path, compression=compression, run_data=run_data(
        sc, origin='offline', **{key: str(res.metrics[key]) for key in SATURATION_COUNTERS}))
    for topic in topics:
        writer.add_topic(topic, c.CONTRACT_TOPICS[topic])
    dt_ns = c.dt_to_ns(sc.dt)
    for k in range(len(log.t)):
        t_ns = k * dt_ns
        data = [
            clock.encode(t_ns),
            c.JOINT_STATES.encode(t_ns, *log.z[k]),
            c.DISTURBANCE.encode(t_ns, log.d[k]),
            c.REFERENCE.encode(t_ns, *trajectory.sample(k)),
            c.FORCE.encode(t_ns, *log.u0[k]),
            c.ALLOCATION.encode(t_ns, log.v[k, 0]),
            c.FORCE.encode(t_ns, *log.u[k]),
            c.APPLIED.encode(t_ns, log.v[k, 1]),
        ] + ([c.PROXY.encode(t_ns, *log.proxy[k])] if pb else [])
        for topic, payload in zip(topics, data):
            writer.write(topic, payload, t_ns, t_ns, k + 1)
    writer.close()
    return res.metrics


def main(argv: list[str] | None = None) -> int:
    """Command line (see module doc)."""
    from hfd_control.core.factory import check_design
    from hfd_control.core.scenario import load_scenario

    parser = argparse.ArgumentParser(prog='python -m hfd_control.runs.offline',
                                     description='Bag of an offline core run.')
    parser.add_argument('out', help='bag directory to create')
    parser.add_argument('--scenario', help='scenario YAML (default: the reference scenario)')
    parser.add_argument('--allocator', default='pb', choices=('none', 'smb', 'pb'))
    parser.add_argument('--force-limit', type=float, help='force limit [N]')
    parser.add_argument('--duration', type=float, help='simulated duration [s]')
    args = parser.parse_args(argv)
    sc = load_scenario(args.scenario, allocator=args.allocator, force_limit=args.force_limit)
    check_design(sc)
    if args.duration:
        sc = sc.replace(duration_s=args.duration)
    metrics = write_offline_bag(sc, args.out)
    print(f'wrote {args.out}: {metrics["steps"]} samples, P_total {metrics["P_total_W"]:.4f} W')
    return 0


if __name__ == '__main__':
    sys.exit(main())
