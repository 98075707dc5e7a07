"""The lock-step node graph of a generic LTI plant (``plant.kind: lti``, thesis §4.4), in one
process on an ``EventsExecutor``.

Three nodes: ``plant_sim`` (:class:`hfd_sim.lti_plant_node.LtiPlantSimNode`) publishes y[k],
``controller`` (the LQG) u0[k], ``allocator`` u[k] = u0[k] + Δu[k]
(:mod:`hfd_control.nodes.lti`); the plant advances when u[k] is in. The runner builds one core
loop (:func:`hfd_control.core.mimo.loop.build_mimo_loop`) and each node takes its block; the
recording wrapper of :mod:`hfd_sim.recording` around the blocks logs the signals (no extra
topics) and :func:`hfd_sim.inprocess.spin_graph` runs the nodes, so the run equals
:func:`~hfd_control.core.mimo.loop.run_per_sample` bit for bit. ``record``: an MCAP bag of
every topic (``python -m hfd_control.analyze`` reads it).
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any, Dict, Optional

import numpy as np

from hfd_control.core.mimo.loop import build_mimo_loop
from hfd_sim.inprocess import make_bus, spin_graph
from hfd_sim.recording import Recorded, Tap


def _returned(_block, _args, out):
    return out


#: MimoLoop attribute -> what its block's calls record (run_per_sample's keys)
TAPS = {
    'plant': (Tap('output', 'y', _returned, ends_sample=False),
              Tap('update', 'u', lambda _b, args, _o: args[0])),
    'controller': (Tap('step', 'u0', _returned),),
    'allocator': (Tap('output', 'du', _returned, ends_sample=False),
                  Tap('update', 'u_D', lambda block, _a, _o: block.proxy)),
}
#: the allocator's without a proxy (none, SMB)
TAPS_NO_PROXY = (Tap('output', 'du', _returned),)


def record_mimo_loop(loop) -> Dict[str, np.ndarray]:
    """Wrap the blocks of ``loop`` (:class:`hfd_sim.recording.Recorded`) so that their calls
    fill the per-sample arrays returned (``run_per_sample``'s keys)."""
    n, ch = loop.n_steps, loop.channels
    proxy = hasattr(loop.allocator, 'proxy')
    log = {'y': np.zeros((n, len(ch.outputs))), 'u0': np.zeros((n, len(ch.inputs))),
           'du': np.zeros((n, len(ch.inputs))), 'u': np.zeros((n, len(ch.inputs)))}
    if proxy:
        log['u_D'] = np.zeros((n, len(ch.proxy)))
    arrays = SimpleNamespace(**log)
    for name, taps in TAPS.items():
        taps = TAPS_NO_PROXY if name == 'allocator' and not proxy else taps
        setattr(loop, name, Recorded(getattr(loop, name), arrays, taps))
    return dict(log, t=np.arange(n) * loop.scenario.dt, d=loop.disturbance)


def run_lti_inprocess(system, kind: str, record: Optional[str] = None,
                      domain_id: Optional[int] = None, source: str = '',
                      plant_overrides: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """Run ``system`` (a designed :class:`~hfd_control.core.mimo.simulation.MimoSystem`, its
    scenario's duration) with allocator ``kind`` through the graph; returns ``run`` (the
    per-sample signals), ``wall_s``, ``rtf``, ``steps`` and, with ``record``, ``bag`` (path and
    messages per topic). ``source``: the scenario file (stored in the bag)."""
    from rclpy.parameter import Parameter

    from hfd_control.nodes.lti import LtiAllocatorNode, LtiControllerNode
    from hfd_sim.lti_plant_node import LtiPlantSimNode

    loop = build_mimo_loop(system, kind)
    sc = loop.scenario
    run = record_mimo_loop(loop)
    params = [Parameter('allocator', value=kind), Parameter('scenario_file', value=str(source)),
              Parameter('duration_s', value=float(sc.duration))]
    overrides = {'settle_s': 0.05, 'extra_subscribers': 1 if record else 0,
                 **(plant_overrides or {})}
    plant_params = params + [Parameter(k, value=v) for k, v in overrides.items()]
    recorders = []
    bus = make_bus()        # the intra-process hand-off of the three nodes and the recorder

    def build(ctx, nodes):
        kw = {'loop': loop, 'context': ctx, 'intra_process': bus}
        nodes += [LtiControllerNode(parameter_overrides=params, **kw),
                  LtiAllocatorNode(parameter_overrides=params, **kw),
                  LtiPlantSimNode(parameter_overrides=plant_params, **kw)]
        if record:
            from hfd_control.nodes.recorder import RecorderNode
            from hfd_control.runs.run_data import lti_run_data
            recorders.append(RecorderNode(output=record, run_data=lti_run_data(sc, kind, source),
                                          context=ctx, sequence_source='stamp',
                                          intra_process=bus))
            nodes.append(recorders[0])
        return nodes[2], recorders[0] if record else None

    wall = spin_graph(build, loop.n_steps, domain_id)
    out = {'run': run, 'wall_s': wall, 'rtf': sc.duration / wall if wall > 0 else float('inf'),
           'steps': loop.n_steps}
    if record:
        out['bag'] = {'path': str(record), 'messages': dict(sorted(recorders[0].counts().items()))}
    return out
