"""Parameters: descriptors with ranges, and a set-parameters callback refusing bad values.

A refused value keeps the old one and the result carries the reason (docs/design_basis.md §5).
"""
import math

import pytest
from rclpy.parameter import Parameter

from hfd_control.core.simulation import build_loop
from hfd_control.nodes.allocator import AllocatorNode
from node_helpers import short_scenario


@pytest.fixture
def node(ros):
    n = AllocatorNode(loop=build_loop(short_scenario('smb')), context=ros.context)
    yield n
    n.destroy_node()


@pytest.mark.parametrize('name,value', [
    ('max_stamp_age_s', -1.0),           # range [0, 60] s
    ('max_stamp_age_s', 61.0),
    ('max_stamp_lead_s', math.nan),
    ('diagnostics_period_s', 0.0),       # range [0.01, 3600] s
])
def test_out_of_range_is_refused_and_old_value_kept(node, name, value):
    old = node.get_parameter(name).value
    [result] = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful
    assert result.reason
    assert node.get_parameter(name).value == old
    assert node.values[name] == old


def test_the_callback_gives_the_allowed_range():
    from hfd_control.nodes.params import COMMON, check_value
    p = {q.name: q for q in COMMON}['max_stamp_age_s']
    assert check_value(p, -1.0) == 'max_stamp_age_s must be in [0.0, 60.0], got -1.0'
    assert check_value(p, 0.5) is None
    a = {q.name: q for q in COMMON}['allocator']
    assert 'one of none, smb, pb' in check_value(a, 'foo')


def test_descriptor_carries_the_range(node):
    d = node.describe_parameter('max_stamp_age_s')
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0.0,
                                                                                          60.0)


def test_scenario_parameters_are_read_only(node):
    [result] = node.set_parameters([Parameter('allocator', value='pb')])
    assert not result.successful
    assert node.get_parameter('allocator').value == 'pb'  # default; the loop given was smb


def test_good_value_is_taken(node):
    [result] = node.set_parameters([Parameter('max_stamp_age_s', value=0.5)])
    assert result.successful
    assert node.time.max_age_ns == 500_000_000


def test_bad_value_at_start_up_is_refused(ros):
    with pytest.raises(Exception, match='max_stamp_lead_s'):
        AllocatorNode(loop=build_loop(short_scenario('none')), context=ros.context,
                      parameter_overrides=[Parameter('max_stamp_lead_s', value=-5.0)])


def test_a_rejected_value_leaves_the_old_one_in_effect_and_an_accepted_one_is_applied(node):
    """Validation in the on-set callback, application in the post-set one (rclpy 7): the
    stamp limits the gates use and the diagnostics timer follow only accepted values."""
    results = node.set_parameters([Parameter('max_stamp_lead_s', value=0.25),
                                   Parameter('diagnostics_period_s', value=0.5)])
    assert all(r.successful for r in results)
    assert node.time.max_lead_ns == 250_000_000                  # 0.25 s in the gates
    assert node._diag_timer.timer_period_ns == 500_000_000      # 0.5 s
    # an atomic request with one bad value: nothing of it is taken
    result = node.set_parameters_atomically([Parameter('max_stamp_age_s', value=0.125),
                                             Parameter('max_stamp_lead_s', value=-1.0)])
    assert not result.successful and 'max_stamp_lead_s' in result.reason
    assert node.time.max_lead_ns == 250_000_000
    assert node.time.max_age_ns == 10_000_000                    # the default 0.01 s
    assert node.values['max_stamp_age_s'] == 0.01
    # the on-set callback only validates: a good value it passes is not in effect until rclpy
    # has set it and the post-set callback applied it (another validator may still refuse)
    assert node._check_parameters([Parameter('max_stamp_lead_s', value=0.5)]).successful
    assert node.time.max_lead_ns == 250_000_000 and node.values['max_stamp_lead_s'] == 0.25
