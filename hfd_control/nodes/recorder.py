"""Recorder node: every ``/hfd/*`` topic and ``/clock`` into a rosbag2 MCAP bag.

``ros2 run hfd_control recorder --ros-args -p output:=bags/run1`` (or
``python -m hfd_control.nodes.recorder``). Subscriptions are RELIABLE, KEEP_ALL and ``raw=True``:
the CDR bytes are written as published, nothing is decoded on the way. Each message's receive
and send times and its publication sequence number come from the rmw message info; the sequence
numbers give the per-topic audit (:mod:`hfd_control.bag.audit`). The topics of the contract are
subscribed at start; with ``discover`` any other ``/hfd/*`` topic is added when it appears
(checked once a second). SIGINT/SIGTERM finish the file and write ``metadata.yaml``; after a
SIGKILL, ``python -m hfd_control.bag.recover BAG`` restores all complete chunks.
The executable spins a ``SingleThreadedExecutor`` (message info needs it, see below).
"""
from __future__ import annotations

import datetime
import functools
import signal
import struct
import sys
import time
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hfd_control.bag import writer as bw
from hfd_control.bag.audit import TopicAudit
from hfd_control.bag.errors import MessageDefinitionError
from hfd_control.bag.msgdefs import full_type, message_class
from hfd_control.contract import CONTRACT_TOPICS, SAMPLED_TOPICS
from hfd_control.nodes import messages as m

#: The recorder's subscriptions lose nothing: RELIABLE, KEEP_ALL, VOLATILE.
RECORDER_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
DISCOVERY_PERIOD_S = 1.0
DIAGNOSTICS_PERIOD_S = 1.0
#: Where a message's publisher-side sequence number comes from (see :class:`RecorderNode`).
SEQUENCE_SOURCES = ('rmw', 'stamp')
_STAMP = struct.Struct('<iI')


def stamp_from_cdr(data: bytes) -> int | None:
    """Stamp [ns] of a CDR message whose first field is a ``builtin_interfaces/Time``.

    That holds for every ``std_msgs/Header``-first message (JointState, DiagnosticArray) and for
    ``rosgraph_msgs/Clock``: after the 4-byte encapsulation header come ``int32 sec`` and
    ``uint32 nanosec``. Returns ``None`` for big-endian or too short data.
    """
    if len(data) < 12 or data[1] != 1:
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """An rclpy QoS profile as a metadata.yaml version 9 ``offered_qos_profiles`` entry."""
    def duration(d: Any) -> dict[str, int]:
        ns = d.nanoseconds
        if ns <= 0 or ns >= 2**63 - 1:
            return {'sec': 2147483647, 'nsec': 4294967295}
        return {'sec': ns // 10**9, 'nsec': ns % 10**9}
    return {
        'history': qos.history.name.lower(), 'depth': int(qos.depth),
        'reliability': qos.reliability.name.lower(), 'durability': qos.durability.name.lower(),
        'deadline': duration(qos.deadline), 'lifespan': duration(qos.lifespan),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def default_output() -> str:
    """``bags/run_YYYYmmdd_HHMMSS`` (rosbag2 names its bags ``rosbag2_<date>``)."""
    return datetime.datetime.now().strftime('bags/run_%Y%m%d_%H%M%S')


class RecorderNode(Node):
    """Records topics into a :class:`~hfd_control.bag.writer.BagWriter`.

    The publisher-side count of the audit comes from ``sequence_source``:

    * ``'rmw'``: the DDS publication sequence number of the rmw message info (exact, any topic;
      needs an executor that passes message info: ``SingleThreadedExecutor`` /
      ``MultiThreadedExecutor``; rclpy 7.1.6's ``EventsExecutor`` fails on such callbacks);
    * ``'stamp'``: the sample index of the stamp, ``k + 1`` with ``k = stamp / dt`` (sampled
      topics, which carry ``k * dt``; works under the ``EventsExecutor``); other topics are
      counted as published when written. Receive time is then the wall clock at the callback.

    Args:
        output: bag directory (default: parameter ``output``, else :func:`default_output`).
        topics: topic -> type to subscribe at start (default: :data:`CONTRACT_TOPICS`).
        run_data: run description stored in the bag (:func:`hfd_control.runs.run_data.run_data`).
        intra_process: the :class:`~hfd_control.nodes.intra_process.IntraProcessBus` of the
            nodes it shares an executor with (``sequence_source='stamp'`` only): their samples
            come from the bus, and DDS carries none to this recorder (docs/realtime_chain.md).
        node_kwargs: passed to ``rclpy.node.Node`` (``context=...`` in tests).
    """

    def __init__(self, *, output: str | None = None, topics: Mapping[str, str] | None = None,
                 run_data: Mapping[str, str] | None = None, node_name: str = 'recorder',
                 sequence_source: str | None = None, rate_hz: float | None = None,
                 sink: Any = None, intra_process: Any = None, **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.declare_parameter('output', output or '')
        self.declare_parameter('topics', [''])
        self.declare_parameter('discover', True)
        self.declare_parameter('chunk_size', bw.DEFAULT_CHUNK_SIZE)
        self.declare_parameter('flush_every', bw.DEFAULT_FLUSH_EVERY)
        self.declare_parameter('flush_period_s', bw.DEFAULT_FLUSH_PERIOD_S)
        self.declare_parameter('compression', 'zstd')
        self.declare_parameter('sequence_source', sequence_source or 'rmw')
        self.declare_parameter('rate_hz', float(rate_hz or 0.0))
        param = lambda name: self.get_parameter(name).value  # noqa: E731
        self.sequence_source = param('sequence_source')
        if self.sequence_source not in SEQUENCE_SOURCES:
            raise ValueError(f'sequence_source must be one of {SEQUENCE_SOURCES}, '
                             f'got {self.sequence_source!r}')
        rate = param('rate_hz') or float((run_data or {}).get('hfd.rate_hz', 0.0))
        if self.sequence_source == 'stamp' and not rate > 0.0:
            raise ValueError('sequence_source stamp needs rate_hz > 0 [Hz] (parameter or the '
                             'run description)')
        self._dt_ns = round(1e9 / rate) if rate > 0.0 else 0
        if intra_process is not None and self.sequence_source != 'stamp':
            raise ValueError('a recorder on the intra-process bus needs sequence_source stamp '
                             '(the bus passes no rmw message info)')
        self.intra_process = intra_process
        # samples from the bus wait here (topic, CDR, receive time [ns]) and are written
        # flush_every at a time, so the chunk goes out at the same count as without the batch
        self._batch: list[tuple[str, bytes, int]] = []
        self._batch_size = int(param('flush_every'))
        path = param('output') or default_output()
        extra = [t for t in param('topics') if t]
        wanted = dict(CONTRACT_TOPICS if topics is None else topics)
        self._lock = threading.Lock()
        self.writer = bw.BagWriter(path, chunk_size=param('chunk_size'),
                                   flush_every=param('flush_every'),
                                   flush_period_s=param('flush_period_s'),
                                   compression=param('compression'), run_data=run_data,
                                   **({} if sink is None else {'sink': sink}))
        self.subscriptions_by_topic: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        for topic, msgtype in wanted.items():
            self._subscribe(topic, msgtype)
        self._extra = extra
        self._discover = bool(param('discover')) or bool(extra)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(param('flush_period_s'), self._flush_due,
                                              clock=steady)
        self._discovery_timer = (self.create_timer(DISCOVERY_PERIOD_S, self.discover,
                                                   clock=steady) if self._discover else None)
        # its health on /hfd/diagnostics once a write failed (e.g. disk full): ERROR, at once
        # and then every DIAGNOSTICS_PERIOD_S; nothing while all is well (the bag would record
        # the recorder's own messages)
        self._diag_pub = self.create_publisher(DiagnosticArray, m.TOPIC_DIAGNOSTICS,
                                               m.DIAGNOSTICS_QOS)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._diagnostics_due,
                                             clock=steady)
        self._error_reported = False
        self.get_logger().info(f'recording {len(wanted)} topics into {self.writer.path}')

    # -- subscriptions --------------------------------------------------------------------
    def _subscribe(self, topic: str, msgtype: str) -> None:
        msgtype = full_type(msgtype)
        cls = message_class(msgtype)
        self._types[topic] = msgtype
        if self.sequence_source == 'rmw':
            callback = lambda data, info, t=topic: self._on_message(t, data, info)  # noqa: E731
        elif topic in SAMPLED_TOPICS:
            callback = lambda data, t=topic: self._on_sample(t, data)  # noqa: E731
        else:
            callback = lambda data, t=topic: self._on_unnumbered(t, data)  # noqa: E731
        bus = self.intra_process
        if bus is not None and topic in SAMPLED_TOPICS:
            # from the bus: batched (see _batch), written in one go with the lock taken once
            callback = functools.partial(self._on_bus_sample, topic)
        entry = bus.subscription(self, callback) if bus is not None else None
        self.subscriptions_by_topic[topic] = sub = self.create_subscription(
            cls, topic, callback if entry is None else entry.on_dds, RECORDER_QOS, raw=True)
        if entry is not None:
            bus.register(entry, sub)

    def discover(self) -> None:
        """Subscribe to new ``/hfd/*`` topics (and those of parameter ``topics``)."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._types or not types:
                continue
            if not (topic.startswith('/hfd/') or topic in self._extra):
                continue
            try:
                self._subscribe(topic, types[0])
                self.get_logger().info(f'recording discovered topic {topic} [{types[0]}]')
            except MessageDefinitionError as exc:
                self._types[topic] = ''
                self.get_logger().warning(f'cannot record {topic}: {exc}')

    def _on_message(self, topic: str, data: bytes, info: Mapping[str, Any]) -> None:
        self._write(topic, data, info['received_timestamp'], info['source_timestamp'],
                    info.get('publication_sequence_number') or 0)

    def _on_sample(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        if len(data) >= 12 and data[1] == 1:            # stamp_from_cdr, inline (per sample)
            sec, nanosec = _STAMP.unpack_from(data, 4)
            k, rest = divmod(sec * 1_000_000_000 + nanosec, self._dt_ns)
        else:
            k, rest = -1, 1
        self._write(topic, data, now, now, k + 1 if rest == 0 and k >= 0 else 0)

    def _on_bus_sample(self, topic: str, data: bytes) -> None:
        batch = self._batch
        batch.append((topic, data, time.time_ns()))
        if len(batch) >= self._batch_size:
            self.write_batch()

    def write_batch(self) -> None:
        """Write the samples waiting from the bus (in arrival order)."""
        batch = self._batch
        if not batch:
            return
        entries = batch[:]
        batch.clear()
        dt_ns = self._dt_ns
        records = []
        for topic, data, now in entries:
            if len(data) >= 12 and data[1] == 1:
                sec, nanosec = _STAMP.unpack_from(data, 4)
                k, rest = divmod(sec * 1_000_000_000 + nanosec, dt_ns)
            else:
                k, rest = -1, 1
            records.append((topic, data, now, now, k + 1 if rest == 0 and k >= 0 else 0))
        with self._lock:
            w = self.writer
            if w.closed:
                return
            for record in records:              # a new topic's channel in first-seen order
                if record[0] not in w.topics:
                    w.add_topic(record[0], self._types[record[0]], self._offered_qos(record[0]))
            w.write_many(records)
            failed = w.failed and not self._error_reported
            if failed:
                self._error_reported = True
        if failed:
            self.get_logger().error(self.writer.error_line())
            self.publish_diagnostics()

    def _on_unnumbered(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        self._write(topic, data, now, now, 0)

    def _write(self, topic: str, data: bytes, log_time: int, publish_time: int,
               sequence: int) -> None:
        with self._lock:
            if self.writer.closed:
                return
            if topic not in self.writer.topics:
                self.writer.add_topic(topic, self._types[topic], self._offered_qos(topic))
            self.writer.write(topic, data, log_time, publish_time, sequence)
            failed = self.writer.failed and not self._error_reported
            if failed:
                self._error_reported = True
        if failed:
            self.get_logger().error(self.writer.error_line())     # the one line on stderr
            self.publish_diagnostics()

    def _offered_qos(self, topic: str) -> list[dict[str, Any]]:
        profiles = [qos_to_dict(p.qos_profile) for p in self.get_publishers_info_by_topic(topic)]
        return profiles or [dict(bw.RELIABLE_KEEP_ALL)]

    def _flush_due(self) -> None:
        self.write_batch()
        with self._lock:
            self.writer.flush_if_due()
            failed = self.writer.failed and not self._error_reported
            if failed:
                self._error_reported = True
        if failed:
            self.get_logger().error(self.writer.error_line())
            self.publish_diagnostics()

    def diagnostic_status(self) -> DiagnosticStatus:
        """``hfd/recorder``: OK while writing, ERROR after a failed write (with the reason)."""
        self.write_batch()
        with self._lock:
            w = self.writer
            written = sum(w.counts().values())
            st = DiagnosticStatus(name='hfd/recorder', hardware_id='hfd')
            if w.failed:
                st.level = DiagnosticStatus.ERROR
                st.message = w.error_line()
            else:
                st.level = DiagnosticStatus.OK
                st.message = 'closed' if w.closed else f'recording into {w.path}'
            st.values = [KeyValue(key='received', value=str(written)),
                         KeyValue(key='written', value=str(
                             w.written_before_error if w.failed else written)),
                         KeyValue(key='dropped', value=str(w.dropped)),
                         KeyValue(key='bytes', value=str(w._good_end))]
        return st

    def _diagnostics_due(self) -> None:
        if self._error_reported:
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self.diagnostic_status()]
        try:
            self._diag_pub.publish(arr)
        except Exception:   # noqa: BLE001 - the context may be shutting down
            pass

    # -- state ----------------------------------------------------------------------------
    def matched(self, topics: Sequence[str] | None = None) -> bool:
        """True when every subscription of ``topics`` (default: all) has a publisher."""
        names = self.subscriptions_by_topic if topics is None else topics
        return all(self.subscriptions_by_topic[t].get_publisher_count() > 0 for t in names)

    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        self.write_batch()
        with self._lock:
            return self.writer.counts()

    def audit(self) -> dict[str, TopicAudit]:
        """Published/written per topic so far."""
        self.write_batch()
        with self._lock:
            return self.writer.audit()

    def finish(self, executor: Any, n_samples: int, timeout_s: float = 10.0,
               quiet_s: float = 0.2) -> dict[str, Any]:
        """Spin ``executor`` until every sampled topic seen has ``n_samples`` messages (or none
        arrived for ``quiet_s`` [s], or ``timeout_s`` [s] passed), then :meth:`close`.

        For the in-process runner: the plant's last sample completes before the recorder has
        taken the last messages of that sample from its queues.
        """
        deadline = time.monotonic() + timeout_s
        last = self.counts()
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < quiet_s:
            counts = self.counts()
            if all(n >= n_samples for t, n in counts.items() if t in SAMPLED_TOPICS):
                break
            if counts != last:
                last, quiet_since = counts, time.monotonic()
            executor.spin_once(timeout_sec=0.01)
        return self.close()

    def destroy_node(self) -> None:
        """Leave the intra-process bus (if on one), then ``Node.destroy_node``."""
        if self.intra_process is not None:
            self.intra_process.leave(self)
        super().destroy_node()

    def close(self) -> dict[str, Any]:
        """Finish the bag, write metadata.yaml (later messages are ignored); returns its info."""
        self.write_batch()
        with self._lock:
            if self.writer.closed:
                return {}
            lost = {t: a.lost for t, a in self.writer.audit().items() if a.lost}
            info = self.writer.close()
        if 'error' in info:
            self.get_logger().info(f'bag {self.writer.path}: {info["message_count"]} messages '
                                   + ('indexed' if info.get('indexed') else
                                      'kept unindexed (python -m hfd_control.bag.recover)'))
            return info
        self.get_logger().info(
            f'bag {self.writer.path}: {info["message_count"]} messages'
            + (f', LOST {lost}' if lost else ', none lost'))
        return info


#: After SIGINT/SIGTERM, keep taking messages until none arrived for this long [s] ...
DRAIN_QUIET_S = 0.2
#: ... but no longer than this [s].
DRAIN_MAX_S = 5.0


def main(args: list[str] | None = None) -> int:
    """Entry point of ``recorder``: record until SIGINT/SIGTERM, drain, finish the bag.

    rclpy's own signal handlers would shut the context down at once and drop what the DDS reader
    already holds; here a signal only ends the spin loop, the messages already delivered are
    taken and written (until :data:`DRAIN_QUIET_S` passes without one), then the bag is closed.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = RecorderNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        total = sum(node.counts().values())
        quiet_since = time.monotonic()
        deadline = quiet_since + DRAIN_MAX_S
        while time.monotonic() - quiet_since < DRAIN_QUIET_S and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
            now_total = sum(node.counts().values())
            if now_total != total:
                total, quiet_since = now_total, time.monotonic()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


if __name__ == '__main__':
    sys.exit(main())
