"""The lock-step node graph in ONE process, on an ``EventsExecutor``.

The runner builds one core ``Loop``; each node takes its block from it (``HfdNode(loop=...)``),
and :func:`hfd_sim.recording.record_loop` wraps the blocks first so that their calls log the
signals (no extra topics). The run's JSON is then assembled as the offline run's
(``core.simulation.loop_metrics``), with the plant node's wall time, ``rtf`` and ``backend``.

The nodes (and the recorder) share one
:class:`~hfd_control.nodes.intra_process.IntraProcessBus` (``handoff='intra'``, the default):
a sample goes from node to node without a DDS round trip, and to DDS only for readers outside
the process (docs/realtime_chain.md). ``handoff='dds'`` sends every hop over DDS (~25 µs each).
"""
from __future__ import annotations

import contextlib
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

from hfd_control.core.choices import Handoff, PlantKind
from hfd_control.core.simulation import build_loop, loop_metrics
from hfd_control.nodes.base import spin_for
from hfd_sim.graph_common import (SimulationError, config_file, graph_metrics, recorder_node,
                                  scenario_parameters)
from hfd_sim.recording import record_loop
from hfd_sim.signals import Interrupted, check_stop, wake_on_stop

#: the allocator's last update may still be queued when the plant has finished [s]
LAST_UPDATE_WAIT_S = 2.0


def make_bus(handoff: str = Handoff.INTRA):
    """The intra-process bus of a graph in one process (``handoff`` intra), or None (dds)."""
    from hfd_control.nodes.intra_process import IntraProcessBus
    Handoff.check(handoff, 'handoff')
    return IntraProcessBus() if handoff == Handoff.INTRA else None


def build_nodes(loop, context, overrides: Optional[Dict[str, Any]] = None,
                plant_kind: str = 'sim', auth_key_file: str = '',
                intra_process: Any = None,
                stack: Optional[contextlib.ExitStack] = None) -> List[Any]:
    """The five nodes on one ``context``, each with its block of ``loop`` (plant_sim last).
    ``auth_key_file``: saturation signs /hfd/force_cmd, the plant verifies (nodes/auth.py).
    ``intra_process``: the bus the five share (:func:`make_bus`; None: DDS only); the caller
    spins them on one executor.

    ``plant_kind='cia402'`` puts the CANopen driver node in place of ``plant_sim`` and starts
    simulated CiA 402 drives for it (python-can ``virtual`` bus, a channel unique to this run;
    the driver starts none); closing ``stack`` stops them: close it after the nodes are
    destroyed (the driver disables the drives over the bus)."""
    from rclpy.parameter import Parameter

    from hfd_control.cia402.units import default_config_path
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
    kw = {'loop': loop, 'context': context, 'intra_process': intra_process}
    for cls in (TrajectoryNode, ControllerNode, AllocatorNode):
        nodes.append(cls(parameter_overrides=params, **kw))
    # through the driver the chain saturates to what the drives carry (the loop's scenario
    # has those limits: run_inprocess; the node checks them against the units file)
    units_file = (overrides or {}).get('units_file') or default_config_path()
    units = [Parameter('units_file', value=units_file)] if plant_kind == PlantKind.CIA402 else []
    nodes.append(SaturationNode(parameter_overrides=params + units, **kw))
    if plant_kind == PlantKind.CIA402:
        from hfd_control.cia402.virtual_drives import VIRTUAL, start_virtual_drives
        from hfd_control.nodes.cia402_driver import Cia402DriverNode
        if stack is None:
            raise ValueError("plant_kind 'cia402' needs a stack to hold its simulated drives")
        channel = f'hfd_graph_{os.getpid()}_{time.monotonic_ns()}'
        drives = start_virtual_drives(loop, channel, (overrides or {}).get('units_file'))
        stack.callback(drives.stop)
        bus = [Parameter('interface', value=VIRTUAL), Parameter('channel', value=channel)]
        nodes.append(Cia402DriverNode(parameter_overrides=params + bus + extra, **kw))
        return nodes
    nodes.append(PlantSimNode(parameter_overrides=params + extra, **kw))
    return nodes


def run_inprocess(sc, record: Optional[str] = None, domain_id: Optional[int] = None,
                  plant_overrides: Optional[Dict[str, Any]] = None,
                  plant_kind: str = 'sim', auth_key_file: str = '',
                  handoff: str = Handoff.INTRA,
                  stats: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """All five nodes in one process on an EventsExecutor; returns the metrics + ``rtf``.
    ``handoff``: intra (the nodes and the recorder share a bus) or dds. ``stats`` (a dict,
    optional) receives ``handoff``, ``cpu_s`` (the process's CPU time [s] over the plant's
    ``wall_s``: every thread) and ``bus`` (:meth:`IntraProcessBus.stats`, intra only)."""
    if plant_kind == 'cia402':          # saturate to what the drives carry (docs/real_drives.md)
        from hfd_control.cia402.units import limit_to_drives
        sc = limit_to_drives(sc, (plant_overrides or {}).get('units_file'))[0]
    loop = build_loop(sc)
    rec = record_loop(loop)
    bus = make_bus(handoff)
    graph: List[Any] = []
    stack = contextlib.ExitStack()      # the simulated drives (cia402): stopped after the nodes

    def build(ctx, nodes):
        overrides = {'settle_s': 0.05}
        if record:
            overrides['extra_subscribers'] = 1
        overrides.update(plant_overrides or {})
        nodes += build_nodes(loop, ctx, overrides, plant_kind=plant_kind,
                             auth_key_file=auth_key_file, intra_process=bus, stack=stack)
        if record:
            nodes.append(recorder_node(sc, record, ctx, intra_process=bus))
        graph.extend(nodes)
        return nodes[4], nodes[5] if record else None

    with stack:
        wall = spin_graph(build, sc.n_steps, domain_id,
                          settled=lambda: rec.samples('allocator') >= sc.n_steps)
    rec.unwrap()
    if stats is not None:
        stats.update(handoff=str(Handoff.INTRA if bus is not None else Handoff.DDS),
                     cpu_s=graph[4].owner.cpu_s, bus=bus.stats() if bus is not None else {})
    return graph_metrics(sc, loop_metrics(loop, rec.log, wall), 'ros')


def spin_graph(build: Callable[[Any, List[Any]], Tuple[Any, Any]], n_steps: int,
               domain_id: Optional[int] = None,
               settled: Optional[Callable[[], bool]] = None) -> float:
    """Run a lock-step graph in one process until its plant node has finished; returns the
    plant's wall time [s].

    A private ``Context`` (``config/hfd.yaml`` as params file, localhost discovery, domain
    ``domain_id``) and an ``EventsExecutor``; ``build(context, nodes)`` appends the graph's
    nodes to ``nodes`` and returns ``(plant node, recorder or None)`` (both among them). After
    the plant: at most :data:`LAST_UPDATE_WAIT_S` more spinning until ``settled()`` (e.g. the
    allocator's last update). A SIGINT/SIGTERM (:mod:`hfd_sim.signals`) stops the spin; in
    every case the recorder finishes its bag, the nodes are destroyed and the context is shut
    down. Also the runner of an lti plant's graph (:mod:`hfd_sim.lti_graph`)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    ctx = Context()
    kwargs = {} if domain_id is None else {'domain_id': domain_id}
    rclpy.init(context=ctx, args=['--ros-args', '--params-file', config_file()], **kwargs)
    executor = EventsExecutor(context=ctx)
    nodes: List[Any] = []
    plant_node = recorder = None
    try:
        plant_node, recorder = build(ctx, nodes)
        for node in nodes:
            executor.add_node(node)
            if getattr(node, 'intra_process', None) is not None:
                node.intra_process.use_executor(executor)
        owner = plant_node.owner         # the time owner's run record
        _spin_until_finished(executor, owner.finished)
        if owner.error:
            raise SimulationError(owner.error)
        if not owner.finished.done():
            raise SimulationError('the executor stopped before the end of the run')
        wall = owner.wall_s
        end = time.monotonic() + LAST_UPDATE_WAIT_S
        while settled is not None and not settled() and time.monotonic() < end:
            spin_for(executor, 0.01)
    finally:
        if isinstance(sys.exc_info()[1], Interrupted) and plant_node is not None:
            executor.remove_node(plant_node)     # the plant stops stepping: the graph idles
            if plant_node.intra_process is not None:
                plant_node.intra_process.leave(plant_node)
        if recorder is not None:
            recorder.finish(executor, n_steps)
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return wall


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
