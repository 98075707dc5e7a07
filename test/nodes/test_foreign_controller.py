"""A controller that is not ours, written only against the topic contract, under the agnostic
optimal allocator (issue 19): the graph runs, the allocator identifies the controller from its
forces, and the run equals the offline loop with the same control law bit for bit.

The example node (``hfd_control.nodes.examples.foreign_controller``) imports only rclpy and
common_interfaces; the allocator is built from the scenario with ``forecast: agnostic`` and is
never told the law (:class:`SplitLoop`: mass-split feedforward, low-passed P on the screw drive,
PI-lead on the linear motor — not the Table 3.1 PID).
"""
import dataclasses

import numpy as np
from rclpy.parameter import Parameter

from hfd_control.core.simulation import build_loop, run_loop
from hfd_control.nodes.examples.foreign_controller import SplitLoop, build_node
from hfd_sim.graph_common import scenario_parameters
from hfd_sim.inprocess import spin_graph
from node_helpers import short_scenario


def _scenario():
    # the cut moved to 0.1 s so that 0.3 s cover its onset and the controller identification
    sc = short_scenario('optimal', 0.3)
    return sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.1))


def test_foreign_controller_graph_equals_offline(ros):
    from hfd_control.nodes.allocator import AllocatorNode
    from hfd_control.nodes.saturation import SaturationNode
    from hfd_control.nodes.trajectory import TrajectoryNode
    from hfd_sim.plant_node import PlantSimNode
    sc = _scenario()
    assert sc.optimal.forecast == 'agnostic'
    off = build_loop(sc)
    off.controller = SplitLoop(sc.dt)
    log = run_loop(off)

    graph = build_loop(sc)
    params = [Parameter(k, value=v) for k, v in scenario_parameters(sc).items()]

    def build(ctx, nodes):
        for cls in (TrajectoryNode, AllocatorNode, SaturationNode):
            nodes.append(cls(loop=graph, context=ctx, parameter_overrides=params))
        nodes.append(build_node(context=ctx, parameter_overrides=[
            Parameter('rate_hz', value=sc.rate_hz)]))
        plant = PlantSimNode(loop=graph, context=ctx, parameter_overrides=params + [
            Parameter('settle_s', value=0.05)])
        nodes.append(plant)
        return plant, None

    spin_graph(build, sc.n_steps, ros.domain_id,
               settled=lambda: graph.allocator._k >= sc.n_steps)
    # float64 on the wire, the same calls in the same order: equal, not close
    assert graph.allocator._k == sc.n_steps
    assert np.array_equal(graph.plant.x, off.plant.x)
    assert np.array_equal(graph.allocator._X, off.allocator._X)
    # the allocator learnt the foreign law from the data (switched away from the hold
    # predictor at least once) and moved force between the drives
    assert graph.allocator.controller_switches == off.allocator.controller_switches >= 1
    assert np.max(np.abs(log.u - log.u0)) > 1.0
