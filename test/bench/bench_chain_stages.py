"""Benchmark: the per-sample cost of each stage of the control chain (issue 17).

What ``cycle: chain`` runs on the CiA 402 driver's cycle thread every period, stage by stage,
without the drives, the bus and the rest of the process competing for it:

* **core**: the offline loop of the 1 kHz preset (``config/scenarios/cia402_1khz.yaml``) with
  each core call timed (``trajectory.sample``, ``controller.step``, ``allocator.output``,
  ``saturation.step``, ``allocator.update``);
* **nodes**: the four chain nodes (trajectory, controller, allocator, saturation; free-running,
  as on hardware) on one intra-process bus, stepped from this thread the way the driver's cycle
  steps them (publish ``/hfd/joint_states`` k, ``IntraProcessBus.run_inline``), a stand-in
  driver node closing the loop through the core plant; every bus callback timed per
  (node, topic), so a node's figure is its callbacks' sum (decode, checks, core, encode,
  publish). ``node - core`` is the node layer.

Prints mean / p50 / p99 / max [µs] per sample, wall (``perf_counter``) and the thread's CPU
(``thread_time``) for the whole sample. Figures, not assertions: machines are shared and noisy
(compare within one run).

Run: ``.venv/bin/python test/bench/bench_chain_stages.py [--allocator optimal] [--samples N]``
"""
import argparse
import json
import os
import sys
import time
from collections import defaultdict

import numpy as np

#: Private domain (outside the test suites' 20..99 and the other benches' 98, 100, 101).
DOMAIN = 97


def _stats(x):
    a = np.asarray(x) * 1e6
    if not len(a):
        return None
    return {'mean_us': round(float(a.mean()), 2), 'p50_us': round(float(np.median(a)), 2),
            'p99_us': round(float(np.percentile(a, 99)), 2),
            'max_us': round(float(a.max()), 1)}


def core_stages(sc, loop, n: int) -> dict:
    """The offline loop with each core call timed [s per call]."""
    pc = time.perf_counter
    plant, traj, ctrl = loop.plant, loop.trajectory, loop.controller
    alloc, sat = loop.allocator, loop.saturation
    d = loop.disturbance.tolist()
    t = defaultdict(list)
    for k in range(n):
        zk = plant.output()
        t0 = pc()
        yd, vd, ad = traj.sample(k)
        t1 = pc()
        u01, u02 = ctrl.step(yd, vd, ad, zk[1])
        t2 = pc()
        vk = alloc.output(zk)
        t3 = pc()
        u1, u2, va = sat.step(u01, u02, vk)
        t4 = pc()
        alloc.update(u01, u02, u1, u2, va, zk)
        t5 = pc()
        plant.update(u1, u2, d[k % len(d)])
        t['trajectory'].append(t1 - t0)
        t['controller'].append(t2 - t1)
        t['allocator'].append(t3 - t2 + t5 - t4)
        t['saturation'].append(t4 - t3)
        t['chain'].append(t5 - t0)
    return {k: _stats(v) for k, v in t.items()}


def node_stages(sc, loop, n: int, domain: int) -> dict:
    """The chain nodes on one bus, stepped inline from this thread (see the module)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from hfd_control.nodes import messages as m
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.base import HfdNode
    from hfd_control.nodes.controller import ControllerNode
    from hfd_control.nodes.intra_process import IntraProcessBus
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.graph import config_file, scenario_parameters

    plant = loop.plant
    d = loop.disturbance.tolist()
    dt_ns = m.dt_to_ns(sc.dt)

    class StandIn(HfdNode):
        """The driver's place: publishes z[k], takes u[k] (no drives, no checks of its own)."""

        CHAIN_NODE = True

        def __init__(self, **kw):
            super().__init__('standin_driver', **kw)
            self.pub = self.sampled_publisher(m.TOPIC_JOINT_STATES)
            self.u = (0.0, 0.0)
            self.got = -1
            self.sampled_input(m.TOPIC_FORCE_CMD, m.FORCE, self._on_u)

        def _on_u(self, t_ns, u):
            self.u = u
            self.got = t_ns

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=['--ros-args', '--params-file', config_file()])
    common = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]
    common.append(Parameter('lockstep', value=False))
    bus = IntraProcessBus()
    executor = EventsExecutor(context=ctx)
    bus.use_executor(executor)
    kw = {'loop': loop, 'context': ctx, 'intra_process': bus}
    nodes = []
    try:
        nodes.append(TrajectoryNode(parameter_overrides=common + [
            Parameter('trigger', value='joint_states')], **kw))
        for cls in (ControllerNode, AllocatorNode, SaturationNode):
            nodes.append(cls(parameter_overrides=common, **kw))
        driver = StandIn(parameter_overrides=common, **kw)
        nodes.append(driver)
        for node in nodes:
            executor.add_node(node)
        executor.spin_once(timeout_sec=0.2)
        spent = defaultdict(float)
        pc = time.perf_counter

        def timed(cb, key):
            def wrapper(data):
                t0 = pc()
                cb(data)
                spent[key] += pc() - t0
            return wrapper
        for topic, subs in bus._subs.items():
            for sub in subs:
                sub.callback = timed(sub.callback, sub.node.get_name())
        per = defaultdict(list)
        wall, cpu = [], []
        missing = 0
        bus.inline_here()
        t0_ns = 10 * dt_ns      # the driver's first stamp is not 0 on hardware either
        try:
            for k in range(n):
                z = plant.output()
                spent.clear()
                w0, c0 = pc(), time.thread_time()
                t_ns = t0_ns + k * dt_ns
                driver.pub.publish(m.JOINT_STATES.encode(t_ns, *z))
                bus.run_inline()
                wall.append(pc() - w0)
                cpu.append(time.thread_time() - c0)
                for key, s in spent.items():
                    per[key].append(s)
                if driver.got != t_ns:
                    missing += 1       # free-running: sample 0 has no reference yet
                plant.update(driver.u[0], driver.u[1], d[k % len(d)])
        finally:
            bus.inline_off()
        rejected = {nd.get_name(): dict(nd.counters.rejected) for nd in nodes
                    if nd.counters.rejected}
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    out = {k: _stats(v) for k, v in per.items()}
    out['chain_wall'] = _stats(wall)
    out['chain_cpu'] = _stats(cpu)
    out['rejected'] = rejected
    out['samples_without_command'] = missing
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--allocator', choices=('none', 'smb', 'pb', 'optimal'), default='optimal')
    ap.add_argument('--rate', type=float, choices=(1000.0, 2000.0), default=1000.0)
    ap.add_argument('--samples', type=int, default=5000,
                    help='samples per part (default 5000; the move is 5620 at 1 kHz)')
    ap.add_argument('--domain-id', type=int, default=DOMAIN)
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    if args.samples < 10:
        ap.error(f'--samples must be >= 10, got {args.samples}')
    from hfd_control.core.scenario import load_scenario
    from hfd_control.core.simulation import build_loop
    from hfd_sim.run import preset_scenario
    sc = load_scenario(preset_scenario(args.rate), allocator=args.allocator)
    core = core_stages(sc, build_loop(sc).build(), args.samples)
    nodes = node_stages(sc, build_loop(sc).build(), args.samples, args.domain_id)
    out = {'allocator': args.allocator, 'rate_hz': args.rate, 'samples': args.samples,
           'load': os.getloadavg()[0], 'core': core, 'nodes': nodes}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f'chain stages, allocator {args.allocator}, {args.rate:g} Hz, {args.samples} samples, '
          f'load {out["load"]:.2f}; [µs per sample] mean / p50 / p99 / max')
    names = {'trajectory': 'trajectory', 'controller': 'controller', 'allocator': 'allocator',
             'saturation': 'saturation', 'standin_driver': 'driver (force_cmd in)'}
    for key, label in names.items():
        c, nd = core.get(key), nodes.get(key)
        cs = (f'{c["mean_us"]:7.1f} {c["p50_us"]:7.1f} {c["p99_us"]:7.1f} {c["max_us"]:8.1f}'
              if c else ' ' * 32)
        ns = (f'{nd["mean_us"]:7.1f} {nd["p50_us"]:7.1f} {nd["p99_us"]:7.1f} '
              f'{nd["max_us"]:8.1f}' if nd else '')
        layer = f'{nd["mean_us"] - c["mean_us"]:7.1f}' if c and nd else ''
        print(f'  {label:22s} core {cs}   node {ns}   node layer {layer}')
    c = core['chain']
    w, u = nodes['chain_wall'], nodes['chain_cpu']
    print(f'  {"whole chain":22s} core {c["mean_us"]:7.1f} {c["p50_us"]:7.1f} {c["p99_us"]:7.1f} '
          f'{c["max_us"]:8.1f}   nodes wall {w["mean_us"]:.1f} / {w["p50_us"]:.1f} / '
          f'{w["p99_us"]:.1f} / {w["max_us"]:.1f}, cpu {u["mean_us"]:.1f} / {u["p50_us"]:.1f} / '
          f'{u["p99_us"]:.1f} / {u["max_us"]:.1f}')
    print(f'  samples without a command: {nodes["samples_without_command"]}')
    if nodes['rejected']:
        print(f'  rejected: {nodes["rejected"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
