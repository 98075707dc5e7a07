"""Malformed DiagnosticArray values from other nodes are counted, never fatal (issue 13, item 6).

Before: one ``matched/...: lots`` on /hfd/diagnostics raised ValueError in plant_sim's callback
and killed it. Now the value is left out, the message counted as
``rejected//hfd/diagnostics/malformed``, and well-formed counts of the same message still read.
"""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hfd_control.core.simulation import build_loop
from hfd_control.nodes import messages as m
from hfd_control.nodes.diagnostics import parse_counts
from hfd_sim.plant_node import PlantSimNode
from node_helpers import short_scenario, spin_until


def status(name, **values):
    st = DiagnosticStatus(name=name, level=DiagnosticStatus.OK, message='x')
    st.values = [KeyValue(key=k.replace('__', '/'), value=v) for k, v in values.items()]
    return st


def test_parse_counts_leaves_out_and_counts_bad_values():
    st = status('hfd/controller', state='running', **{
        'matched__/hfd/nominal_force': 'lots', 'accepted__/hfd/reference': '12',
        'rejected__/x/stale': '-3', 'infeasible_samples': '1e3', 'sample': '7'})
    counts, bad = parse_counts(st)
    assert counts == {'accepted//hfd/reference': 12, 'sample': 7}
    assert bad == 3          # 'lots', a negative count, '1e3' (not an integer)


def test_plant_sim_survives_lots_on_diagnostics(ros):
    loop = build_loop(short_scenario('none', 0.01))
    params = [Parameter('autostart', value=False), Parameter('duration_s', value=0.01),
              Parameter('allocator', value='none')]
    plant = PlantSimNode(loop=loop, context=ros.context, parameter_overrides=params)
    tester = Node('foreign', context=ros.context)
    pub = tester.create_publisher(DiagnosticArray, m.TOPIC_DIAGNOSTICS, m.DIAGNOSTICS_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(plant)
    ex.add_node(tester)
    key = ('/hfd/diagnostics', 'malformed')
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 10.0)
        arr = DiagnosticArray()
        arr.status = [status('hfd/controller', **{'matched__/hfd/nominal_force': 'lots'}),
                      status('hfd/trajectory', **{'matched__/hfd/reference': '2'})]
        for _ in range(3):
            pub.publish(arr)
        assert spin_until(ex, lambda: plant.counters.rejected.get(key, 0) >= 3, 10.0)
        assert plant._peers['hfd/trajectory'] == {'matched//hfd/reference': 2}
        assert plant._peers['hfd/controller'] == {}
        missing = plant.graph_missing()          # still works: the controller is "not matched"
        assert any('controller reporting 2 matched subscriber(s) of /hfd/nominal_force' in x
                   for x in missing), missing
        assert not any('trajectory reporting' in x for x in missing), missing
    finally:
        ex.shutdown()
        plant.destroy_node()
        tester.destroy_node()
    print(f'\nmalformed diagnostics counted: {plant.counters.rejected[key]}, plant_sim alive')
