"""The simulated CiA 402 drive pair in its own process, on its own real-time clock (no ROS).

``python -m hfd_control.cia402.sim_drives --channel 47000`` starts the screw drive and the
linear motor of :mod:`hfd_control.cia402.sim_drive` (``DriveClock.FREE``) on a bus that
crosses processes (default ``hfd_udp``: UDP on 127.0.0.1, :mod:`hfd_control.cia402.udp_bus`;
``socketcan`` with a ``vcan`` channel where the kernel has it) and runs them as drives run:
every ``1/rate`` s of CLOCK_MONOTONIC the plant moves one sample with the torque last set,
whether or not the master sent a SYNC. The master-loss watchdog (0x1016 / 0x6007) is checked on
every tick.

One thread: the loop waits on the bus socket until the next tick's deadline, hands each frame to
the CANopen stack (SDO server, NMT, RPDO, SYNC -> TPDO), and ticks when the deadline is due (a
tick more than one period late is counted as an overrun; the clock then skips, it does not
catch up). stdout: one ``sim_drives: ready ...`` line once the bus is open, one line per
drive event (``sim_drives: event ...``), and at exit (SIGINT, SIGTERM, ``--duration``) one
JSON object: ticks, overruns, samples integrated, SYNCs seen, the events with their
CLOCK_MONOTONIC time, the final plant state.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from array import array
from pathlib import Path
from typing import List, Optional

from .errors import Cia402Error
from .realtime import GcMode, RealtimeRequest, apply_realtime
from .sim_drive import DriveClock, SimulatedDrivePair
from .udp_bus import INTERFACE
from .units import load_config

#: Scenario presets with PID gains designed for the driver's rates (config/scenarios/).
RATE_PRESETS = {1000.0: 'cia402_1khz.yaml', 2000.0: 'cia402_2khz.yaml'}


class DriveProcess:
    """The loop of the drives' process (see the module docstring)."""

    def __init__(self, pair: SimulatedDrivePair, rate_hz: float, out=sys.stdout):
        self.pair = pair
        self.period_s = 1.0 / float(rate_hz)
        self.out = out
        self.overruns = 0
        self.stop = False
        self._events_seen = 0

    def run(self, duration_s: float = 0.0) -> None:
        pair, bus = self.pair, self.pair.network.bus
        recv, dispatch, tick = bus.recv, pair.dispatch, pair.tick
        period = self.period_s
        now = time.monotonic()
        end = now + duration_s if duration_s > 0 else float('inf')
        deadline = now + period
        while not self.stop and now < end:
            wait = deadline - now
            if wait > 0:
                msg = recv(wait)
                if msg is not None:
                    dispatch(msg)
                now = time.monotonic()
                continue
            tick(now)
            if len(pair.events) != self._events_seen:
                self._report_events()
            deadline += period
            if now - deadline > period:
                self.overruns += 1
                deadline = now + period
            now = time.monotonic()

    def _report_events(self) -> None:
        for ev in self.pair.events[self._events_seen:]:
            print(f'sim_drives: event t={ev.t_monotonic:.6f} {ev.drive}: {ev.what} '
                  f'(velocity {ev.velocity_m_s * 1e3:.3f} mm/s)', file=self.out, flush=True)
        self._events_seen = len(self.pair.events)

    def summary(self) -> dict:
        pair = self.pair
        z = pair.plant.output()
        return {
            'ticks': pair.ticks, 'overruns': self.overruns, 'samples': pair.n,
            'syncs': pair.sync_count, 'rate_hz': 1.0 / self.period_s,
            'events': [ev._asdict() for ev in pair.events],
            'drives': {d.axis.name: {'state': d.machine.state.value,
                                     'torque_per_mille': d.torque_per_mille,
                                     'error_code': f'0x{d.error_code:04X}'}
                       for d in pair.drives},
            'z_m': [z[0], z[1]], 'velocity_m_s': [z[2], z[3]],
            't_monotonic': time.monotonic()}


class SimDrivesProcess:
    """``python -m hfd_control.cia402.sim_drives`` as a child process (for runners, benches and
    tests): started and waited for (``ready``) in the constructor; :meth:`stop` sends SIGTERM
    and returns the JSON summary it prints. ``run_s`` [s] the disturbance record's length."""

    def __init__(self, port: int, rate_hz: float = 1000.0, run_s: float = 0.0, extra=(),
                 start_timeout_s: float = 60.0):
        import subprocess
        import tempfile
        self.log = tempfile.TemporaryFile(mode='w+')
        cmd = [sys.executable, '-m', 'hfd_control.cia402.sim_drives', '--channel', str(port),
               '--rate', f'{rate_hz:g}']
        if run_s:
            cmd += ['--run-duration', f'{run_s:g}']
        self.proc = subprocess.Popen(cmd + list(extra), stdout=self.log,
                                     stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + start_timeout_s
        while 'sim_drives: ready' not in self.output():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.proc.kill()
                self.proc.wait()
                raise Cia402Error(f'sim_drives did not start within {start_timeout_s} s: '
                                  f'{self.output()[-2000:]}')
            time.sleep(0.05)

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()

    def stop(self, timeout_s: float = 10.0) -> dict:
        """SIGTERM, wait, the summary (``{'error': output}`` if it printed none)."""
        import subprocess
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for line in reversed(self.output().splitlines()):
            if line.startswith('{'):
                return json.loads(line)
        return {'error': self.output()[-2000:]}


def build_pair(args) -> SimulatedDrivePair:
    from hfd_control.core.factory import build_loop
    from hfd_control.core.scenario import load_scenario
    config = load_config(args.units_file)
    overrides = {}
    if args.run_duration:
        overrides['duration_s'] = float(args.run_duration)
    path = args.scenario
    if path is None:
        default = load_scenario()
        if float(args.rate) == default.rate_hz:
            path = default.source
        elif float(args.rate) in RATE_PRESETS:
            path = str(Path(str(default.source)).parent / RATE_PRESETS[float(args.rate)])
        else:
            raise ValueError(f'no scenario preset for --rate {args.rate:g} Hz (presets: '
                             f'{sorted(RATE_PRESETS) + [default.rate_hz]}); give --scenario')
    sc = load_scenario(path, **overrides)
    if sc.rate_hz != float(args.rate):
        raise ValueError(f'--rate {args.rate:g} Hz differs from the scenario\'s rate_hz '
                         f'{sc.rate_hz:g} Hz ({path})')
    loop = build_loop(sc)
    disturbance = None if args.no_disturbance else loop.disturbance
    pair = SimulatedDrivePair(config, loop.plant, disturbance, interface=args.interface,
                              channel=args.channel, clock=DriveClock.FREE)
    pair.record = False
    return pair


def parse_cpus(text: str) -> frozenset:
    try:
        return frozenset(int(c) for c in text.split(',') if c.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f'--cpus must be comma-separated CPU numbers, '
                                         f'got {text!r}') from None


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m hfd_control.cia402.sim_drives', description=__doc__.split('\n')[0],
        epilog='example: python -m hfd_control.cia402.sim_drives --channel 47000 --rate 1000')
    ap.add_argument('--interface', default=INTERFACE,
                    help=f'python-can interface (default {INTERFACE}: UDP on 127.0.0.1; '
                    'socketcan with a vcan channel where the kernel has vcan)')
    ap.add_argument('--channel', default='47000',
                    help='hfd_udp: first UDP port of the segment (default 47000); socketcan: '
                    'vcan0, ...')
    ap.add_argument('--rate', type=float, default=1000.0,
                    help="the drives' clock [Hz] (default 1000; the plant is sampled at it)")
    ap.add_argument('--scenario', help='scenario YAML for the plant and the disturbance '
                    '(default the package default)')
    ap.add_argument('--run-duration', type=float, default=0.0, metavar='S',
                    help='length of the disturbance record [s] (default: the scenario\'s); '
                    'after it the plant holds its state')
    ap.add_argument('--no-disturbance', action='store_true', help='no cutting force')
    ap.add_argument('--units-file', help='drive units YAML (default config/cia402.yaml)')
    ap.add_argument('--duration', type=float, default=0.0, metavar='S',
                    help='exit after S s (default 0: run until SIGINT/SIGTERM)')
    ap.add_argument('--priority', type=int, default=0,
                    help='SCHED_FIFO priority 1..99 (default 0: off); reported, never required')
    ap.add_argument('--cpus', type=parse_cpus, default=frozenset(),
                    help='CPU affinity, e.g. 1 (default: any)')
    ap.add_argument('--lock-memory', action='store_true', help='mlockall (reported)')
    ap.add_argument('--trace', metavar='FILE', help='write the SYNC trace at exit (.npy: one '
                    'row per SYNC after the run started: CLOCK_MONOTONIC [s], samples '
                    'integrated by then)')
    args = ap.parse_args(argv)
    if not args.rate > 0 or args.rate > 20000:
        ap.error(f'--rate must be in (0, 20000] Hz, got {args.rate}')
    if args.duration < 0 or args.run_duration < 0:
        ap.error('--duration and --run-duration must be >= 0 s')
    try:
        request = RealtimeRequest(args.priority, args.cpus, args.lock_memory, GcMode.FREEZE)
    except ValueError as exc:
        ap.error(str(exc))
    try:
        pair = build_pair(args)
        pair.start(notifier=False)
    except (Cia402Error, OSError, ValueError) as exc:
        print(f'sim_drives: cannot start: {exc}', file=sys.stderr)
        return 1
    if args.trace:
        pair.sync_trace = array('d')
    proc = DriveProcess(pair, args.rate)

    def on_signal(signum, frame):
        proc.stop = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    grant = apply_realtime(request)
    print(f'sim_drives: ready on {pair.network.bus.channel_info}, {args.rate:g} Hz, '
          f'node ids {[d.node.id for d in pair.drives]}; real time: {grant.summary()}',
          flush=True)
    try:
        proc.run(args.duration)
    finally:
        summary = proc.summary()
        summary['rt'] = grant.as_dict()
        pair.stop()
        if args.trace:
            import numpy as np
            np.save(args.trace, np.asarray(pair.sync_trace).reshape(-1, 2))
        print(json.dumps(summary), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
