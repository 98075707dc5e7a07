"""Run the lock-step node graph without launch files: in one process or one process per node.

* :func:`run_inprocess` — the five nodes in ONE process on an ``EventsExecutor``
  (~25 µs per hop). The runner builds one core ``Loop`` and each node takes its block from it;
  thin recording wrappers around the blocks log the signals for the metrics (no extra topics).
* :func:`run_processes` — ``python -m <node> --ros-args --params-file config/hfd.yaml
  --params-file <overrides>`` per node, a probe node in this process recording
  ``/hfd/reference``, ``/hfd/joint_states``, ``/hfd/force_cmd`` (and ``/hfd/proxy`` for PB),
  stopped with SIGINT, a bounded wait, then SIGKILL.

Both return the offline run's JSON keys (:func:`hfd_control.core.simulation.run_offline`) plus
``rtf`` (simulated seconds per wall second) and ``backend``.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from hfd_control.core.errors import HfdError
from hfd_control.core.nominal_ch2 import controller_choice
from hfd_control.core.simulation import counters_from_values
from hfd_control.nodes.base import spin_for
from hfd_sim.signals import Interrupted, check_stop, deferred, wake_on_stop


NODE_MODULES = {
    'trajectory': 'hfd_control.nodes.trajectory',
    'controller': 'hfd_control.nodes.controller',
    'allocator': 'hfd_control.nodes.allocator',
    'saturation': 'hfd_control.nodes.saturation',
    'plant_sim': 'hfd_sim.plant_node',
}
STOP_WAIT_S = 8.0
GRACE_S = 10.0   # after a node died: plant_sim's step timeout plus this, then give up


class SimulationError(HfdError, RuntimeError):
    """The node graph stopped before the end of the scenario (the message says why)."""


def config_file() -> str:
    """``config/hfd.yaml``: the repository's, else the installed share/hfd_control one."""
    repo = Path(__file__).resolve().parents[1] / 'config' / 'hfd.yaml'
    if repo.is_file():
        return str(repo)
    from ament_index_python.packages import get_package_share_directory
    return str(Path(get_package_share_directory('hfd_control')) / 'config' / 'hfd.yaml')


def ros_env(domain_id: Optional[int] = None) -> Dict[str, str]:
    """Environment for the graph: localhost discovery (SPEC §4), optional domain id."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)    # deprecated in Jazzy; it overrides the range
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def scenario_parameters(sc) -> Dict[str, Any]:
    """The common node parameters that select scenario ``sc`` (see ``params.COMMON``)."""
    limit = sc.saturation.force_limit
    return {'scenario_file': str(sc.source) if Path(str(sc.source)).is_file() else '',
            'allocator': sc.allocator,
            'force_limit_N': 0.0 if limit is None else float(limit),
            'duration_s': 0.0 if sc.duration_s is None else float(sc.duration_s),
            'controller': controller_choice(sc)}


# ---------------------------------------------------------------------------------------------
# in-process
class _Signals:
    """Per-sample arrays filled by the recording wrappers (SampleLog layout)."""

    def __init__(self, n: int) -> None:
        self.y_d = np.zeros(n)
        self.z = np.zeros((n, 4))
        self.u0 = np.zeros((n, 2))
        self.u = np.zeros((n, 2))
        self.v = np.zeros((n, 2))
        self.proxy = np.zeros((n, 2))
        self.k_plant = 0
        self.k_ctrl = 0
        self.k_sat = 0
        self.k_alloc = 0


class _RecTrajectory:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig):
        self._b, self._s = block, sig

    def sample(self, k):
        out = self._b.sample(k)
        if k < len(self._s.y_d):
            self._s.y_d[k] = out[0]
        return out


class _RecController:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig):
        self._b, self._s = block, sig

    def _record(self, out):
        s = self._s
        s.u0[s.k_ctrl] = out
        s.k_ctrl += 1
        return out

    def step(self, y_d, v_d, a_d, z2):
        return self._record(self._b.step(y_d, v_d, a_d, z2))

    @property
    def full_state(self):
        return getattr(self._b, 'full_state', False)

    @property
    def null_motion(self):
        return getattr(self._b, 'null_motion', None)

    def applied(self, u1, u2):
        self._b.applied(u1, u2)

    def step_z(self, y_d, v_d, a_d, z):
        return self._record(self._b.step_z(y_d, v_d, a_d, z))


class _RecSaturation:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig):
        self._b, self._s = block, sig

    def step(self, u0_1, u0_2, v):
        u1, u2, va = out = self._b.step(u0_1, u0_2, v)
        s = self._s
        k = s.k_sat
        s.v[k] = (v, va)
        s.k_sat = k + 1
        return out

    def __getattr__(self, name):
        return getattr(self._b, name)


class _RecAllocator:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig):
        self._b, self._s = block, sig

    def output(self, z=None):
        return self._b.output(z)

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None):
        self._b.update(u0_1, u0_2, u1, u2, v_applied, z)
        s = self._s
        s.proxy[s.k_alloc] = self._b.proxy
        s.k_alloc += 1

    def __getattr__(self, name):
        return getattr(self._b, name)


class _RecPlant:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig):
        self._b, self._s = block, sig

    def output(self):
        z = self._b.output()
        self._s.z[self._s.k_plant] = z
        return z

    def update(self, u1, u2, d):
        s = self._s
        s.u[s.k_plant] = (u1, u2)
        s.k_plant += 1
        self._b.update(u1, u2, d)


def _metrics(sc, loop, sig: _Signals, wall_s: float, backend: str,
             counters: Dict[str, Any], allocator: Dict[str, Any]) -> Dict[str, Any]:
    from hfd_control.core.simulation import SampleLog, result_metrics
    n = sc.n_steps
    log = SampleLog(t=np.arange(n) * sc.dt, y_d=sig.y_d, z=sig.z, u0=sig.u0, u=sig.u,
                    v=sig.v, proxy=sig.proxy, d=np.asarray(loop.disturbance[:n], dtype=float))
    out = result_metrics(sc, log, loop.plant)
    out['wall_s'] = wall_s
    if loop.design is not None:
        out['K_AL'] = loop.design.k_al
    out.update(counters)             # the saturation handler's (infeasible, raw limits)
    out.update(allocator)            # the optimal allocator's (model mismatches, harmonics)
    out['rtf'] = sc.duration / wall_s if wall_s > 0 else float('inf')
    out['backend'] = backend
    return out


def build_nodes(loop, context, overrides: Optional[Dict[str, Any]] = None,
                plant_kind: str = 'sim', auth_key_file: str = '') -> List[Any]:
    """The five nodes on one ``context``, each with its block of ``loop`` (plant_sim last).
    ``auth_key_file``: saturation signs /hfd/force_cmd, the plant verifies (nodes/auth.py).

    ``plant_kind='cia402'`` puts the CANopen driver node with simulated CiA 402 drives (python-can
    ``virtual`` bus, a channel unique to this run) in place of ``plant_sim``."""
    from rclpy.parameter import Parameter

    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.controller import ControllerNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.plant_node import PlantSimNode
    values = dict(scenario_parameters(loop.scenario))
    if auth_key_file:
        values['auth_key_file'] = auth_key_file      # declared by saturation and the plant
    params = [Parameter(k, value=v) for k, v in values.items()]
    extra = [Parameter(k, value=v) for k, v in (overrides or {}).items()]
    nodes = []
    for cls in (TrajectoryNode, ControllerNode, AllocatorNode, SaturationNode):
        nodes.append(cls(loop=loop, context=context, parameter_overrides=params))
    if plant_kind == 'cia402':
        from hfd_control.nodes.cia402_driver import Cia402DriverNode
        sim = [Parameter('simulate_drives', value=True), Parameter('interface', value='virtual'),
               Parameter('channel', value=f'hfd_graph_{os.getpid()}_{time.monotonic_ns()}')]
        nodes.append(Cia402DriverNode(loop=loop, context=context,
                                      parameter_overrides=params + sim + extra))
        return nodes
    nodes.append(PlantSimNode(loop=loop, context=context, parameter_overrides=params + extra))
    return nodes


def run_inprocess(sc, record: Optional[str] = None, domain_id: Optional[int] = None,
                  plant_overrides: Optional[Dict[str, Any]] = None,
                  plant_kind: str = 'sim', auth_key_file: str = '') -> Dict[str, Any]:
    """All five nodes in one process on an EventsExecutor; returns the metrics + ``rtf``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from hfd_control.core.simulation import build_loop

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    loop = build_loop(sc)
    sig = _Signals(sc.n_steps)
    loop.trajectory = _RecTrajectory(loop.trajectory, sig)
    loop.controller = _RecController(loop.controller, sig)
    loop.allocator = _RecAllocator(loop.allocator, sig)
    saturation = loop.saturation
    loop.saturation = _RecSaturation(saturation, sig)
    plant = loop.plant
    loop.plant = _RecPlant(plant, sig)
    ctx = Context()
    kwargs = {} if domain_id is None else {'domain_id': domain_id}
    rclpy.init(context=ctx, args=['--ros-args', '--params-file', config_file()], **kwargs)
    executor = EventsExecutor(context=ctx)
    nodes: List[Any] = []
    try:
        overrides = {'settle_s': 0.05}
        if record:
            overrides['extra_subscribers'] = 1
        overrides.update(plant_overrides or {})
        nodes = build_nodes(loop, ctx, overrides, plant_kind=plant_kind,
                            auth_key_file=auth_key_file)
        if record:
            nodes.append(_recorder(sc, record, ctx))
        for node in nodes:
            executor.add_node(node)
        plant_node = nodes[4]
        _spin_until_finished(executor, plant_node.finished)
        if plant_node.error:
            raise SimulationError(plant_node.error)
        if not plant_node.finished.done():
            raise SimulationError('the executor stopped before the end of the run')
        wall = plant_node.wall_s
        end = time.monotonic() + 2.0      # the allocator's last update may still be queued
        while sig.k_alloc < sc.n_steps and time.monotonic() < end:
            spin_for(executor, 0.01)
    finally:
        if isinstance(sys.exc_info()[1], Interrupted) and len(nodes) > 4:
            executor.remove_node(nodes[4])       # the plant stops stepping: the graph idles
        if record and len(nodes) > 5:
            nodes[5].finish(executor, sc.n_steps)
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    loop.plant, loop.saturation = plant, saturation
    from hfd_control.core.simulation import allocator_counters, saturation_counters
    return _metrics(sc, loop, sig, wall, 'ros', saturation_counters(saturation),
                    allocator_counters(loop.allocator))


def _spin_until_finished(executor, finished) -> None:
    """``spin_until_done(executor, finished)`` that a SIGINT/SIGTERM (hfd_sim.signals) ends:
    the spin waits on a future completed by ``finished`` or by the signal handler."""
    from rclpy.task import Future
    done = Future()

    def wake(*_):
        if not done.done():
            done.set_result(None)

    finished.add_done_callback(wake)
    with wake_on_stop(wake):
        while not finished.done() and executor.context.ok():
            check_stop()
            executor.spin_until_future_complete(done, timeout_sec=0.5)
            check_stop()


def _recorder(sc, record: str, ctx):
    from hfd_control.bag.recorder import RecorderNode
    from hfd_control.bag.run_data import run_data
    return RecorderNode(output=record, run_data=run_data(sc), context=ctx,
                        sequence_source='stamp')   # the EventsExecutor passes no message info


# ---------------------------------------------------------------------------------------------
# one process per node
class _Probe:
    """Subscribes to the signals the metrics need and stores them by sample index."""

    def __init__(self, sc, ctx):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        from hfd_control.nodes import messages as m
        self.m = m
        self.n = sc.n_steps
        self.dt_ns = m.dt_to_ns(sc.dt)
        self.sig = _Signals(self.n)
        self.seen_u = np.zeros(self.n, dtype=bool)
        self.got = {'ref': 0, 'z': 0, 'u': 0, 'proxy': 0}
        self.t_first: Optional[float] = None
        self.t_last: Optional[float] = None
        self.counters: Dict[str, Any] = counters_from_values({})
        self.allocator: Dict[str, Any] = {}
        self.diag_after_end = 0
        self.last_status: Dict[str, str] = {}
        self.node = Node('hfd_probe', context=ctx)
        sub = self.node.create_subscription
        sub(JointState, m.TOPIC_REFERENCE, self._on_ref, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_JOINT_STATES, self._on_z, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_FORCE_CMD, self._on_u, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_NOMINAL_FORCE, self._on_u0, m.SAMPLED_QOS, raw=True)
        self.want_proxy = sc.allocator == 'pb'
        # always subscribed: plant_sim waits for `extra_subscribers` on the proxy too
        sub(JointState, m.TOPIC_PROXY, self._on_proxy, m.SAMPLED_QOS, raw=True)
        sub(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diag, m.DIAGNOSTICS_QOS)

    def _take(self, codec, data):
        reason, t_ns, values = codec.decode(data)
        k = t_ns // self.dt_ns
        return (values, k) if reason is None and 0 <= k < self.n else (None, k)

    def _on_ref(self, data):
        values, k = self._take(self.m.REFERENCE, data)
        if values:
            self.sig.y_d[k] = values[0]
            self.got['ref'] += 1

    def _on_z(self, data):
        if self.t_first is None:
            self.t_first = time.perf_counter()
        values, k = self._take(self.m.JOINT_STATES, data)
        if values:
            self.sig.z[k] = values
            self.got['z'] += 1

    def _on_u0(self, data):
        values, k = self._take(self.m.FORCE, data)
        if values:
            self.sig.u0[k] = values

    def _on_u(self, data):
        values, k = self._take(self.m.FORCE, data)
        if values:
            self.sig.u[k] = values
            self.seen_u[k] = True
            self.got['u'] += 1
            if self.got['u'] == self.n:
                self.t_last = time.perf_counter()

    def _on_proxy(self, data):
        values, k = self._take(self.m.PROXY, data)
        if values:
            self.sig.proxy[k] = values
            self.got['proxy'] += 1

    def _on_diag(self, msg):
        from hfd_control.nodes.diagnostics import parse_counts
        for st in msg.status:
            self.last_status[st.name] = st.message + ' ' + ', '.join(
                f'{kv.key}={kv.value}' for kv in st.values if kv.key != 'state')
            if st.name == 'hfd/allocator' and self.t_last is not None:
                values, _ = parse_counts(st)      # malformed values are left out
                if 'u0_model_mismatches' in values:
                    raw = {kv.key: kv.value for kv in st.values}
                    try:
                        found = [float(x) for x in str(raw.get('harmonics_hz', '')).split()]
                    except ValueError:
                        found = []
                    self.allocator = {
                        'u0_model_mismatches': int(values['u0_model_mismatches']),
                        'harmonics_hz': found}
            if st.name == 'hfd/saturation':
                values, _ = parse_counts(st)      # malformed values are left out
                if self.t_last is not None:
                    raw = {kv.key: kv.value for kv in st.values}
                    try:
                        values['raw_clamp_max_N'] = float(raw['raw_clamp_max_N'])
                    except (KeyError, ValueError):
                        pass
                    self.counters = counters_from_values(values)
                    self.diag_after_end += 1

    def complete(self) -> bool:
        g = self.got
        return (g['u'] >= self.n and g['z'] >= self.n and g['ref'] >= self.n
                and (not self.want_proxy or g['proxy'] >= self.n))


def _stop(procs: Dict[str, subprocess.Popen], wait_s: float = STOP_WAIT_S) -> Dict[str, int]:
    """SIGINT every running child, wait at most ``wait_s`` in total, then SIGKILL."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + wait_s
    codes = {}
    for name, p in procs.items():
        try:
            codes[name] = p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = p.wait(timeout=wait_s)
    return codes


def _tail(path: Path, n: int = 15) -> str:
    try:
        return '\n'.join(path.read_text(errors='replace').strip().splitlines()[-n:])
    except OSError:
        return ''


def start_node_process(name: str, param_files: List[str], env: Dict[str, str],
                       log_dir: Path) -> subprocess.Popen:
    """``python -m <module of name> --ros-args --params-file ...`` with output to log_dir
    (through :mod:`hfd_sim.child`: the node gets SIGTERM if this process dies)."""
    cmd = [sys.executable, '-m', 'hfd_sim.child', NODE_MODULES[name], '--ros-args']
    env = dict(env, HFD_PARENT_PID=str(os.getpid()))
    for f in param_files:
        cmd += ['--params-file', f]
    log = open(log_dir / f'{name}.log', 'w')
    try:
        return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
    finally:
        log.close()


def run_processes(sc, record: Optional[str] = None, domain_id: Optional[int] = None,
                  plant_overrides: Optional[Dict[str, Any]] = None,
                  timeout_s: Optional[float] = None,
                  on_started=None) -> Dict[str, Any]:
    """One process per node (started here, stopped cleanly at the end); returns metrics + rtf.

    ``on_started(procs)`` (optional) is called once sample 0 is out (tests use it to kill a node).
    """
    import rclpy
    import yaml
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from hfd_control.core.simulation import build_loop

    from hfd_control.nodes.params import scenario_from_params
    values = scenario_parameters(sc)
    if scenario_from_params(values) != sc:
        raise SimulationError('--processes: the scenario must be a scenario file plus allocator, '
                              'force limit and duration overrides (the nodes load it themselves)')
    loop = build_loop(sc)
    env = ros_env(domain_id)
    observers = 1 + (1 if record else 0)
    plant = {'extra_subscribers': observers, **(plant_overrides or {})}
    tmp = Path(tempfile.mkdtemp(prefix='hfd_graph_'))
    env['ROS_LOG_DIR'] = str(tmp / 'ros_log')
    common = dict(values, diagnostics_period_s=0.2)
    overrides = {'/**': {'ros__parameters': common},
                 '/plant_sim': {'ros__parameters': plant}}
    ov_file = tmp / 'overrides.yaml'
    ov_file.write_text(yaml.safe_dump(overrides))
    files = [config_file(), str(ov_file)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env.get('ROS_DOMAIN_ID', '0') or 0))
    executor = EventsExecutor(context=ctx)
    probe = _Probe(sc, ctx)
    executor.add_node(probe.node)
    recorder = _recorder(sc, record, ctx) if record else None
    if recorder is not None:
        executor.add_node(recorder)
    procs: Dict[str, subprocess.Popen] = {}
    limit = timeout_s if timeout_s is not None else 120.0 + 20.0 * sc.duration
    try:
        for name in NODE_MODULES:
            procs[name] = start_node_process(name, files, env, tmp)
        deadline = time.monotonic() + limit
        dead: Dict[str, int] = {}
        dead_deadline = deadline
        started = False
        while not probe.complete():
            check_stop()
            spin_for(executor, 0.05)
            if not started and probe.t_first is not None:
                started = True
                if on_started is not None:
                    on_started(procs)
            code = procs['plant_sim'].poll()
            if code not in (None, 0):
                raise SimulationError(f'plant_sim exited with code {code} (logs in {tmp}):\n'
                                      + _tail(tmp / 'plant_sim.log')
                                      + ''.join(f'\nnode {n} exited with code {c}'
                                                for n, c in dead.items())
                                      + '\nlast diagnostics:\n'
                                      + '\n'.join(f'  {k}: {v}' for k, v
                                                  in sorted(probe.last_status.items())))
            if code == 0 and not probe.complete():
                # the plant is done: the last messages may still be on the way
                end = time.monotonic() + 5.0
                while not probe.complete() and time.monotonic() < end:
                    spin_for(executor, 0.05)
                break
            for name, p in procs.items():
                if name != 'plant_sim' and name not in dead and p.poll() is not None:
                    # plant_sim notices within step_timeout_s and names what is missing
                    dead[name] = p.returncode
                    dead_deadline = time.monotonic() + GRACE_S + float(
                        plant.get('step_timeout_s', 5.0))
            if dead and time.monotonic() > dead_deadline:
                raise SimulationError(f'node(s) exited: {dead}, and plant_sim did not stop')
            if time.monotonic() > deadline:
                raise SimulationError(f'the graph did not finish within {limit:.0f} s')
        if not probe.complete():
            missing = np.flatnonzero(~probe.seen_u)
            raise SimulationError(f'probe missed messages: {probe.got} of {probe.n}; force_cmd '
                                  f'samples missing: {missing[:5]}..{missing[-5:]}')
        end = time.monotonic() + 3.0
        while probe.diag_after_end < 2 and time.monotonic() < end:
            spin_for(executor, 0.05)
        wall = probe.t_last - probe.t_first
    finally:
        codes = _stop(procs)
        if recorder is not None:
            recorder.finish(executor, sc.n_steps)
        executor.shutdown()
        probe.node.destroy_node()
        if recorder is not None:
            recorder.destroy_node()
        rclpy.try_shutdown(context=ctx)
    shutil.rmtree(tmp, ignore_errors=True)    # kept (node logs) when the run failed
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
    out = _metrics(sc, loop, probe.sig, wall, 'ros-processes', probe.counters, probe.allocator)
    out['exit_codes'] = codes
    if bad:
        out['unclean_exit'] = bad
    return out


def run_ros(scenario, processes: bool = False, record: Optional[str] = None,
            domain_id: Optional[int] = None, plant: str = 'sim') -> Dict[str, Any]:
    """``--backend ros [--processes] [--plant sim|cia402]``: the lock-step node graph; offline
    keys + ``rtf``. ``plant='cia402'``: the driver node and simulated drives (in-process).
    Under :func:`hfd_sim.signals.stop_on_signals` a SIGINT/SIGTERM stops it between two spins."""
    with deferred():
        return _run_ros(scenario, processes, record, domain_id, plant)


def _run_ros(scenario, processes, record, domain_id, plant):
    if plant == 'cia402':
        if processes:
            raise SimulationError('--plant cia402 runs in one process only (the simulated '
                                  'drives share the python-can virtual bus of the process)')
        out = run_inprocess(scenario, record=record, domain_id=domain_id, plant_kind='cia402')
        out['plant'] = 'cia402'
        return out
    if processes:
        return run_processes(scenario, record=record, domain_id=domain_id)
    return run_inprocess(scenario, record=record, domain_id=domain_id)
