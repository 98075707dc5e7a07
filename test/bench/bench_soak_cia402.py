"""Soak benchmark: the graph through the CiA 402 driver (simulated drives), free-running at 1 kHz.

The five nodes in one process (EventsExecutor) as on a machine (``lockstep:=false``, trajectory
triggered by joint states), the driver running its SYNC cycle on a 1 kHz steady-clock timer and
talking CANopen to two simulated CiA 402 drives on python-can's ``virtual`` bus (issue 13, item 8).
Prints, for ``--duration`` seconds of wall time (default 600 s = 10 minutes):

* cycles run and **missed cycles**: periods of the span from the first to the last cycle in
  which no cycle ran (``span x rate + 1 - cycles``; rclpy's timer does not drift, it skips),
  and **late cycles** (an interval between two cycle starts above 1.5 periods);
* **cycle-time jitter**: interval between two cycle starts minus the 1 ms period, p50 / p99 /
  max of its absolute value [µs], and the interval's p50 / p99 / max [ms];
* **command latency**: wall time from the driver publishing ``/hfd/joint_states`` of sample k
  to it receiving ``/hfd/force_cmd`` stamped k (the three hops controller -> saturation ->
  driver plus the allocator's), p50 / p99 / max [µs]; **late commands**: cycles that found the
  command of the previous sample not yet arrived (they apply an older one);
* faults latched by the safety supervisor (watchdog, following error, ...).

Figures, not assertions; the suite does not run this file (``make bench`` does).
Run: ``.venv/bin/python test/bench/bench_soak_cia402.py [--duration S] [--allocator none|smb]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from array import array

import numpy as np

#: Private domain (outside the test suites' 20..99 and bench_ros_rtf's 100/101).
DOMAIN = 98


def percentiles(x, scale=1.0):
    if len(x) == 0:
        return 'n/a'
    a = np.asarray(x) * scale
    return (f'p50 {np.percentile(a, 50):.1f}, p99 {np.percentile(a, 99):.1f}, '
            f'max {np.max(a):.1f}')


def soak(duration_s: float, allocator: str = 'none', rate_hz: float = 1000.0) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.task import Future

    from hfd_control.core.scenario import load_scenario
    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes import messages as m
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.cia402_driver import Cia402DriverNode
    from hfd_control.nodes.controller import ControllerNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.graph import config_file, scenario_parameters
    from hfd_sim.run import preset_scenario

    # the driver's simulated drives play the scenario's disturbance for its whole duration
    sc = load_scenario(preset_scenario(rate_hz), allocator=allocator,
                       duration_s=float(duration_s) + 30.0)
    loop = build_loop(sc)
    n = sc.n_steps
    dt_ns = m.dt_to_ns(sc.dt)

    class SoakDriver(Cia402DriverNode):
        """The driver node with time stamps taken in its own callbacks."""

        def __init__(self, **kw):
            self.t_cycle = array('d')
            self.t_pub = np.full(n + 1, np.nan)
            self.latency = array('d')
            self.late = 0
            super().__init__(**kw)

        def _cycle(self):
            self.t_cycle.append(time.perf_counter())
            last_ns = self.command_gate.last_ns
            if self.running and (last_ns is None or last_ns < self.k * self.dt_ns):
                self.late += 1
            super()._cycle()

        def _publish(self, fb):
            super()._publish(fb)
            if 0 <= self.k <= n:
                self.t_pub[self.k] = time.perf_counter()

        def _on_force_cmd(self, data):
            t = time.perf_counter()
            reason, t_ns, _ = m.FORCE.decode(data)
            k = t_ns // dt_ns if reason is None else -1
            if 0 <= k <= n and not np.isnan(self.t_pub[k]):
                self.latency.append(t - self.t_pub[k])
            super()._on_force_cmd(data)

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN,
               args=['--ros-args', '--params-file', config_file()])
    common = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]
    common.append(Parameter('lockstep', value=False))
    executor = EventsExecutor(context=ctx)
    nodes = []
    try:
        nodes.append(TrajectoryNode(loop=loop, context=ctx, parameter_overrides=common + [
            Parameter('trigger', value='joint_states')]))
        for cls in (ControllerNode, AllocatorNode, SaturationNode):
            nodes.append(cls(loop=loop, context=ctx, parameter_overrides=common))
        driver = SoakDriver(loop=loop, context=ctx, parameter_overrides=common + [
            Parameter('simulate_drives', value=True), Parameter('interface', value='virtual'),
            Parameter('channel', value=f'soak_{os.getpid()}'),
            Parameter('wait_for_graph', value='own'), Parameter('settle_s', value=0.5)])
        nodes.append(driver)
        for node in nodes:
            executor.add_node(node)
        done = Future()
        t_wall = time.monotonic()
        stop_at = None
        # the EventsExecutor does not return from a timed spin while events flow: end on a
        # future, completed by a timer of the driver's node
        timer = driver.create_timer(0.2, lambda: None)

        def tick():
            nonlocal stop_at
            if stop_at is None and driver.running:
                stop_at = time.monotonic() + duration_s
                print(f'soak: drives enabled after {time.monotonic() - t_wall:.1f} s; running '
                      f'{duration_s:g} s', file=sys.stderr)
            if (stop_at is not None and time.monotonic() >= stop_at) or driver.finished.done() \
                    or time.monotonic() - t_wall > duration_s + 120.0:
                if not done.done():
                    done.set_result(True)
        timer.callback = tick
        try:
            while not done.done():
                executor.spin_until_future_complete(done, timeout_sec=1.0)
        except KeyboardInterrupt:
            print('soak: interrupted, partial figures', file=sys.stderr)
        t_cycle = np.asarray(driver.t_cycle)
        sup = driver.supervisor
        faults = {f.name: r for f, r in sup.faults.items()}
        latency = np.asarray(driver.latency)
        late = driver.late
        error = driver.error
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    period = 1.0 / rate_hz
    iv = np.diff(t_cycle)
    span = t_cycle[-1] - t_cycle[0] if len(t_cycle) > 1 else 0.0
    expected = int(round(span * rate_hz)) + 1
    return {'rate_hz': rate_hz, 'allocator': allocator, 'duration_s': span,
            'cycles': len(t_cycle), 'expected_cycles': expected,
            'missed_cycles': max(expected - len(t_cycle), 0),
            'late_cycles': int(np.sum(iv > 1.5 * period)),
            'intervals': iv, 'jitter': np.abs(iv - period),
            'latency': latency, 'late_commands': late, 'faults': faults, 'error': error}


def report(r: dict) -> str:
    lines = [
        f'soak: graph through cia402_driver + simulated drives, free-running at '
        f'{r["rate_hz"]:g} Hz, allocator {r["allocator"]}, {r["duration_s"]:.1f} s',
        f'  cycles {r["cycles"]} of {r["expected_cycles"]} periods: missed cycles '
        f'{r["missed_cycles"]} ({100 * r["missed_cycles"] / max(r["expected_cycles"], 1):.2f} %), '
        f'late cycles (interval > 1.5 periods) {r["late_cycles"]}',
        f'  cycle interval [ms]: {percentiles(r["intervals"], 1e3)}',
        f'  jitter |interval - period| [us]: {percentiles(r["jitter"], 1e6)}',
        f'  command latency joint_states k -> force_cmd k [us]: '
        f'{percentiles(r["latency"], 1e6)} ({len(r["latency"])} commands)',
        f'  late commands (cycle found the previous sample\'s command missing): '
        f'{r["late_commands"]} of {r["cycles"]}',
        f'  faults latched: {r["faults"] or "none"}' + (f'; error: {r["error"]}'
                                                        if r['error'] else ''),
    ]
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=600.0, metavar='S',
                    help='wall time of the soak after the drives are enabled [s] (default 600)')
    ap.add_argument('--allocator', choices=['none', 'smb'], default='none',
                    help='allocator (PB is refused by the driver: raw peaks > 444 N, README)')
    args = ap.parse_args(argv)
    if not args.duration > 0:
        ap.error(f'--duration must be > 0 s, got {args.duration}')
    print(report(soak(args.duration, args.allocator)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
