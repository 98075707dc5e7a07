"""The optimal allocator's plan source in the node graph (``allocator.optimal.plan``,
docs/allocator_node.md).

* ``topic`` and ``hold``: the lock-step in-process graph equals the offline loop bit for bit
  (issue 3's check and tolerances, :func:`test_graph_equals_offline.assert_same`): with
  ``topic`` the allocator previews the plan the trajectory node published on ``/hfd/plan``,
  with ``hold`` it reads ``r[k]`` of ``/hfd/reference``;
* the allocator node takes a plan only if it fits the run: one of another sample period or
  length is refused with its reason (logged, counted), a good one that follows is taken;
* started alone with ``plan:=topic`` it names ``/hfd/plan`` among what it waits for within 5 s
  (issue 19's bound).
"""
import dataclasses

import numpy as np
import pytest

from hfd_control.core.simulation import run_offline
from hfd_sim.graph import run_inprocess
from node_helpers import short_scenario
from ros_support import spin_until
from test_graph_equals_offline import assert_same
from test_startup_log import FIRST_LINE_S, allocator_alone


@pytest.mark.parametrize('plan', ['topic', 'hold'])
def test_plan_source_in_process_equals_offline(ros, plan):
    # the cut at 0.05 s: 0.2 s cover its onset and the first controller fits and switches
    sc = short_scenario('optimal', 0.2)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.05),
                    optimal=dataclasses.replace(sc.optimal, plan=plan))
    off = run_offline(sc).metrics
    assert off['controller_switches'] >= 1
    out = run_inprocess(sc, domain_id=ros.domain_id)
    assert_same(out, off)


def test_allocator_refuses_a_plan_that_does_not_fit_and_takes_one_that_does(ros):
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hfd_control.nodes import messages as m
    from hfd_control.nodes.allocator import AllocatorNode
    params = [Parameter('allocator', value='optimal'), Parameter('plan', value='topic'),
              Parameter('duration_s', value=0.01)]           # 100 samples at 10 kHz
    node = AllocatorNode(context=ros.context, parameter_overrides=params)
    tester = Node('plan_tester', context=ros.context)
    pub = tester.create_publisher(JointState, m.TOPIC_PLAN, m.PLAN_QOS)
    executor = EventsExecutor(context=ros.context)
    for n in (node, tester):
        executor.add_node(n)
    y = np.linspace(0.0, 1e-3, 100)
    try:
        assert node.allocator.needs_plan
        pub.publish(m.PLAN.encode(0, 200_000, y, y, y))                  # 5 kHz
        assert spin_until(executor, lambda: node.counters.rejected, 10.0)
        assert 'sample period is 200000 ns' in node._plan_info
        pub.publish(m.PLAN.encode(0, 100_000, y[:50], y[:50], y[:50]))  # 50 samples
        assert spin_until(executor, lambda: sum(node.counters.rejected.values()) >= 2, 10.0)
        assert 'it has 50 samples, the run 100' in node._plan_info
        assert node.allocator.needs_plan and node.counters.state == 'waiting for the plan'
        pub.publish(m.PLAN.encode(0, 100_000, y, 0 * y, 0 * y))
        assert spin_until(executor, lambda: not node.allocator.needs_plan, 10.0)
        np.testing.assert_array_equal(node.allocator._ref[:, 0], y)
        assert node.counters.rejected == {(m.TOPIC_PLAN, 'wrong_plan'): 2}
        assert node.counters.state == 'running'
    finally:
        executor.shutdown()
        node.destroy_node()
        tester.destroy_node()


def test_allocator_alone_with_plan_topic_names_the_plan_it_waits_for():
    t0, lines = allocator_alone(['allocator:=optimal', 'plan:=topic'], FIRST_LINE_S + 5.0,
                                lambda ls: any('[INFO]' in x and 'waiting for' in x
                                               for _, x in ls))
    text = '\n'.join(x for _, x in lines)
    what = [x for _, x in lines if '[INFO]' in x and 'allocator optimal' in x]
    assert what and 'plan: /hfd/plan' in what[0], text
    first = [(t, x) for t, x in lines if '[INFO]' in x and 'waiting for' in x]
    assert first and first[0][0] - t0 <= FIRST_LINE_S, text
    assert first[0][1].split('waiting for ')[1].startswith('/hfd/plan (0 publisher(s) matched'), \
        first[0][1]
    assert 'latched: the whole plan of 56200 samples at 10000 Hz' in first[0][1], first[0][1]
