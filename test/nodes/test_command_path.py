"""The outsider case for the plant simulator (issue 13, item 1 and "must show"): a foreign
node on the same ROS domain answers each /clock with 300 N on the linear motor (what made a
run's error 711,937 µm with rc 0 on main). The run is refused with a reason naming the
writer, and no sample of the outsider reaches the plant: every force applied before the stop
equals the offline run's force of that sample, bit for bit.

Also: a second graph on the same domain is refused at start-up; with a key file, an unsigned
command from the one writer is dropped and counted, a signed one is applied.
"""
import threading
import time

import numpy as np
import pytest

from hfd_control.core.simulation import run_offline
from hfd_control.nodes import messages as m
from hfd_sim import inprocess
from hfd_sim.graph import SimulationError, run_inprocess
from node_helpers import short_scenario

JOIN_AT = 2000          # the outsider appears at sample 2000 (0.2 s)


class Outsider:
    """A node in its own Context (another process, as far as DDS is concerned) on the
    domain, spun in a thread; ``join_at``: create its publisher only when it sees /clock of
    that sample (it joins mid-run)."""

    def __init__(self, domain_id, join_at=None, name='intruder', topic=m.TOPIC_FORCE_CMD):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = Node(name, context=self.ctx)
        self._JointState = JointState
        self.join_ns = None if join_at is None else join_at * 100_000     # 10 kHz
        self.topic = topic
        self.diagnostics = {}
        from diagnostic_msgs.msg import DiagnosticArray
        self.node.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diag,
                                      m.DIAGNOSTICS_QOS)
        self.pub = None if join_at is not None else self._make_pub()
        self.sent = 0
        self.node.create_subscription(Clock, m.TOPIC_CLOCK, self._on_clock, m.SAMPLED_QOS,
                                      raw=True)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _make_pub(self):
        return self.node.create_publisher(self._JointState, self.topic, m.SAMPLED_QOS)

    def _on_diag(self, msg):
        from hfd_control.nodes.diagnostics import parse_status
        for st in msg.status:
            self.diagnostics[st.name] = parse_status(st)

    def _on_clock(self, data):
        _, t_ns = m.ClockCodec.decode(data)
        if self.pub is None:
            if t_ns < self.join_ns:
                return
            self.pub = self._make_pub()
        if self.topic == m.TOPIC_FORCE_CMD:
            self.pub.publish(m.FORCE.encode(t_ns, 0.0, 300.0))
        else:                                       # a 10 mm step of the reference
            self.pub.publish(m.REFERENCE.encode(t_ns, 0.01, 0.0, 0.0))
        self.sent += 1

    def _spin(self):
        while self.ctx.ok():
            try:
                self.ex.spin_once(timeout_sec=0.01)
            except Exception:  # noqa: BLE001 - the context goes away at close()
                return

    def close(self):
        import rclpy
        rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=5.0)
        self.node.destroy_node()


class _LoggedPlant:
    """The plant, also appending every (u1, u2) it is updated with to ``applied``."""

    def __init__(self, block, applied):
        self._b, self._applied = block, applied

    def update(self, u1, u2, d):
        self._applied.append((u1, u2))
        self._b.update(u1, u2, d)

    def __getattr__(self, name):
        return getattr(self._b, name)


@pytest.fixture
def applied(monkeypatch):
    """Every (u1, u2) the plant of an in-process run is updated with, in order."""
    log = []
    build_loop = inprocess.build_loop

    def build(sc):
        loop = build_loop(sc)
        loop.plant = _LoggedPlant(loop.plant, log)
        return loop
    monkeypatch.setattr(inprocess, 'build_loop', build)
    return log


def _refused_with(ros, sc, intruder) -> str:
    """Run ``sc`` in-process while ``intruder`` publishes; the error the run stops with."""
    try:
        with pytest.raises(SimulationError) as err:
            run_inprocess(sc, domain_id=ros.domain_id)
    finally:
        intruder.close()
    return str(err.value)


def test_outsider_present_at_start_is_refused(ros, applied):
    sc = short_scenario('none', 0.05)
    text = _refused_with(ros, sc, Outsider(ros.domain_id))
    print('outsider at start:', text)
    # the outsider is named once DDS discovery has told its node name
    assert ('/intruder' in text or '<unknown node>' in text) and '2 writers' in text
    assert 'refus' in text
    assert all(u2 != 300.0 for _, u2 in applied)


def test_outsider_joining_mid_run_stops_it_unaffected(ros, applied):
    # 1 s (10,000 samples): long enough for DDS to match the outsider on a busy machine
    sc = short_scenario('none', 1.0)
    off = run_offline(sc).log.u
    intruder = Outsider(ros.domain_id, join_at=JOIN_AT)
    text = _refused_with(ros, sc, intruder)
    n = len(applied)
    print(f'outsider mid-run: stopped after {n} of {sc.n_steps} samples; it sent '
          f'{intruder.sent} commands; {text}')
    assert 'refused /hfd/force_cmd at sample' in text and '2 writers' in text
    assert intruder.sent >= 1 and JOIN_AT <= n < sc.n_steps
    # provably unaffected up to the stop: every applied force is the offline one
    np.testing.assert_array_equal(np.array(applied).reshape(-1, 2), off[:n])


def test_second_graph_on_the_domain_is_refused(ros):
    """Two runs on one domain: whichever starts second (or both) refuses with the reason."""
    sc = short_scenario('none', 0.05)
    errors = []

    def second():
        try:
            run_inprocess(sc, domain_id=ros.domain_id)
        except SimulationError as exc:
            errors.append(str(exc))
    t = threading.Thread(target=second)
    t.start()
    try:
        run_inprocess(sc, domain_id=ros.domain_id)
    except SimulationError as exc:
        errors.append(str(exc))
    t.join(timeout=60.0)
    print('second graph:', errors)
    assert errors, 'two graphs on one domain ran without an error'
    assert any('another graph on this ROS domain' in e or 'writers of /hfd/force_cmd' in e
               for e in errors), errors


def test_signed_commands_only(ros, tmp_path):
    """With a key file the saturation node signs, plant_sim verifies: the run equals offline."""
    from hfd_control.nodes.auth import write_key
    key = tmp_path / 'k'
    write_key(str(key))
    sc = short_scenario('none', 0.05)
    off = run_offline(sc).metrics
    out = run_inprocess(sc, domain_id=ros.domain_id, auth_key_file=str(key))
    assert out['P_total_W'] == off['P_total_W'] and out['max_err_um'] == off['max_err_um']


def test_outsider_on_the_reference_is_refused_by_the_controller(ros, applied):
    """The same check on every sampled input of the graph's nodes (``HfdNode.receive``): an
    outsider that writes /hfd/reference (a 10 mm step) from sample 2000 on. The controller
    refuses every reference while two writers are matched (counted, named in its state), so
    the lock-step run stops (plant_sim's step timeout) instead of moving 10 mm; the forces
    applied until then are the offline run's."""
    sc = short_scenario('none', 1.0)
    off = run_offline(sc).log.u
    intruder = Outsider(ros.domain_id, join_at=JOIN_AT, topic=m.TOPIC_REFERENCE)
    try:
        with pytest.raises(SimulationError) as err:
            run_inprocess(sc, domain_id=ros.domain_id, plant_overrides={'step_timeout_s': 1.0})
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and 'rejected//hfd/reference/foreign_writer' \
                not in intruder.diagnostics.get('hfd/controller', {}):
            time.sleep(0.05)
    finally:
        intruder.close()
    ctrl = intruder.diagnostics.get('hfd/controller', {})
    n = len(applied)
    print(f'outsider on /hfd/reference from sample {JOIN_AT}: stopped at sample {n}; '
          f'controller: {ctrl.get("state")}; {str(err.value)[:120]}')
    assert 'no /hfd/force_cmd stamped' in str(err.value)
    assert int(ctrl['rejected//hfd/reference/foreign_writer']) >= 1
    assert ctrl['state'].startswith('refusing /hfd/reference: 2 writers')
    assert JOIN_AT <= n < sc.n_steps
    np.testing.assert_array_equal(np.array(applied).reshape(-1, 2), off[:n])
