"""The process supervisor: the lock-step node graph as one process per node.

Each node runs as ``python -m hfd_sim.child <module> --ros-args --params-file config/hfd.yaml
--params-file <overrides>`` (:func:`start_node_process`; the child dies with this process); a
:class:`~hfd_sim.probe.Probe` node in this process records the signals from the topics. The
supervisor watches the children (a dead node: plant_sim names what is missing, else a bounded
grace), and stops them all with SIGINT, a bounded wait, then SIGKILL (:func:`stop_processes`).
The run's JSON is assembled as the offline run's (``core.simulation.loop_metrics``) with the
counters of the nodes' diagnostics, plus ``rtf``, ``backend`` and the exit codes.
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

from hfd_control.core.simulation import build_loop, loop_metrics
from hfd_control.nodes.base import spin_for
from hfd_sim.graph_common import (SimulationError, config_file, graph_metrics, recorder_node,
                                  ros_env, scenario_parameters)
from hfd_sim.probe import Probe
from hfd_sim.signals import check_stop

NODE_MODULES = {
    'trajectory': 'hfd_control.nodes.trajectory',
    'controller': 'hfd_control.nodes.controller',
    'allocator': 'hfd_control.nodes.allocator',
    'saturation': 'hfd_control.nodes.saturation',
    'plant_sim': 'hfd_sim.plant_node',
}
STOP_WAIT_S = 8.0
GRACE_S = 10.0   # after a node died: plant_sim's step timeout plus this, then give up


def stop_processes(procs: Dict[str, subprocess.Popen],
                   wait_s: float = STOP_WAIT_S) -> Dict[str, int]:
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
    probe = Probe(sc, loop.disturbance, ctx)
    executor.add_node(probe.node)
    recorder = recorder_node(sc, record, ctx) if record else None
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
        wall = probe.wall_s
    finally:
        codes = stop_processes(procs)
        if recorder is not None:
            recorder.finish(executor, sc.n_steps)
        executor.shutdown()
        probe.node.destroy_node()
        if recorder is not None:
            recorder.destroy_node()
        rclpy.try_shutdown(context=ctx)
    shutil.rmtree(tmp, ignore_errors=True)    # kept (node logs) when the run failed
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
    out = graph_metrics(sc, loop_metrics(loop, probe.log, wall, probe.counters, probe.allocator),
                        'ros-processes')
    out['exit_codes'] = codes
    if bad:
        out['unclean_exit'] = bad
    return out
