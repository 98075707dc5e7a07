"""Free-running mode (``lockstep:=false``, hardware): the same nodes step on their primary input
with the newest other input, and do not wait for matching stamps."""
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from hfd_control.core.simulation import build_loop
from hfd_control.nodes import messages as m
from hfd_control.nodes.saturation import SaturationNode
from node_helpers import controller_rig, short_scenario, spin_until

MS = 1_000_000   # [ns]


def _js(data):
    return deserialize_message(data, JointState)


def test_controller_steps_on_each_joint_state_with_the_newest_reference(ros):
    with controller_rig(ros, [('lockstep', False), ('allocator', 'none')]) as (
            node, pub_z, pub_r, out, ex):
        assert spin_until(ex, lambda: pub_z.get_subscription_count() and
                          pub_r.get_subscription_count() and
                          node.count_publishers(m.TOPIC_NOMINAL_FORCE), 10.0)
        # stamps off the 10 kHz grid, as a hardware clock gives them
        pub_r.publish(_js(m.REFERENCE.encode(1 * MS + 7, 0.0, 0.0, 0.0)))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_REFERENCE), 10.0)
        for i in range(3):   # three measurements, one reference: three commands
            pub_z.publish(_js(m.JOINT_STATES.encode((2 + i) * MS + 13, 0.0, 0.0, 0.0, 0.0)))
        assert spin_until(ex, lambda: len(out) == 3, 10.0)
        stamps = [o.header.stamp.nanosec for o in out]
        assert stamps == [2 * MS + 13, 3 * MS + 13, 4 * MS + 13]


def test_saturation_uses_zero_v_without_a_recent_allocation(ros):
    loop = build_loop(short_scenario('none', 0.05))
    calls = []
    inner = loop.saturation

    class Spy:
        infeasible_count = 0

        def step(self, u0_1, u0_2, v):
            calls.append(v)
            return inner.step(u0_1, u0_2, v)

    loop.saturation = Spy()
    node = SaturationNode(loop=loop, context=ros.context, parameter_overrides=[
        Parameter('lockstep', value=False), Parameter('allocator', value='none')])
    tester = Node('tester', context=ros.context)
    pub = tester.create_publisher(JointState, m.TOPIC_NOMINAL_FORCE, m.SAMPLED_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(node)
    ex.add_node(tester)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count(), 10.0)
        pub.publish(_js(m.FORCE.encode(1 * MS, 5.0, 6.0)))
        assert spin_until(ex, lambda: calls == [0.0], 10.0)
    finally:
        ex.shutdown()
        node.destroy_node()
        tester.destroy_node()


def test_controller_holds_on_a_stale_reference(ros):
    """Issue 13, item 3: the reference stops (trajectory died) while joint states go on. Up to
    max_stamp_age_s (10 ms) the controller uses it as it is; after that it holds y_d with
    v_d = a_d = 0 — the same outputs as an independent copy of the controller stepped with
    those inputs, exactly — counts each held sample and says so in its state."""
    from hfd_control.core.simulation import build_loop as build
    ref = build(short_scenario('none', 0.05)).controller         # the independent copy
    y_d, v_d, a_d = 1e-3, 0.05, 2.0            # a moving axis: v_d [m/s], a_d [m/s^2]
    # max_stamp_lead_s 20 s: the jump to 17.6 s stands for 17.6 s of joint states in between
    with controller_rig(ros, [('lockstep', False), ('allocator', 'none'),
                              ('max_stamp_lead_s', 20.0)]) as (node, pub_z, pub_r, out, ex):
        assert spin_until(ex, lambda: pub_z.get_subscription_count() and
                          pub_r.get_subscription_count() and
                          node.count_publishers(m.TOPIC_NOMINAL_FORCE), 10.0)
        pub_r.publish(_js(m.REFERENCE.encode(0, y_d, v_d, a_d)))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_REFERENCE), 10.0)
        ages_ms = [1, 5, 10, 11, 20, 17_600]    # joint states stamped this long after it
        z2 = 0.9e-3
        for age in ages_ms:
            pub_z.publish(_js(m.JOINT_STATES.encode(age * MS, 0.0, z2, 0.0, 0.0)))
        assert spin_until(ex, lambda: len(out) == len(ages_ms), 10.0)
        for msg, age in zip(out, ages_ms):
            fresh = age * MS <= node.time.max_age_ns
            want = ref.step(y_d, v_d if fresh else 0.0, a_d if fresh else 0.0, z2)
            assert tuple(msg.effort) == want, (age, tuple(msg.effort), want)
        assert node.counters.rejected[(m.TOPIC_REFERENCE, 'stale_hold')] == 3
        assert node.counters.state.startswith('holding y_d = 0.001 m') and '17.600 s old' in \
            node.counters.state
        # a fresh reference ends the hold
        pub_r.publish(_js(m.REFERENCE.encode(17_600 * MS + 1, y_d, 0.0, 0.0)))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_REFERENCE) == 2, 10.0)
        pub_z.publish(_js(m.JOINT_STATES.encode(17_600 * MS + 2, 0.0, z2, 0.0, 0.0)))
        assert spin_until(ex, lambda: len(out) == len(ages_ms) + 1, 10.0)
        assert node.counters.state == 'running'


def test_controller_steps_on_the_reference_of_its_stamp_and_through_gaps(ros):
    """Issue 17 (docs/real_drives.md): the trajectory triggered by joint states answers z[k]
    with y_d[k] *after* it, so a controller stepping on z[k] at once used y_d[k-1] (one sample
    of reference lag) and, after samples it never saw, a reference as many samples old (the
    jump kicked the PID's derivative to 811 N in a soak). In step, it waits for y_d[k]; over a
    gap it steps through the missing samples with linearly interpolated inputs. Checked
    against an independent copy stepped with exactly those inputs."""
    from hfd_control.core.simulation import build_loop as build
    ref = build(short_scenario('none', 0.05)).controller         # the independent copy
    with controller_rig(ros, [('lockstep', False), ('allocator', 'none')]) as (
            node, pub_z, pub_r, out, ex):
        assert spin_until(ex, lambda: pub_z.get_subscription_count() and
                          pub_r.get_subscription_count() and
                          node.count_publishers(m.TOPIC_NOMINAL_FORCE), 10.0)

        dt = node.dt_ns                  # 0.1 ms: the reference scenario's 10 kHz

        def r_of(k):                     # y_d [m], v_d [m/s], a_d [m/s^2] of sample k
            return (1e-6 * k, 0.01, 0.0)

        def z_of(k):                     # z2 lags y_d by 0.2 µm
            return (0.0, 1e-6 * k - 2e-7, 0.0, 0.01)
        want = []
        pub_r.publish(_js(m.REFERENCE.encode(1 * dt, *r_of(1))))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_REFERENCE), 10.0)
        pub_z.publish(_js(m.JOINT_STATES.encode(1 * dt, *z_of(1))))   # same stamp: at once
        want.append(ref.step(*r_of(1), z_of(1)[1]))
        assert spin_until(ex, lambda: len(out) == 1, 10.0)
        for k in (2, 5):                 # 5: samples 3 and 4 never came
            pub_z.publish(_js(m.JOINT_STATES.encode(k * dt, *z_of(k))))
            assert spin_until(ex, lambda: node.counters.accepted.get(
                m.TOPIC_JOINT_STATES) == (2 if k == 2 else 3), 10.0)
            assert len(out) == len(want)                 # waits for the reference of k
            pub_r.publish(_js(m.REFERENCE.encode(k * dt, *r_of(k))))
            if k == 5:
                for i in (1, 2):          # interpolated between sample 2 and sample 5
                    w = i / 3
                    y0, y1 = r_of(2), r_of(5)
                    ref.step(*(a + w * (b - a) for a, b in zip(y0, y1)),
                             z_of(2)[1] + w * (z_of(5)[1] - z_of(2)[1]))
            want.append(ref.step(*r_of(k), z_of(k)[1]))
            assert spin_until(ex, lambda: len(out) == len(want), 10.0)
        assert [tuple(o.effort) for o in out] == want
        assert [o.header.stamp.nanosec for o in out] == [1 * dt, 2 * dt, 5 * dt]
        assert node.gap_steps == 2


def test_saturation_holds_the_drives_force_limits_with_a_units_file(ros):
    """Issue 17: the scenario's raw limit of u2 is 1000 N, the drive's force_limit_N 400 N
    (config/cia402.yaml; its supervisor rejects above 1.5 x 400 = 600 N and latches). With the
    driver's units file the saturation node bounds u to min(scenario, drive): 900 N nominal
    goes out as 400 N, 500 N on the screw drive as its 444 N (allocator none: u = u0 clipped
    to the raw limits, core.saturation)."""
    import pytest
    from hfd_control.cia402.units import default_config_path
    units = Parameter('units_file', value=default_config_path())
    common = [Parameter('lockstep', value=False), Parameter('allocator', value='none'),
              Parameter('duration_s', value=0.05)]
    loop = build_loop(short_scenario('none', 0.05))
    assert loop.scenario.saturation.raw_limit == (444.0, 1000.0)    # thesis_table_3_2.yaml
    # a loop given by the caller must have the drives' limits already (limit_to_drives)
    with pytest.raises(ValueError, match='u2 raw limit 400 N from .*cia402.yaml, scenario '
                                         'asked 1000 N'):
        SaturationNode(loop=loop, context=ros.context, parameter_overrides=common + [units])
    # the node that builds its own loop builds it with them
    node = SaturationNode(context=ros.context, parameter_overrides=common + [units])
    assert node.scenario.saturation.raw_limit == (444.0, 400.0)
    tester = Node('tester', context=ros.context)
    pub = tester.create_publisher(JointState, m.TOPIC_NOMINAL_FORCE, m.SAMPLED_QOS)
    out = []
    tester.create_subscription(JointState, m.TOPIC_FORCE_CMD, out.append, m.SAMPLED_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(node)
    ex.add_node(tester)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() and
                          node.count_subscribers(m.TOPIC_FORCE_CMD), 10.0)
        pub.publish(_js(m.FORCE.encode(1 * MS, 500.0, 900.0)))
        pub.publish(_js(m.FORCE.encode(2 * MS, 10.0, -900.0)))
        assert spin_until(ex, lambda: len(out) == 2, 10.0)
        assert [tuple(o.effort) for o in out] == [(444.0, 400.0), (10.0, -400.0)]
    finally:
        ex.shutdown()
        node.destroy_node()
        tester.destroy_node()
