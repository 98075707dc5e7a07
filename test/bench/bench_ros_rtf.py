"""Benchmark: the lock-step ROS graph against the offline loop, and the control chain's latency.

1. **Lock-step 10 kHz** (the reference scenario, 5.62 s, 56,200 samples) for each allocator
   (default pb and optimal), all in one run: the offline core loop, the graph in one process with
   the intra-process hand-off (``handoff intra``, docs/realtime_chain.md), the same with the bag
   recorder, and (unless ``--no-dds``) both again with every hop over DDS (``handoff dds``, the
   hand-off before issue 17). Prints wall time and process CPU time, each as a ratio to the
   offline loop's of the same run (issue 17 targets: wall <= 4x, <= 6x with the recorder), and
   whether the graph's metrics equal the offline ones (issue 3: P_total_W within 1e-9 relative,
   errors within 1e-6 µm; the graph is in fact bit-identical).
2. **Chain latency at 1 kHz** (``--latency-s``, default 5 s): the nodes free-running
   (``lockstep:=false``, trajectory ``trigger:=joint_states``, the 1 kHz PID preset) in one
   process with a stand-in for the driver: a node that publishes ``/hfd/joint_states`` from a
   1 kHz steady timer (the plant model advanced with the newest command) and takes
   ``/hfd/force_cmd``. Latency = from just before the joint-state publish of cycle k to the
   reception of the command stamped k; a command that has not come by the next cycle is
   ``late``. Issue 17 wants p99 <= 400 µs so that the driver's cycle fits.

Figures, not timed assertions: the machine is shared and noisy (compare ratios within one run;
CPU time is the steadier figure on a loaded machine).

Run: ``.venv/bin/python test/bench/bench_ros_rtf.py [--duration S] [--allocators pb optimal]
[--no-dds] [--latency-s S] [--processes] [--domain-id N]``
(or ``.venv/bin/python -m pytest -s test/bench/bench_ros_rtf.py``).
"""
import argparse
import os
import shutil
import tempfile
import time

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import offline_loop, run_loop
from hfd_sim.graph import run_inprocess, run_processes

#: Private domain (100 or 101, outside the test suites' 20..99) so that another graph running on
#: this machine does not cross-talk (the nodes would drop its messages, and the run would stall).
DOMAIN = 100 + os.getpid() % 2


def offline_timed(sc):
    """The offline loop's metrics, wall and CPU time [s] of its sample loop."""
    loop = offline_loop(sc)
    t0, c0 = time.perf_counter(), time.process_time()
    log = run_loop(loop)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    from hfd_control.core.simulation import loop_metrics
    return loop_metrics(loop, log, wall), wall, cpu


def equal_to_offline(out, off) -> str:
    d_p = abs(out['P_total_W'] - off['P_total_W']) / abs(off['P_total_W'])
    d_max = abs(out['max_err_um'] - off['max_err_um'])
    d_rms = abs(out['rms_err_um'] - off['rms_err_um'])
    if not (d_p <= 1e-9 and d_max <= 1e-6 and d_rms <= 1e-6):
        return f'OUT OF TOLERANCE (|dP|/P {d_p:.1e}, dmax {d_max:.1e} µm, drms {d_rms:.1e} µm)'
    same = all(out[k] == off[k] for k in off if k != 'wall_s')
    return 'bit-identical' if same else 'within tolerance'


def graph_vs_offline(allocator: str, duration=None, dds: bool = True, domain: int = DOMAIN,
                     processes: bool = False) -> dict:
    """Section 1 for one allocator; returns {mode: (wall ratio, cpu ratio, check)}."""
    kw = {} if duration is None else {'duration_s': duration}
    sc = load_scenario(allocator=allocator, **kw)
    off, off_wall, off_cpu = offline_timed(sc)
    print(f'{allocator:8s} offline loop      {sc.n_steps} samples: wall {off_wall:7.2f} s, '
          f'cpu {off_cpu:7.2f} s', flush=True)
    modes = [('intra', False), ('intra', True)] + ([('dds', False), ('dds', True)] if dds else [])
    results = {}
    for handoff, record in modes:
        tmp = tempfile.mkdtemp(prefix='hfd_bench_') if record else None
        stats = {}
        try:
            out = run_inprocess(sc, domain_id=domain, handoff=handoff,
                                record=f'{tmp}/bag' if tmp else None, stats=stats)
            out['cpu_s'] = stats['cpu_s']
        finally:
            if tmp:
                shutil.rmtree(tmp, ignore_errors=True)
        rw, rc = out['wall_s'] / off_wall, out['cpu_s'] / off_cpu
        label = f'{handoff}{" + recorder" if record else ""}'
        check = equal_to_offline(out, off)
        print(f'{allocator:8s} graph {label:16s} wall {out["wall_s"]:7.2f} s ({rw:5.2f}x), '
              f'cpu {out["cpu_s"]:7.2f} s ({rc:5.2f}x), rtf {out["rtf"]:.3f}, {check}',
              flush=True)
        results[label] = (rw, rc, check)
    if processes:
        out = run_processes(sc, domain_id=domain, timeout_s=1800.0)
        print(f'{allocator:8s} graph processes    wall {out["wall_s"]:7.2f} s '
              f'({out["wall_s"] / off_wall:5.2f}x), rtf {out["rtf"]:.3f}, '
              f'{equal_to_offline(out, off)}', flush=True)
    return results


# ---- section 2: the chain's latency at 1 kHz ----
def chain_latency(allocator: str, handoff: str, seconds: float, domain: int = DOMAIN) -> dict:
    """The free-running chain at 1 kHz in one process (see the module); latency figures [µs]."""
    import rclpy
    from rclpy.clock import Clock as RosClock
    from rclpy.clock import ClockType
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes import messages as m
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.base import HfdNode, spin_for
    from hfd_control.nodes.controller import ControllerNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.graph_common import config_file, scenario_parameters
    from hfd_sim.inprocess import make_bus
    from hfd_sim.run import preset_scenario

    sc = load_scenario(preset_scenario(1000.0), allocator=allocator)
    loop = build_loop(sc)
    n_cycles = int(seconds * sc.rate_hz)

    class DriverStandIn(HfdNode):
        """Publishes z[k] at the rate from a steady timer, applies the newest u (ZOH)."""

        def __init__(self, **kw):
            super().__init__('cia402_driver', **kw)
            self.plant = self.loop.plant
            self.d = [float(x) for x in self.loop.disturbance[:self.scenario.n_steps]]
            self.pub = self.sampled_publisher(m.TOPIC_JOINT_STATES)
            self.sub = self.create_subscription(JointState, m.TOPIC_FORCE_CMD, self.on_cmd,
                                                m.SAMPLED_QOS, raw=True)
            self.u = (0.0, 0.0)
            self.k = -1
            self.t_pub = 0
            self.got = True
            self.lat_ns, self.late = [], 0
            self.timer = None

        def start(self):
            self.timer = self.create_timer(1.0 / self.scenario.rate_hz, self.cycle,
                                           clock=RosClock(clock_type=ClockType.STEADY_TIME))

        def cycle(self):
            if self.k >= 0:
                if not self.got:
                    self.late += 1
                self.plant.update(self.u[0], self.u[1], self.d[self.k % len(self.d)])
            self.k += 1
            if self.k >= n_cycles:
                self.timer.cancel()
                return
            self.got = False
            data = m.JOINT_STATES.encode(self.k * self.dt_ns, *self.plant.output())
            self.t_pub = time.perf_counter_ns()
            self.pub.publish(data)

        def on_cmd(self, data):
            now = time.perf_counter_ns()
            reason, t_ns, u = m.FORCE.decode(data)
            if reason is None and t_ns == self.k * self.dt_ns and not self.got:
                self.got = True
                self.lat_ns.append(now - self.t_pub)
                self.u = u

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain,
               args=['--ros-args', '--params-file', config_file()])
    bus = make_bus(handoff)
    params = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]
    params.append(Parameter('lockstep', value=False))
    kw = {'loop': loop, 'context': ctx, 'intra_process': bus}
    nodes = [TrajectoryNode(parameter_overrides=params + [Parameter('trigger',
                                                                    value='joint_states')], **kw),
             ControllerNode(parameter_overrides=params, **kw),
             AllocatorNode(parameter_overrides=params, **kw),
             SaturationNode(parameter_overrides=params, **kw)]
    driver = DriverStandIn(parameter_overrides=params, **kw)
    nodes.append(driver)
    executor = EventsExecutor(context=ctx)
    try:
        for node in nodes:
            executor.add_node(node)
        if bus is not None:
            bus.use_executor(executor)
        deadline = time.monotonic() + 30.0
        # readers of the joint states: trajectory, controller (+ the optimal allocator)
        need = 3 if allocator == 'optimal' else 2
        while time.monotonic() < deadline and not (
                driver.pub.get_subscription_count() >= need
                and driver.sub.get_publisher_count() >= 1):
            spin_for(executor, 0.05)
        spin_for(executor, 0.3)
        c0 = time.process_time()
        driver.start()
        end = time.monotonic() + seconds * 3 + 10.0
        while driver.k < n_cycles and time.monotonic() < end:
            spin_for(executor, 0.1)
        cpu = time.process_time() - c0
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    lat = sorted(driver.lat_ns)
    if not lat:
        return {'cycles': driver.k, 'received': 0}

    def pct(p):
        return lat[min(len(lat) - 1, int(p / 100 * len(lat)))] / 1e3
    return {'cycles': driver.k, 'received': len(lat), 'late': driver.late,
            'p50_us': pct(50), 'p99_us': pct(99), 'max_us': lat[-1] / 1e3,
            'cpu_share': cpu / seconds}


def latency_report(allocator: str, seconds: float, dds: bool = True,
                   domain: int = DOMAIN) -> dict:
    results = {}
    for handoff in ('intra', 'dds') if dds else ('intra',):
        r = chain_latency(allocator, handoff, seconds, domain)
        results[handoff] = r
        if not r.get('received'):
            print(f'{allocator:8s} 1 kHz chain {handoff:5s}: no command received', flush=True)
            continue
        print(f'{allocator:8s} 1 kHz chain {handoff:5s}: joint_states k -> force_cmd k over '
              f'{r["received"]} of {r["cycles"]} cycles: p50 {r["p50_us"]:6.0f} µs, p99 '
              f'{r["p99_us"]:6.0f} µs, max {r["max_us"]:6.0f} µs; late (not by the next '
              f'cycle) {r["late"]}; process cpu {100 * r["cpu_share"]:.0f} % of one core',
              flush=True)
    return results


def test_ros_rtf():
    for allocator in ('pb', 'optimal'):
        for _rw, _rc, check in graph_vs_offline(allocator, dds=False).values():
            assert not check.startswith('OUT')
        latency_report(allocator, 2.0, dds=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, help='run length [s] (default: the scenario, '
                    '5.62 s)')
    ap.add_argument('--allocators', nargs='+', default=['pb', 'optimal'],
                    choices=['none', 'smb', 'pb', 'optimal'])
    ap.add_argument('--no-dds', action='store_true', help='skip the handoff dds runs')
    ap.add_argument('--latency-s', type=float, default=5.0,
                    help='length of each 1 kHz latency run [s] (0: skip)')
    ap.add_argument('--processes', action='store_true',
                    help='also the graph with one process per node')
    ap.add_argument('--domain-id', type=int, default=DOMAIN)
    args = ap.parse_args()
    for alloc in args.allocators:
        graph_vs_offline(alloc, args.duration, not args.no_dds, args.domain_id, args.processes)
    if args.latency_s > 0:
        for alloc in args.allocators:
            latency_report(alloc, args.latency_s, not args.no_dds, args.domain_id)


if __name__ == '__main__':
    main()
