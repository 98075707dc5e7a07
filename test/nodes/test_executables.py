"""Each executable answers ``--help`` with its parameters, topics and an example (no ROS init)."""
import subprocess
import sys

import pytest

MODULES = {
    'trajectory': ('hfd_control.nodes.trajectory', '/clock', 'trigger'),
    'controller': ('hfd_control.nodes.controller', '/hfd/nominal_force', 'max_stamp_age_s'),
    'allocator': ('hfd_control.nodes.allocator', '/hfd/allocation', 'allocator'),
    'saturation': ('hfd_control.nodes.saturation', '/hfd/force_cmd', 'force_limit_N'),
    'plant_sim': ('hfd_sim.plant_node', '/hfd/joint_states', 'step_timeout_s'),
}


@pytest.mark.parametrize('name', sorted(MODULES))
def test_help_lists_parameters_topics_and_example(name):
    module, topic, param = MODULES[name]
    out = subprocess.run([sys.executable, '-m', module, '--help'], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    for part in ('parameters:', 'subscribes:', 'publishes:', 'example:', topic, param,
                 f'ros2 run hfd_control {name} --ros-args --params-file config/hfd.yaml',
                 f'python -m {module} --ros-args --params-file config/hfd.yaml'):
        assert part in text, part


def test_unknown_argument_is_an_error():
    out = subprocess.run([sys.executable, '-m', 'hfd_control.nodes.controller', '--bogus'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and 'see --help' in out.stderr
