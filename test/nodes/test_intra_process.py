"""The intra-process hand-off (hfd_control.nodes.intra_process, docs/realtime_chain.md): every
sample reaches every reader exactly once and in order — co-located subscriptions through the
bus, readers of another Context (another DDS participant, as another process) through DDS —
the DDS copy goes out only when such a reader exists, a writer that is not on the bus still
reaches a co-located subscription, and the lock-step graph with a reader elsewhere still records
every sample and equals the offline loop."""
import threading
import time

from node_helpers import short_scenario, spin_until

TOPIC = '/hfd/test_bus'
DT_NS = 100_000                 # 10 kHz stamps


def _two_executors(ctx_a, ctx_b):
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=ctx_a), EventsExecutor(context=ctx_b)


def _spin_both(ex_a, ex_b, done, timeout_s=20.0):
    from hfd_control.nodes.base import spin_for

    def both():
        spin_for(ex_b, 0.005)
        return done()
    return spin_until(ex_a, both, timeout_s, step_s=0.005)


def test_bus_hands_each_sample_over_once_and_in_order(ros):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from hfd_control.nodes import messages as m
    from hfd_control.nodes.intra_process import IntraProcessBus
    ctx_b = Context()
    rclpy.init(context=ctx_b, domain_id=ros.domain_id)
    bus = IntraProcessBus()
    writer = Node('bus_writer', context=ros.context)
    local = Node('bus_local', context=ros.context)
    pub = bus.publisher(writer, writer.create_publisher(JointState, TOPIC, m.WRITER_QOS))
    got_local = []
    entry = bus.subscription(local, got_local.append)
    bus.register(entry, local.create_subscription(JointState, TOPIC, entry.on_dds,
                                                  m.SAMPLED_QOS, raw=True))
    ex_a, ex_b = _two_executors(ros.context, ctx_b)
    ex_a.add_node(writer)
    ex_a.add_node(local)
    remote = Node('bus_remote', context=ctx_b)
    foreign = Node('bus_foreign', context=ctx_b)
    ex_b.add_node(remote)
    ex_b.add_node(foreign)
    sample = [m.FORCE.encode(k * DT_NS, float(k), -float(k)) for k in range(600)]
    try:
        # 1. no reader elsewhere: the bus alone (its drain woken by its zero-period timer)
        assert pub.get_subscription_count() == 1          # the co-located DDS reader
        for data in sample[:100]:
            pub.publish(data)
        assert _spin_both(ex_a, ex_b, lambda: len(got_local) >= 100)
        assert pub.dds_samples == 0, 'a DDS copy went out without a reader elsewhere'
        # 2. a reader in another Context: DDS copies go out, the co-located reader drops them
        got_remote = []
        remote.create_subscription(JointState, TOPIC, got_remote.append, m.SAMPLED_QOS,
                                   raw=True)
        assert _spin_both(ex_a, ex_b, lambda: pub.get_subscription_count() == 2)
        bus.use_executor(ex_a)                            # the drain now woken by a task
        for i in range(100, 400, 50):                     # publish between spins, in bursts
            for data in sample[i:i + 50]:
                pub.publish(data)
            _spin_both(ex_a, ex_b, lambda: False, timeout_s=0.01)
        assert _spin_both(ex_a, ex_b, lambda: len(got_remote) >= 300
                          and entry.dropped_copies >= 300)
        assert pub.dds_samples == 300
        assert bus.stats()['dds_published'] == {TOPIC: 300}
        assert bus.stats()['copies_dropped'] == {TOPIC: 300}
        # 3. a writer that is not on the bus reaches the co-located reader through DDS
        foreign_pub = foreign.create_publisher(JointState, TOPIC, m.WRITER_QOS)
        assert _spin_both(ex_a, ex_b, lambda: entry.dds.get_publisher_count() == 2)
        for data in sample[400:410]:
            foreign_pub.publish(data)
        assert _spin_both(ex_a, ex_b, lambda: len(got_local) >= 410)
        _spin_both(ex_a, ex_b, lambda: False, timeout_s=0.2)      # nothing more may come
    finally:
        ex_a.shutdown()
        ex_b.shutdown()
        for node in (writer, local, remote, foreign):
            node.destroy_node()
        rclpy.try_shutdown(context=ctx_b)
    # exactly once, in publish order: the bus's 400 then the foreign writer's 10 (the remote
    # reader joined at 100)
    assert got_local == sample[:410]
    assert [bytes(d) for d in got_remote] == sample[100:410]


def test_the_cycle_thread_steps_the_chain_itself_and_never_wakes_the_executor(ros):
    # cycle: chain (docs/realtime_chain.md): a sample published on the cycle thread goes to the
    # chain's subscriptions synchronously in that thread's run_inline(), and to the others (a
    # recorder) through the executor's drain, swept by its timer: the cycle thread makes no
    # create_task (a cross-thread wake cost it ~22 µs of CPU) and never holds the bus lock for
    # them. Every sample reaches every reader once, in order.
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from hfd_control.nodes import messages as m
    from hfd_control.nodes.base import spin_for
    from hfd_control.nodes.intra_process import INLINE_SWEEP_PERIOD_S, IntraProcessBus
    from rclpy.experimental import EventsExecutor

    class Chain(Node):
        CHAIN_NODE = True

    class Recorder(Node):
        CHAIN_NODE = False
    bus = IntraProcessBus()
    writer = Chain('bus_cycle_writer', context=ros.context)
    chain = Chain('bus_chain', context=ros.context)
    rec = Recorder('bus_recorder', context=ros.context)
    pub = bus.publisher(writer, writer.create_publisher(JointState, TOPIC, m.WRITER_QOS))
    got = {'chain': [], 'rec': []}
    threads = {'chain': set(), 'rec': set()}
    locked = []

    def reader(key):
        def cb(data):
            got[key].append(data)
            threads[key].add(threading.get_ident())
            if key == 'rec':
                locked.append(bus.lock.locked())
        return cb
    for node, key in ((chain, 'chain'), (rec, 'rec')):
        entry = bus.subscription(node, reader(key))
        bus.register(entry, node.create_subscription(JointState, TOPIC, entry.on_dds,
                                                     m.SAMPLED_QOS, raw=True))
    ex = EventsExecutor(context=ros.context)
    bus.use_executor(ex)
    wakes = []
    wake = bus._wake
    bus._wake = lambda: (wakes.append(threading.get_ident()), wake())
    for node in (writer, chain, rec):
        ex.add_node(node)
    sample = [m.FORCE.encode(k * DT_NS, float(k), 0.0) for k in range(200)]
    inline_counts = []

    def cycle():
        bus.inline_here()
        for data in sample:
            pub.publish(data)
            inline_counts.append(bus.run_inline())
            time.sleep(0.0005)
    cycle_thread = threading.Thread(target=cycle)
    try:
        cycle_thread.start()
        assert spin_until(ex, lambda: not cycle_thread.is_alive() and len(got['rec']) >= 200,
                          20.0, step_s=INLINE_SWEEP_PERIOD_S)
        cycle_ident = cycle_thread.ident
        spin_for(ex, 0.05)                                  # nothing more may come
    finally:
        cycle_thread.join(10.0)
        bus.inline_off()
        ex.shutdown()
        for node in (writer, chain, rec):
            node.destroy_node()
    assert got['chain'] == sample and got['rec'] == sample
    assert inline_counts == [1] * 200                       # the chain's one callback, inline
    assert threads['chain'] == {cycle_ident}
    assert cycle_ident not in threads['rec']                # the recorder on the executor
    assert cycle_ident not in wakes                         # no wake from the cycle thread
    assert not any(locked)                                  # nor the lock for the recorder
    assert pub.dds_samples == 0


def test_lockstep_graph_with_a_reader_elsewhere_records_every_sample_once(ros, tmp_path):
    # the five nodes and a recorder share a bus on Context A; a second recorder on Context B
    # (another participant) makes every topic go to DDS too, so each co-located subscription
    # also gets a DDS copy of every sample and must drop it: both bags hold each sample once
    # (rosbag2 audit: published == written, lost 0), no node rejects anything, and the run
    # equals the offline loop bit for bit (issue 3)
    import rclpy
    from rclpy.context import Context

    from hfd_control.bag.reader import BagReader
    from hfd_control.nodes.recorder import SAMPLED_TOPICS, stamp_from_cdr
    from hfd_control.core.simulation import build_loop, loop_metrics, run_offline
    from hfd_control.nodes.base import spin_for
    from hfd_sim.graph_common import recorder_node
    from hfd_sim.inprocess import build_nodes, make_bus
    from hfd_sim.recording import record_loop
    sc = short_scenario('pb', 0.03)                   # 300 samples
    n = sc.n_steps
    loop = build_loop(sc)
    rec = record_loop(loop)
    bus = make_bus('intra')
    ctx_b = Context()
    rclpy.init(context=ctx_b, domain_id=ros.domain_id)
    nodes = build_nodes(loop, ros.context, {'extra_subscribers': 2, 'autostart': False},
                        intra_process=bus)
    plant = nodes[4]
    here = recorder_node(sc, str(tmp_path / 'here'), ros.context, intra_process=bus)
    there = recorder_node(sc, str(tmp_path / 'there'), ctx_b)
    ex_a, ex_b = _two_executors(ros.context, ctx_b)
    for node in nodes + [here]:
        ex_a.add_node(node)
    bus.use_executor(ex_a)
    ex_b.add_node(there)
    stop = threading.Event()

    def spin_b():
        while not stop.is_set():
            spin_for(ex_b, 0.02)
    thread = threading.Thread(target=spin_b, daemon=True)
    thread.start()
    # every message of the run: one per sample, v[n] (allocation) is one more
    want = {t: n + (1 if t == '/hfd/allocation' else 0) for t in SAMPLED_TOPICS}
    try:
        # sample 0 once the graph is complete and the recorder elsewhere is matched on every
        # topic (its readers are discovered over DDS, not at once as in one participant)
        assert spin_until(ex_a, lambda: not plant.graph_missing() and there.matched(), 30.0)
        spin_for(ex_a, 0.5)
        plant.owner.start()
        assert spin_until(ex_a, plant.owner.finished.done, 60.0), 'the graph did not finish'
        assert plant.owner.error is None, plant.owner.error
        readers = {t: len(bus.subscriptions(t)) for t in want}     # co-located, per topic
        copies = {t: want[t] * readers[t] for t in want}

        def all_in():
            return (all(r.counts().get(t, 0) >= k for r in (here, there)
                        for t, k in want.items())
                    and bus.stats()['copies_dropped'] == copies)
        spin_until(ex_a, all_in, 20.0)
        wall = plant.owner.wall_s
    finally:
        stop.set()
        thread.join(5.0)
        for r in (here, there):
            r.close()
        ex_a.shutdown()
        ex_b.shutdown()
        rejected = {node.get_name(): dict(node.counters.rejected) for node in nodes}
        for node in nodes + [here, there]:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx_b)
    rec.unwrap()
    assert rejected == {name: {} for name in rejected}
    stats = bus.stats()
    assert stats['dds_published'] == want            # every sample also went to DDS ...
    assert stats['copies_dropped'] == copies         # ... and each co-located reader dropped
    assert readers['/hfd/joint_states'] == 2         # its copy (controller + recorder here)
    for name in ('here', 'there'):
        with BagReader(tmp_path / name) as bag:
            stamps = {}
            for msg in bag.messages():
                stamps.setdefault(msg.topic, []).append(stamp_from_cdr(msg.data))
            audit = bag.audit()
        for topic, count in want.items():
            assert stamps[topic] == [k * round(sc.dt * 1e9) for k in range(count)], \
                (name, topic)
        for topic, a in audit.items():
            assert a.published == a.written and a.lost == 0, (name, topic, a)
    off = run_offline(sc).metrics
    got = loop_metrics(loop, rec.log, wall)
    assert {k: got[k] for k in off if k != 'wall_s'} == {k: off[k] for k in off
                                                         if k != 'wall_s'}
