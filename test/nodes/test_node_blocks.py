"""Each node builds only the core blocks it owns (issue 10): a node constructed from its
parameters alone takes its block from a lazy ``core.factory.Loop``, which builds a block on
first use; what the Loop holds afterwards is what the node built."""
import os

import pytest
from rclpy.parameter import Parameter

#: node -> (module, class, extra parameters, the Loop attributes it may build)
NODES = {
    'trajectory': ('hfd_control.nodes.trajectory', 'TrajectoryNode', {}, {'trajectory'}),
    'controller': ('hfd_control.nodes.controller', 'ControllerNode', {}, {'controller'}),
    # the allocator is designed on the plant model around its null-space map
    'allocator': ('hfd_control.nodes.allocator', 'AllocatorNode', {},
                  {'allocator', '_allocation', 'model', 'null_map'}),
    # the handler steps its copy of the same map; its calibration (None: no force limit)
    'saturation': ('hfd_control.nodes.saturation', 'SaturationNode', {},
                   {'saturation', 'calibration', 'model', 'null_map'}),
    'plant_sim': ('hfd_sim.plant_node', 'PlantSimNode', {}, {'plant', 'disturbance'}),
    # the hardware driver builds no block (simulated drives are started beside it, issue 20)
    'cia402_driver': (
        'hfd_control.nodes.cia402_driver', 'Cia402DriverNode', {'interface': 'virtual'}, set()),
}


@pytest.mark.parametrize('allocator', ['pb', 'optimal'])
@pytest.mark.parametrize('name', sorted(NODES))
def test_a_node_builds_only_its_own_blocks(ros, name, allocator):
    import importlib
    module, cls_name, extra, owned = NODES[name]
    cls = getattr(importlib.import_module(module), cls_name)
    values = {'allocator': allocator, 'duration_s': 0.05, **extra}
    if extra.get('interface') == 'virtual':
        values['channel'] = f'hfd_test_blocks_{os.getpid()}'
    params = [Parameter(k, value=v) for k, v in values.items()]
    node = cls(context=ros.context, parameter_overrides=params)
    try:
        built = set(vars(node.loop)) - {'scenario'}
        assert built == owned, f'{name} built {sorted(built)}, owns {sorted(owned)}'
    finally:
        node.destroy_node()
