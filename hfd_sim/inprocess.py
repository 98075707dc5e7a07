"""The lock-step node graph in ONE process, on an ``EventsExecutor`` (~25 µs per hop).

The runner builds one core ``Loop``; each node takes its block from it (``HfdNode(loop=...)``),
and :func:`hfd_sim.recording.record_loop` wraps the blocks first so that their calls log the
signals (no extra topics). The run's JSON is then assembled as the offline run's
(``core.simulation.loop_metrics``), with the plant node's wall time, ``rtf`` and ``backend``.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Dict, List, Optional

from hfd_control.core.simulation import build_loop, loop_metrics
from hfd_control.nodes.base import spin_for
from hfd_sim.graph_common import (SimulationError, config_file, graph_metrics, recorder_node,
                                  scenario_parameters)
from hfd_sim.recording import record_loop
from hfd_sim.signals import Interrupted, check_stop, wake_on_stop

#: the allocator's last update may still be queued when the plant has finished [s]
LAST_UPDATE_WAIT_S = 2.0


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

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    loop = build_loop(sc)
    rec = record_loop(loop)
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
            nodes.append(recorder_node(sc, record, ctx))
        for node in nodes:
            executor.add_node(node)
        plant_node = nodes[4]
        _spin_until_finished(executor, plant_node.finished)
        if plant_node.error:
            raise SimulationError(plant_node.error)
        if not plant_node.finished.done():
            raise SimulationError('the executor stopped before the end of the run')
        wall = plant_node.wall_s
        end = time.monotonic() + LAST_UPDATE_WAIT_S
        while rec.samples('allocator') < sc.n_steps and time.monotonic() < end:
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
    rec.unwrap()
    return graph_metrics(sc, loop_metrics(loop, rec.log, wall), 'ros')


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
