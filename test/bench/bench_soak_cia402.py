"""Soak benchmark: the graph through the CiA 402 driver, free-running, drives in their own process.

The five nodes in one process (EventsExecutor) as on a machine (``lockstep:=false``, trajectory
triggered by joint states), the driver running its SYNC cycle on a steady-clock timer at
``--rate`` and talking CANopen to the two simulated CiA 402 drives. By default (``--drives
process``) the drives run in their own process (``python -m hfd_control.cia402.sim_drives``,
free-running on their own clock) over the loopback-only UDP bus ``hfd_udp``; ``--drives
in-process`` puts them in the graph's process on python-can's ``virtual`` bus (the old set-up).
Prints, for ``--duration`` seconds of wall time (default 600 s = 10 minutes):

* cycles run and **missed cycles**: periods of the span from the first to the last cycle in
  which no cycle ran (``span x rate + 1 - cycles``; rclpy's timer does not drift, it skips),
  and **late cycles** (an interval between two cycle starts above 1.5 periods);
* **cycle-time jitter**: interval between two cycle starts minus the period, p50 / p99 /
  max of its absolute value [µs], and the interval's p50 / p99 / max [ms];
* **command latency**: wall time from the driver publishing ``/hfd/joint_states`` of sample k
  to it receiving ``/hfd/force_cmd`` stamped k (the three hops controller -> saturation ->
  driver plus the allocator's), p50 / p99 / max [µs]; **late commands**: cycles that found the
  command of the previous sample not yet arrived (they apply an older one);
* the driver's own cycle diagnostics (execution time, overruns) and the drives' clock overruns;
* faults latched by the safety supervisor (watchdog, following error, ...); what real-time
  settings were granted (``rt``).

``--drill``: the fault drill instead of a soak. The graph (with the recorder) runs in a child
process; mid-move (``--kill-at`` s after enable) it is SIGKILLed; the drives' process reports
when each drive went to torque 0 on its own (master heartbeat lost, 0x1016 / 0x6007), the
table's velocity then and after ``DRILL_COAST_S``, and the bag written up to the kill is
recovered (``hfd_control.bag.recover``).

Figures, not assertions; the suite does not run this file (``make bench`` does).
Run: ``.venv/bin/python test/bench/bench_soak_cia402.py --duration 60 --allocator optimal
[--rate 1000|2000] [--record DIR] [--json] [--drives process|in-process] [--drill]``.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from array import array

import numpy as np

#: Private domain (outside the test suites' 20..99 and bench_ros_rtf's 100/101).
DOMAIN = 98
ALLOCATORS = ('none', 'smb', 'pb', 'optimal')
RATES = (1000.0, 2000.0)
#: fault drill: seconds after the kill the drives keep running before they report (coasting)
DRILL_COAST_S = 2.0
DRILL_PORT = 47300
#: the chain's max_stamp_lead_s [s] in the soak (the nodes' default is 0.01)
MAX_STAMP_LEAD_S = 0.1
#: SCHED_FIFO priority tried by default (the drives process gets one more)
DEFAULT_PRIORITY = 50


def percentiles(x, scale=1.0):
    if len(x) == 0:
        return 'n/a'
    a = np.asarray(x) * scale
    return (f'p50 {np.percentile(a, 50):.1f}, p99 {np.percentile(a, 99):.1f}, '
            f'max {np.max(a):.1f}')


def soak(duration_s: float, allocator: str = 'none', rate_hz: float = 1000.0,
         drives: str = 'process', record: str = '', channel: str = '', rt=None,
         announce=None, handoff: str = 'intra', cycle_mode: str = 'chain',
         trace: str = '', sync_phase=None, domain_id: int = DOMAIN) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.task import Future

    from hfd_control.cia402.realtime import RealtimeRequest, apply_realtime
    from hfd_control.core.scenario import load_scenario
    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes import messages as m
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.cia402.driver_run import DriverRun
    from hfd_control.nodes.cia402_driver import Cia402DriverNode
    from hfd_control.nodes.controller import ControllerNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.graph import config_file, scenario_parameters
    from hfd_sim.graph_common import recorder_node
    from hfd_sim.run import preset_scenario

    # the simulated drives play the scenario's disturbance for the whole soak
    run_s = float(duration_s) + 30.0
    sc = load_scenario(preset_scenario(rate_hz), allocator=allocator, duration_s=run_s)
    # the chain saturates to what the drives carry (config/cia402.yaml: 444 N, 400 N)
    from hfd_control.cia402.units import limit_to_drives
    sc, limits_text = limit_to_drives(sc)
    print(f'soak: {limits_text}', file=sys.stderr)
    loop = build_loop(sc).build()
    n = sc.n_steps
    dt_ns = m.dt_to_ns(sc.dt)

    class SoakRun(DriverRun):
        """The driver's run with time stamps taken in its cycle (on the cycle thread)."""

        def cycle(self):
            d = self.port
            d.t_cycle.append(time.perf_counter())
            if self.record.running and self.command_late():
                d.late += 1
            super().cycle()

        # cycle 'chain': read -> update (the cycle's start) ... write (the command is late
        # when the chain did not answer the sample just read before the write)
        def cycle_update(self, periods=1):
            self.port.t_cycle.append(time.perf_counter())
            super().cycle_update(periods)

        def cycle_write(self):
            if self.record.running and self.command_late():
                self.port.late += 1
            super().cycle_write()
            self.port.t_write.extend((time.monotonic(), float(self.driver.k)))

    class SoakDriver(Cia402DriverNode):
        """The driver node with time stamps taken in its own callbacks."""

        RUN = SoakRun

        def __init__(self, **kw):
            self.t_cycle = array('d')
            self.t_pub = np.full(n + 1, np.nan)
            self.latency = array('d')
            self.late = 0
            self.t_write = array('d')       # (CLOCK_MONOTONIC after the SYNC went out, k)
            super().__init__(**kw)

        def publish_sample(self, fb):
            super().publish_sample(fb)
            k = self.owner.k
            if 0 <= k <= n:
                self.t_pub[k] = time.perf_counter()

        def _on_force_cmd(self, data):
            t = time.perf_counter()
            reason, t_ns, _ = m.FORCE.decode(data)
            k = t_ns // dt_ns if reason is None else -1
            if 0 <= k <= n and not np.isnan(self.t_pub[k]):
                self.latency.append(t - self.t_pub[k])
            super()._on_force_cmd(data)

    from hfd_control.cia402.sim_drives import SimDrivesProcess
    from hfd_control.cia402.udp_bus import free_segment
    drives_proc = virtual_drives = None
    if drives == 'process':
        if channel:
            port = int(channel)         # drives started by the caller (the drill)
        else:
            port = free_segment()
            extra = ('--priority', str(min(rt.priority + 1, 99))) if rt and rt.priority else ()
            if trace:
                extra += ('--trace', trace + '_drives.npy')
            drives_proc = SimDrivesProcess(port, rate_hz, run_s, extra)
        bus = [Parameter('interface', value='hfd_udp'), Parameter('channel', value=str(port))]
    else:                               # in-process drives beside the driver (it starts none)
        from hfd_control.cia402.virtual_drives import VIRTUAL, start_virtual_drives
        virtual = f'soak_{os.getpid()}'
        virtual_drives = start_virtual_drives(loop, virtual)
        bus = [Parameter('interface', value=VIRTUAL), Parameter('channel', value=virtual)]

    if sync_phase is not None:          # a copy of the units file with cycle.sync_phase set
        import yaml
        from hfd_control.cia402.units import default_config_path, load_config
        with open(default_config_path(), encoding='utf-8') as f:
            units = yaml.safe_load(f)
        units.setdefault('cycle', {})['sync_phase'] = float(sync_phase)
        units_path = os.path.join(tempfile.mkdtemp(prefix='hfd_soak_'), 'cia402.yaml')
        with open(units_path, 'w', encoding='utf-8') as f:
            yaml.safe_dump(units, f)
        load_config(units_path)             # refused here if the value is not allowed
        bus.append(Parameter('units_file', value=units_path))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id,
               args=['--ros-args', '--params-file', config_file()])
    common = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]
    common.append(Parameter('lockstep', value=False))
    # a stall of the graph's process (seen: 13-34 ms on this shared machine) must not push a
    # sample beyond the chain's stamp gate: the driver caps the stamp advance at it, and a
    # capped stamp lags the drives' clock for good (a false following error: 265 um at
    # 0.4 s with the default 10 ms); the controller steps through the gap (docs/real_drives.md)
    common.append(Parameter('max_stamp_lead_s', value=MAX_STAMP_LEAD_S))
    executor = EventsExecutor(context=ctx)
    from hfd_sim.inprocess import make_bus
    bus_ip = make_bus(handoff)          # intra-process hand-off between the co-located nodes
    chain_cpu, chain_wall = array('d'), array('d')
    if bus_ip is not None:
        bus_ip.use_executor(executor)
        run_inline = bus_ip.run_inline

        def timed_run_inline():
            # the chain's share of the cycle: CPU of the cycle thread and wall per sample
            c0, w0 = time.thread_time(), time.perf_counter()
            n_cb = run_inline()
            if n_cb:
                chain_wall.append(time.perf_counter() - w0)
                chain_cpu.append(time.thread_time() - c0)
            return n_cb
        bus_ip.run_inline = timed_run_inline
    kw = {'loop': loop, 'context': ctx, 'intra_process': bus_ip}
    nodes = []
    recorder = None
    drives_summary = {}
    try:
        nodes.append(TrajectoryNode(parameter_overrides=common + [
            Parameter('trigger', value='joint_states')], **kw))
        from hfd_control.cia402.units import default_config_path
        for cls in (ControllerNode, AllocatorNode):
            nodes.append(cls(parameter_overrides=common, **kw))
        # the chain saturates to what the drives carry (their units file)
        nodes.append(SaturationNode(parameter_overrides=common + [
            Parameter('units_file', value=default_config_path())], **kw))
        driver = SoakDriver(**kw, parameter_overrides=common + bus + [
            Parameter('wait_for_graph', value='own'), Parameter('settle_s', value=0.5),
            Parameter('cycle', value=cycle_mode if bus_ip is not None else 'thread'),
            Parameter('extra_subscribers', value=1 if record else 0)])
        nodes.append(driver)
        if record:
            recorder = recorder_node(sc, record, ctx, intra_process=bus_ip)
            nodes.append(recorder)
        for node in nodes:
            executor.add_node(node)
        grant = apply_realtime(rt or RealtimeRequest())
        print(f'soak: real time granted: {grant.summary()}', file=sys.stderr)
        done = Future()
        t_wall = time.monotonic()
        stop_at = None
        # the EventsExecutor does not return from a timed spin while events flow: end on a
        # future, completed by a timer of the driver's node
        timer = driver.create_timer(0.2, lambda: None)

        def tick():
            nonlocal stop_at
            if stop_at is None and driver.owner.running:
                stop_at = time.monotonic() + duration_s
                print(f'soak: drives enabled after {time.monotonic() - t_wall:.1f} s; running '
                      f'{duration_s:g} s', file=sys.stderr, flush=True)
                if announce:
                    announce()
            if (stop_at is not None and time.monotonic() >= stop_at) \
                    or driver.owner.finished.done() \
                    or time.monotonic() - t_wall > duration_s + 120.0:
                if not done.done():
                    done.set_result(True)
        timer.callback = tick
        try:
            while not done.done():
                executor.spin_until_future_complete(done, timeout_sec=1.0)
        except KeyboardInterrupt:
            print('soak: interrupted, partial figures', file=sys.stderr)
        cycle = driver.hardware.cycle
        diag = cycle.stats.as_dict() if cycle is not None else {}
        driver.hardware.stop_cycle()        # no append while the arrays are read
        t_cycle = np.asarray(driver.t_cycle)
        sup = driver.supervisor
        faults = [f'{f.name}: {r}' for f, r in sup.faults.items()]
        latency = np.asarray(driver.latency)
        late = driver.late
        error = driver.owner.error
        phase = driver.config.cycle.sync_phase
        if trace:
            np.save(trace + '_master.npy', np.asarray(driver.t_write).reshape(-1, 2))
    finally:
        if recorder is not None:
            recorder.finish(executor, 0, timeout_s=10.0)
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        if drives_proc is not None:
            drives_summary = drives_proc.stop()
        if virtual_drives is not None:
            virtual_drives.stop()
    period = 1.0 / rate_hz
    iv = np.diff(t_cycle)
    span = t_cycle[-1] - t_cycle[0] if len(t_cycle) > 1 else 0.0
    expected = int(round(span * rate_hz)) + 1
    return {'rate_hz': rate_hz, 'allocator': allocator, 'duration_s': span,
            'cycles': len(t_cycle), 'expected_cycles': expected,
            'missed_cycles': max(expected - len(t_cycle), 0),
            'late_cycles': int(np.sum(iv > 1.5 * period)),
            'intervals': iv, 'jitter': np.abs(iv - period),
            'latency': latency, 'late_commands': late, 'faults': faults, 'error': error,
            'drives': drives, 'rt': grant.as_dict(), 'record': record or None,
            'handoff': handoff, 'cycle': cycle_mode if bus_ip is not None else 'thread',
            'driver_cycle': diag, 'sync_phase': phase, 'chain_cpu': np.asarray(chain_cpu),
            'chain_wall': np.asarray(chain_wall),
            'drives_process': {k: drives_summary.get(k) for k in ('ticks', 'overruns',
                                                                  'syncs', 'rt')}
            if drives_summary else None}


def _p(x, q, scale=1e6):
    return float(np.percentile(x, q) * scale) if len(x) else None


def as_json(r: dict) -> dict:
    keys = ('rate_hz', 'allocator', 'duration_s', 'cycles', 'expected_cycles', 'missed_cycles',
            'late_cycles', 'late_commands', 'faults', 'error', 'drives', 'rt', 'record', 'handoff',
            'cycle', 'sync_phase', 'driver_cycle', 'drives_process')
    out = {k: r[k] for k in keys}
    out.update(latency_p50_us=_p(r['latency'], 50), latency_p99_us=_p(r['latency'], 99),
               latency_max_us=_p(r['latency'], 100), jitter_p50_us=_p(r['jitter'], 50),
               jitter_p99_us=_p(r['jitter'], 99), jitter_max_us=_p(r['jitter'], 100),
               chain_cpu_mean_us=float(np.mean(r['chain_cpu']) * 1e6) if len(r['chain_cpu'])
               else None, chain_cpu_p99_us=_p(r['chain_cpu'], 99),
               chain_wall_mean_us=float(np.mean(r['chain_wall']) * 1e6) if len(r['chain_wall'])
               else None, chain_wall_p99_us=_p(r['chain_wall'], 99),
               late_commands_pct=100.0 * r['late_commands'] / max(r['cycles'], 1),
               missed_cycles_pct=100.0 * r['missed_cycles'] / max(r['expected_cycles'], 1))
    return out


def report(r: dict) -> str:
    lines = [
        f'soak: graph through cia402_driver, drives {r["drives"]}, free-running at '
        f'{r["rate_hz"]:g} Hz, allocator {r["allocator"]}, handoff {r["handoff"]}, '
        f'cycle {r["cycle"]}, '
        f'{r["duration_s"]:.1f} s'
        + (f', recording to {r["record"]}' if r['record'] else ', not recording'),
        f'  cycles {r["cycles"]} of {r["expected_cycles"]} periods: missed cycles '
        f'{r["missed_cycles"]} ({100 * r["missed_cycles"] / max(r["expected_cycles"], 1):.2f} %), '
        f'late cycles (interval > 1.5 periods) {r["late_cycles"]}',
        f'  cycle interval [ms]: {percentiles(r["intervals"], 1e3)}',
        f'  jitter |interval - period| [us]: {percentiles(r["jitter"], 1e6)}',
        f'  command latency joint_states k -> force_cmd k [us]: '
        f'{percentiles(r["latency"], 1e6)} ({len(r["latency"])} commands)',
        f'  late commands (cycle found the previous sample\'s command missing): '
        f'{r["late_commands"]} of {r["cycles"]} '
        f'({100 * r["late_commands"] / max(r["cycles"], 1):.2f} %)',
        f'  driver cycle diagnostics: {r["driver_cycle"] or "n/a"}',
        f'  the chain on the cycle thread (IntraProcessBus.run_inline) [us]: CPU '
        f'{percentiles(r["chain_cpu"], 1e6)}; wall {percentiles(r["chain_wall"], 1e6)}',
        f'  drives process: {r["drives_process"] or "n/a"}',
        f'  real time granted: {r["rt"]}',
        f'  faults latched: {r["faults"] or "none"}' + (f'; error: {r["error"]}'
                                                        if r['error'] else ''),
    ]
    return '\n'.join(lines)


def drill(args) -> dict:
    """The fault drill (module docstring): SIGKILL the graph's process mid-move."""
    from hfd_control.bag.recover import recover
    from hfd_control.cia402.sim_drives import SimDrivesProcess
    from hfd_control.cia402.udp_bus import free_segment
    port = free_segment(DRILL_PORT)
    run_s = args.kill_at + 60.0
    extra = ('--priority', str(min(args.priority + 1, 99))) if args.priority else ()
    drives = SimDrivesProcess(port, args.rate, run_s, extra)
    record = args.record or tempfile.mkdtemp(prefix='hfd_drill_') + '/bag'
    child = subprocess.Popen(
        [sys.executable, os.path.abspath(__file__), '--duration', f'{args.kill_at + 30:g}',
         '--allocator', args.allocator, '--rate', f'{args.rate:g}', '--record', record,
         '--channel', str(port), '--announce', '--priority', str(args.priority),
         '--gc', args.gc, '--handoff', args.handoff, '--cycle', args.cycle,
         '--domain-id', str(args.domain_id)]
        + ([] if args.lock_memory else ['--no-lock-memory']),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t_enable = None
    lines = []
    try:
        for line in child.stdout:
            lines.append(line)
            if line.startswith('soak: enabled at'):
                t_enable = time.monotonic()
                break
        if t_enable is None:
            raise RuntimeError('the graph never enabled the drives:\n' + ''.join(lines[-30:]))
        time.sleep(max(0.0, t_enable + args.kill_at - time.monotonic()))
        t_kill = time.monotonic()
        child.send_signal(signal.SIGKILL)
        child.wait()
        time.sleep(DRILL_COAST_S)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        summary = drives.stop()
    events = summary.get('events', [])
    per_drive = {}
    for ev in events:
        per_drive.setdefault(ev['drive'], {
            'kill_to_torque0_ms': (ev['t_monotonic'] - t_kill) * 1e3, 'what': ev['what'],
            'velocity_at_stop_mm_s': ev['velocity_m_s'] * 1e3})
    rep = recover(record)
    from hfd_control.cia402.units import load_config
    bus = load_config().bus
    child_out = ''.join(lines) + (child.stdout.read() if child.stdout else '')
    faults = [ln.strip() for ln in child_out.splitlines() if 'FAULT latched' in ln]
    return {'drill': 'SIGKILL of the graph process (driver + 4 nodes + recorder) mid-move',
            'faults_before_kill': faults,
            'rate_hz': args.rate, 'allocator': args.allocator, 'kill_at_s': args.kill_at,
            'heartbeat_ms': bus.master_heartbeat_ms,
            'consumer_heartbeat_ms': bus.consumer_heartbeat_ms,
            'bound_ms': 3 * bus.master_heartbeat_ms, 'drives': per_drive,
            'drive_states': summary.get('drives'),
            'table_velocity_after_coast_mm_s': [
                v * 1e3 for v in summary.get('velocity_m_s', [])],
            'coast_s': DRILL_COAST_S, 'syncs': summary.get('syncs'),
            'bag': {'path': str(rep.mcap_path), 'already_complete': rep.complete,
                    'messages_recovered': rep.messages, 'bytes_dropped': rep.bytes_dropped,
                    'counts': rep.counts}}


def main(argv=None) -> int:
    from hfd_control.cia402.realtime import GcMode, RealtimeRequest
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=600.0, metavar='S',
                    help='wall time of the soak after the drives are enabled [s] (default 600)')
    ap.add_argument('--allocator', choices=ALLOCATORS, default='optimal',
                    help='allocator (default optimal; pb and optimal run with the raw force '
                    'limit of the scenario presets)')
    ap.add_argument('--rate', type=float, choices=RATES, default=1000.0,
                    help='cycle rate [Hz] (default 1000; PID presets exist for 1000 and 2000)')
    ap.add_argument('--record', default='', metavar='DIR', help='record an MCAP bag to DIR')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--drives', choices=('process', 'in-process'), default='process',
                    help='simulated drives in their own process (default) or in this one')
    ap.add_argument('--channel', default='', help=argparse.SUPPRESS)   # drill: drives running
    ap.add_argument('--announce', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--priority', type=int, default=DEFAULT_PRIORITY,
                    help=f'SCHED_FIFO priority for this process, all threads (default '
                    f'{DEFAULT_PRIORITY}; 0: off; tried, a refusal is reported and the run goes '
                    f'on); the drives process gets one more')
    ap.add_argument('--cpus', default='', help='CPU affinity, e.g. 0 (default: any)')
    ap.add_argument('--lock-memory', action=argparse.BooleanOptionalAction, default=True,
                    help='mlockall (default on; --no-lock-memory: off; tried, never required)')
    ap.add_argument('--no-rt', action='store_true',
                    help='no real-time settings: --priority 0 --no-lock-memory --gc auto')
    ap.add_argument('--cycle', choices=('chain', 'thread'), default='chain',
                    help='driver cycle: chain (default; read -> update of the co-located chain '
                    '-> write on the cycle thread, docs/real_drives.md) or thread (the chain on '
                    'the executor, the cycle waits for the TPDOs)')
    ap.add_argument('--gc', choices=[g.value for g in GcMode], default='freeze',
                    help='garbage collector: freeze after start-up (default), manual, auto')
    ap.add_argument('--handoff', choices=('intra', 'dds'), default='intra',
                    help='co-located nodes hand samples over in-process (default; '
                    'docs/realtime_chain.md) or over DDS')
    ap.add_argument('--domain-id', type=int, default=DOMAIN,
                    help=f'ROS domain of the graph (default {DOMAIN}; another soak running at '
                    'the same time needs its own)')
    ap.add_argument('--sync-phase', type=float, default=None, metavar='F',
                    help='cycle chain: RPDOs + SYNC at F periods after the deadline (a copy of '
                    'the units file with cycle.sync_phase = F; default: the file\'s)')
    ap.add_argument('--trace', default='', metavar='PREFIX',
                    help='write PREFIX_master.npy (per write: CLOCK_MONOTONIC after the SYNC, '
                    'the sample k it answers) and PREFIX_drives.npy (per SYNC: time, samples '
                    'the drives integrated)')
    ap.add_argument('--drill', action='store_true',
                    help='fault drill: SIGKILL the graph mid-move, time the drives\' stop')
    ap.add_argument('--kill-at', type=float, default=2.5, metavar='S',
                    help='drill: seconds after enable (mid-move: cruise 0.62..5.0 s)')
    args = ap.parse_args(argv)
    if not args.duration > 0:
        ap.error(f'--duration must be > 0 s, got {args.duration}')
    if args.no_rt:
        args.priority, args.lock_memory, args.gc = 0, False, 'auto'
    try:
        cpus = frozenset(int(c) for c in args.cpus.split(',') if c.strip())
        rt = RealtimeRequest(args.priority, cpus, args.lock_memory, GcMode(args.gc))
    except ValueError as exc:
        ap.error(str(exc))
    if args.drill:
        out = drill(args)
        print(json.dumps(out, indent=None if args.json else 2))
        return 0

    def announce():
        print('soak: enabled at', time.monotonic(), flush=True)
    r = soak(args.duration, args.allocator, args.rate, args.drives, args.record, args.channel,
             rt, announce if args.announce else None, args.handoff, args.cycle, args.trace,
             args.sync_phase, args.domain_id)
    print(json.dumps(as_json(r)) if args.json else report(r))
    return 0


if __name__ == '__main__':
    sys.exit(main())
