"""Common machinery of the hfd nodes: parameters, scenario, stamp gates, counters, ``main``.

A node is thin: declare parameters -> build the scenario in one place and take its own core
block from the factories (:mod:`hfd_control.core.factory`) -> subscription callbacks validate,
convert and call the block. The nodes that own time (plant_sim, cia402_driver) hold a
:class:`hfd_control.nodes.time_owner.TimeOwner`; the nodes that join several inputs of one
sample use :mod:`hfd_control.nodes.inputs`. No node uses a timer to drive the simulation; the
timers are wall-clock ones (diagnostics, the time owners' start-up wait and watchdog).
"""
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Set, Tuple

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m
from hfd_control.nodes.diagnostics import Counters, diagnostic_array
from hfd_control.nodes.params import COMMON, Param, check_value, descriptor, help_text
from hfd_control.nodes.params import scenario_from_params


#: Diagnostics period [s] until a node's first input arrives (start-up handshake).
STARTUP_DIAGNOSTICS_PERIOD_S = 0.1
#: Period [s] of the INFO line naming the inputs a node still waits for (:meth:`log_startup`).
WAIT_LOG_PERIOD_S = 3.0


class HfdNode(Node):
    """Base class: declares :data:`COMMON` + ``params``, builds ``self.scenario``.

    ``self.loop`` is the core :class:`~hfd_control.core.factory.Loop` the node takes its block
    from (``self.loop.controller``, ...); a Loop builds each block on first use, so a node
    builds only the blocks it takes. ``loop`` (optional) is one built by the caller (the
    in-process runner builds one Loop and each node takes its own block from it); then
    ``loop.scenario`` is the scenario and the scenario parameters only document it. Without
    it the node makes the Loop of the scenario its parameters select.

    ``intra_process`` (optional): the :class:`~hfd_control.nodes.intra_process.IntraProcessBus`
    of the nodes this one shares an executor with; its sampled topics (publishers with
    ``WRITER_QOS``, raw subscriptions with ``SAMPLED_QOS``) then go from node to node on it, and
    to DDS only for readers elsewhere (docs/realtime_chain.md).

    Parameters: a set request is validated in the on-set callback (ranges, choices,
    read-only; a refused value leaves the old one in effect) and applied in the post-set
    callback (:meth:`apply_parameters`), once rclpy has stored the values.
    """

    PARAMS: List[Param] = []
    #: a node of the control chain: on an intra-process bus whose driver steps the chain on
    #: its cycle thread (``cycle: chain``), its sampled callbacks run there (the recorder's not)
    CHAIN_NODE = True

    def __init__(self, name: str, *, loop: Any = None, intra_process: Any = None,
                 **kwargs: Any) -> None:
        #: the :class:`~hfd_control.nodes.intra_process.IntraProcessBus` of the co-located nodes
        #: (None: every sample over DDS)
        self.intra_process = intra_process
        super().__init__(name, **kwargs)
        self._params: Dict[str, Param] = {}
        for p in COMMON + self.PARAMS:
            self._params[p.name] = p
            self.declare_parameter(p.name, p.default, descriptor(p))
            reason = check_value(p, self.get_parameter(p.name).value)
            if reason:
                raise ValueError(reason)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.values: Dict[str, Any] = {n: self.get_parameter(n).value for n in self._params}
        if loop is None:
            from hfd_control.core.factory import Loop
            loop = Loop(scenario_from_params(self.values))
        self.loop = loop
        self.scenario = loop.scenario
        self.dt_ns = m.dt_to_ns(self.scenario.dt)
        self.lockstep = bool(self.values['lockstep'])
        self.time = m.NodeTime(self.values['max_stamp_age_s'], self.values['max_stamp_lead_s'])
        self.counters = Counters()
        self._last_log: Dict[Tuple[str, str], float] = {}
        self._diag_pub = self.create_publisher(DiagnosticArray, m.TOPIC_DIAGNOSTICS,
                                               m.DIAGNOSTICS_QOS)
        self._sampled_pubs: List[Tuple[str, Any]] = []
        self._inputs: Dict[str, Any] = {}       # sampled topic -> its subscription
        # sampled topic -> its subscription's matched-writer count (the handle's method: the
        # rclpy wrapper's ``with handle`` costs 0.8 µs of the 1 µs, on every sample)
        self._writer_count: Dict[str, Callable[[], int]] = {}
        # fast diagnostics until the first input arrives: plant_sim waits for every node to
        # report its publishers matched (matched/<topic>) before it starts sample 0
        self._diag_fast = self.values['diagnostics_period_s'] > STARTUP_DIAGNOSTICS_PERIOD_S
        self._diag_timer = self.create_timer(
            STARTUP_DIAGNOSTICS_PERIOD_S if self._diag_fast
            else self.values['diagnostics_period_s'],
            self.publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---- parameters ----
    def _check_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        """On-set callback: refuse the whole request if one value is not allowed (nothing is
        changed here; rclpy then keeps every old value)."""
        for prm in params:
            p = self._params.get(prm.name)
            if p is None:
                continue
            if p.read_only:
                return SetParametersResult(
                    successful=False, reason=f'{prm.name} is read-only (fixed at start-up)')
            reason = check_value(p, prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: Sequence[Parameter]) -> None:
        """Post-set callback: the values are set; take them into the node."""
        changed = {prm.name for prm in params if prm.name in self._params}
        for name in changed:
            self.values[name] = self.get_parameter(name).value
        self.apply_parameters(changed)

    def apply_parameters(self, changed: Set[str]) -> None:
        """Put the newly set parameters ``changed`` (names; ``self.values`` holds them) into
        effect: stamp limits, diagnostics period."""
        self.time.set_limits(self.values['max_stamp_age_s'], self.values['max_stamp_lead_s'])
        if 'diagnostics_period_s' in changed:
            self._diag_timer.timer_period_ns = round(self.values['diagnostics_period_s'] * 1e9)
            self._diag_timer.reset()

    # ---- validation ----
    def gate(self) -> m.StampGate:
        """A stamp gate for one subscription (on the sample grid in lock-step)."""
        return m.StampGate(self.time, self.dt_ns if self.lockstep else 0)

    def reject(self, topic: str, reason: str, t_ns: Optional[int] = None) -> None:
        """Count a dropped message; log the reason at most once per period per (topic, reason)."""
        n = self.counters.reject(topic, reason)
        key = (topic, reason)
        now = time.monotonic()
        last = self._last_log.get(key)
        if last is None or now - last >= self.values['reject_log_period_s']:
            self._last_log[key] = now
            stamp = '' if t_ns is None else f' stamped {t_ns / 1e9:.6f} s'
            self.get_logger().warning(
                f'dropped message on {topic}{stamp}: {reason} ({n} so far)')

    def sampled_publisher(self, topic: str) -> Any:
        """Publisher of a sampled ``JointState`` topic; its matched subscriber count is reported
        as ``matched/<topic>`` on /hfd/diagnostics."""
        pub = self.create_publisher(JointState, topic, m.WRITER_QOS)
        self._sampled_pubs.append((topic, pub))
        return pub

    def publish_diagnostics(self) -> None:
        """Publish the counters (and the matched subscribers of each publisher) on
        /hfd/diagnostics."""
        if self._diag_fast and self.counters.accepted:
            self._diag_fast = False
            self._diag_timer.timer_period_ns = round(self.values['diagnostics_period_s'] * 1e9)
            self._diag_timer.reset()
        status = self.counters.status(self.get_name())
        values = [(f'matched/{t}', p.get_subscription_count()) for t, p in self._sampled_pubs]
        values += self.diagnostic_values()
        status.values += [KeyValue(key=k, value=str(v)) for k, v in values]
        self._diag_pub.publish(diagnostic_array([status], self.get_clock().now().to_msg()))

    def diagnostic_values(self) -> List[Tuple[str, Any]]:
        """Node-specific ``(key, value)`` pairs added to the diagnostics status."""
        return []

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """``Node.create_subscription``; a sampled-topic subscription is remembered for the
        one-writer check of :meth:`receive`, and (raw, with a bus) joins the intra-process
        hand-off: ``callback`` then gets each co-located writer's sample from the bus once,
        and DDS samples of other writers as before."""
        bus = self.intra_process
        entry = None
        if bus is not None and qos_profile is m.SAMPLED_QOS and kwargs.get('raw'):
            entry = bus.subscription(self, callback)
            callback = entry.on_dds
        sub = super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        if entry is not None:
            bus.register(entry, sub)
        if qos_profile is m.SAMPLED_QOS:
            self._inputs[topic] = sub
            self._writer_count[topic] = sub.handle.get_publisher_count
        return sub

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        """``Node.create_publisher``; with a bus, a sampled-topic writer (``WRITER_QOS``) is a
        :class:`~hfd_control.nodes.intra_process.BusPublisher`."""
        pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        if self.intra_process is not None and qos_profile is m.WRITER_QOS:
            return self.intra_process.publisher(self, pub)
        return pub

    def destroy_node(self) -> None:
        """Leave the intra-process bus, then ``Node.destroy_node``."""
        if self.intra_process is not None:
            self.intra_process.leave(self)
        super().destroy_node()

    def sampled_input(self, topic: str, codec: Any,
                      on_sample: Callable[[int, Tuple[float, ...]], None]) -> Any:
        """Subscribe to the sampled ``JointState`` topic ``topic``: each message is checked by
        :meth:`receive` with its own stamp gate (:meth:`gate`), a good one is passed on as
        ``on_sample(t_ns, values)``."""
        # :meth:`receive` with its lookups bound once (the per-sample path of every node:
        # ~10 of these a sample on the hardware cycle); the same checks in the same order
        gate = self.gate()
        decode, check = codec.decode, gate.check
        accepted = self.counters.accepted
        writers: Callable[[], int] = int        # the subscription's, once it exists

        def callback(data: bytes) -> None:
            if writers() > 1:
                self.receive(topic, codec, gate, data)     # refused: foreign_writer
                return
            reason, t_ns, values = decode(data)
            reason = reason or check(t_ns)
            if reason:
                self.reject(topic, reason, t_ns)
                return
            n = accepted[topic] = accepted.get(topic, 0) + 1
            if n == 1 and self._wait_timer is not None:
                self.log_waiting(arrival=True)
            on_sample(t_ns, values)
        sub = self.create_subscription(JointState, topic, callback, m.SAMPLED_QOS, raw=True)
        writers = self._writer_count[topic]
        return sub

    def receive(self, topic: str, codec: Any, gate: 'm.StampGate', data: bytes):
        """Decode and check one message: ``(t_ns, values)``, or None after rejecting it
        (logged, counted) for its content, its stamp, or because its topic has more than one
        writer (``foreign_writer``: every sampled topic of the contract has exactly one; a
        sample of a second writer is seen while both are matched, 0.7 µs per check)."""
        writers = self._writer_count.get(topic)
        if writers is not None and writers() > 1:
            sub = self._inputs[topic]
            self.reject(topic, 'foreign_writer')
            if not self.counters.state.startswith('refusing'):
                self.counters.state = (f'refusing {topic}: {sub.get_publisher_count()} writers '
                                       f'(' + ', '.join(sorted(
                                           f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                                           for i in self.get_publishers_info_by_topic(topic)))
                                       + ')')
            return None
        reason, t_ns, values = codec.decode(data)
        reason = reason or gate.check(t_ns)
        if reason:
            self.reject(topic, reason, t_ns)
            return None
        self.count(topic)
        return t_ns, values

    def count(self, topic: str) -> None:
        """Count an accepted message."""
        acc = self.counters.accepted
        n = acc[topic] = acc.get(topic, 0) + 1
        if n == 1 and self._wait_timer is not None:
            self.log_waiting(arrival=True)

    _wait_timer: Any = None

    def log_startup(self, what: str, waiting: Optional[Callable[[], List[str]]] = None,
                    immediately: bool = True) -> None:
        """Log at INFO what the node is (``what``: its block; rate and topics are added), then
        what it waits for — at once and every :data:`WAIT_LOG_PERIOD_S` (steady clock) while
        it waits — and once that it runs. ``waiting()`` lists what is missing (default: the
        sampled inputs that have had no message yet); call :meth:`log_waiting` with
        ``arrival=True`` when that may have become empty. ``immediately=False``: the first
        "waiting for" line at the first tick (a subclass not yet constructed)."""
        outs = ', '.join(t for t, _ in self._sampled_pubs) or 'none'
        self.get_logger().info(
            f'{what}; {1e9 / self.dt_ns:g} Hz, {"lock-step" if self.lockstep else "free-running"}'
            f'; subscribes {", ".join(self._inputs) or "none"}; publishes {outs}')
        self._waiting = waiting or (lambda: [
            f'{t} ({sub.get_publisher_count()} publisher(s) matched, no message yet)'
            for t, sub in self._inputs.items() if not self.counters.accepted.get(t)])
        self._wait_timer = self.create_timer(WAIT_LOG_PERIOD_S, self.log_waiting,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        if immediately:
            self.log_waiting()

    def log_waiting(self, arrival: bool = False) -> None:
        """Timer tick (and start): log what is missing; ``arrival``: log only that the node
        runs, once nothing is missing."""
        if self._wait_timer is None:
            return
        missing = self._waiting()
        if missing:
            if not arrival:
                self.get_logger().info('waiting for ' + '; '.join(missing))
            return
        self.destroy_timer(self._wait_timer)
        self._wait_timer = None
        self.get_logger().info('running')


def spin_until_done(executor: Any, future: Future, step_s: float = 0.5) -> None:
    """Spin until ``future`` is done or the context shuts down (SIGINT).

    On the EventsExecutor of rclpy 7.1.6, ``spin()`` and ``spin_until_future_complete`` without a
    timeout did not run callbacks or return here; with a timeout they do.
    """
    context = executor.context
    while not future.done() and context.ok():
        executor.spin_until_future_complete(future, timeout_sec=step_s)


def spin_for(executor: Any, seconds: float) -> None:
    """Run callbacks for ``seconds`` [s] (wall).

    Use this, not ``spin_once``, on the EventsExecutor: in our runs ``spin_once`` lost messages
    (an event that stands for several queued messages took only one of them).
    """
    executor.spin_until_future_complete(Future(), timeout_sec=seconds)


def spin_forever(executor: Any, context: Any) -> None:
    """Spin until the context shuts down (SIGINT, SIGTERM)."""
    spin_until_done(executor, Future())


def module_of(cls: type) -> str:
    """The importable module of ``cls`` (its ``python -m`` name, also when it runs as
    ``__main__``)."""
    name = cls.__module__
    if name == '__main__':
        spec = getattr(sys.modules['__main__'], '__spec__', None)
        name = spec.name if spec is not None else name
    return name


def node_main(node_cls: Callable[..., Node], executable: str, summary: str,
              subscribes: Sequence[Tuple[str, str]], publishes: Sequence[Tuple[str, str]],
              args: Optional[List[str]] = None, run: Optional[Callable[[Node, Any], int]] = None
              ) -> int:
    """Jazzy ``main()`` idiom around an EventsExecutor; ``--help`` prints parameters and topics.

    ``run(node, executor)`` (optional) spins and returns the exit code; default: spin forever.
    """
    argv = list(sys.argv if args is None else args)
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    if '-h' in user_args or '--help' in user_args:
        print(help_text(executable, summary, COMMON + list(getattr(node_cls, 'PARAMS', [])),
                        subscribes, publishes, module_of(node_cls)))
        return 0
    if user_args:
        print(f'{executable}: unknown argument(s) {user_args}; see --help', file=sys.stderr)
        return 2
    from rclpy.experimental import EventsExecutor
    rclpy.init(args=argv)
    node = executor = None
    code = 0
    try:
        node = node_cls()
        executor = EventsExecutor()
        executor.add_node(node)
        if run is None:
            spin_forever(executor, node.context)
        else:
            code = run(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - report start-up errors as one clear line
        print(f'{executable}: {type(exc).__name__}: {exc}', file=sys.stderr)
        code = 1
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
