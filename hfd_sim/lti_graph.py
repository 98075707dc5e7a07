"""The lock-step node graph of a generic LTI plant (``plant.kind: lti``, thesis §4.4), in one
process on an ``EventsExecutor``.

Three nodes: ``plant_sim`` (:class:`hfd_sim.lti_plant_node.LtiPlantSimNode`) publishes y[k],
``controller`` (the LQG) u0[k], ``allocator`` u[k] = u0[k] + Δu[k]
(:mod:`hfd_control.nodes.lti`); the plant advances when u[k] is in. The runner builds one core
loop (:func:`hfd_control.core.mimo.loop.build_mimo_loop`) and each node takes its block;
recording wrappers around the blocks log the signals (no extra topics), so the run equals
:func:`~hfd_control.core.mimo.loop.run_per_sample` bit for bit. ``record``: an MCAP bag of
every topic (``python -m hfd_control.analyze`` reads it).
"""
from __future__ import annotations

import os
import sys
from typing import Any, Dict, List, Optional

import numpy as np

from hfd_control.core.mimo.loop import build_mimo_loop
from hfd_sim.graph import SimulationError, _spin_until_finished, config_file
from hfd_sim.signals import Interrupted


class _Signals:
    """Per-sample arrays (``run_per_sample``'s keys) filled by the wrappers below."""

    def __init__(self, loop) -> None:
        n, ch = loop.n_steps, loop.channels
        nu = len(ch.inputs)
        self.y = np.zeros((n, len(ch.outputs)))
        self.u0 = np.zeros((n, nu))
        self.du = np.zeros((n, nu))
        self.u = np.zeros((n, nu))
        self.u_D = np.zeros((n, len(ch.proxy)))
        self.k_plant = self.k_ctrl = self.k_alloc = self.k_update = 0

    def run(self, loop, proxy: bool) -> Dict[str, np.ndarray]:
        out = {'t': np.arange(loop.n_steps) * loop.scenario.dt, 'd': loop.disturbance,
               'y': self.y, 'u0': self.u0, 'du': self.du, 'u': self.u}
        if proxy:
            out['u_D'] = self.u_D
        return out


class _Wrapper:
    __slots__ = ('_b', '_s')

    def __init__(self, block, sig: _Signals) -> None:
        self._b, self._s = block, sig

    def __getattr__(self, name):
        return getattr(self._b, name)


class _RecPlant(_Wrapper):
    __slots__ = ()

    def output(self, d):
        y = self._b.output(d)
        self._s.y[self._s.k_plant] = y
        return y

    def update(self, u, d):
        s = self._s
        s.u[s.k_plant] = u
        s.k_plant += 1
        self._b.update(u, d)


class _RecController(_Wrapper):
    __slots__ = ()

    def step(self, y):
        u0 = self._b.step(y)
        s = self._s
        s.u0[s.k_ctrl] = u0
        s.k_ctrl += 1
        return u0


class _RecAllocator(_Wrapper):
    __slots__ = ()

    def output(self):
        du = self._b.output()
        s = self._s
        s.du[s.k_alloc] = du
        s.k_alloc += 1
        return du

    def update(self, u):
        self._b.update(u)
        s = self._s
        if hasattr(self._b, 'proxy'):
            s.u_D[s.k_update] = self._b.proxy
        s.k_update += 1


def run_lti_inprocess(system, kind: str, record: Optional[str] = None,
                      domain_id: Optional[int] = None, source: str = '',
                      plant_overrides: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """Run ``system`` (a designed :class:`~hfd_control.core.mimo.simulation.MimoSystem`, its
    scenario's duration) with allocator ``kind`` through the graph; returns ``run`` (the
    per-sample signals), ``wall_s``, ``rtf``, ``steps`` and, with ``record``, ``bag`` (path and
    messages per topic). ``source``: the scenario file (stored in the bag)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from hfd_control.nodes.lti import LtiAllocatorNode, LtiControllerNode
    from hfd_sim.lti_plant_node import LtiPlantSimNode

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    loop = build_mimo_loop(system, kind)
    sc = loop.scenario
    sig = _Signals(loop)
    loop.plant = _RecPlant(loop.plant, sig)
    loop.controller = _RecController(loop.controller, sig)
    loop.allocator = _RecAllocator(loop.allocator, sig)
    ctx = Context()
    kwargs = {} if domain_id is None else {'domain_id': domain_id}
    rclpy.init(context=ctx, args=['--ros-args', '--params-file', config_file()], **kwargs)
    executor = EventsExecutor(context=ctx)
    params = [Parameter('allocator', value=kind), Parameter('scenario_file', value=str(source)),
              Parameter('duration_s', value=float(sc.duration))]
    overrides = {'settle_s': 0.05, 'extra_subscribers': 1 if record else 0,
                 **(plant_overrides or {})}
    plant_params = params + [Parameter(k, value=v) for k, v in overrides.items()]
    nodes: List[Any] = []
    recorder = None
    bag: Dict[str, Any] = {}
    try:
        nodes = [LtiControllerNode(loop=loop, context=ctx, parameter_overrides=params),
                 LtiAllocatorNode(loop=loop, context=ctx, parameter_overrides=params),
                 LtiPlantSimNode(loop=loop, context=ctx, parameter_overrides=plant_params)]
        if record:
            from hfd_control.bag.recorder import RecorderNode
            from hfd_control.bag.run_data import lti_run_data
            recorder = RecorderNode(output=record, run_data=lti_run_data(sc, kind, source),
                                    context=ctx, sequence_source='stamp')
            nodes.append(recorder)
        for node in nodes:
            executor.add_node(node)
        plant_node = nodes[2]
        _spin_until_finished(executor, plant_node.finished)
        if plant_node.error:
            raise SimulationError(plant_node.error)
        if not plant_node.finished.done():
            raise SimulationError('the executor stopped before the end of the run')
        wall = plant_node.wall_s
    finally:
        if isinstance(sys.exc_info()[1], Interrupted) and len(nodes) > 2:
            executor.remove_node(nodes[2])       # the plant stops stepping: the graph idles
        if recorder is not None:
            recorder.finish(executor, loop.n_steps)
            bag = {'path': str(record), 'messages': dict(sorted(recorder.counts().items()))}
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    if sig.k_update != loop.n_steps:
        raise SimulationError(f'the allocator updated {sig.k_update} of {loop.n_steps} samples')
    out = {'run': sig.run(loop, hasattr(loop.allocator, 'proxy')), 'wall_s': wall,
           'rtf': sc.duration / wall if wall > 0 else float('inf'), 'steps': loop.n_steps}
    if record:
        out['bag'] = bag
    return out
