"""Time ownership as a component: what ``plant_sim`` and ``cia402_driver`` share.

Both publish ``/clock`` and ``/hfd/joint_states`` of sample k and take the ``/hfd/force_cmd`` of
the graph (docs/design_basis.md §4). Each holds one :class:`TimeOwner` as ``node.owner``
(composition: the nodes share no base class but :class:`~hfd_control.nodes.base.HfdNode`, so
the driver can be a managed node without a diamond of node classes). The owner makes the
node's endpoints of that contract and keeps the run's record:

* the start-up handshake: a steady-clock watchdog calls :meth:`TimeOwner.start` once the node's
  ``graph_missing()`` has been empty for ``settle_s``, or ends the run with what is missing
  after ``start_timeout_s``; :meth:`TimeOwner.start` refuses to begin when another graph
  shares the domain or ``/hfd/force_cmd`` has a writer that is not the allowed one;
* the command path: the one-writer guard (:mod:`.guard`), the optional HMAC check (:mod:`.auth`),
  decoding and :class:`CommandGate` (the stamp rule of the time owner, a
  :class:`~hfd_control.nodes.messages.StampGate` on its own clock ``k*dt``);
* while running, the watchdog calls the node's ``watch(now)`` (a stalled graph, a second
  writer); the node's ``finish(error)`` ends the run through :meth:`TimeOwner.end`:
  ``finished`` (a Future) completes with True, or with False and ``error`` set; ``wall_s`` is
  the wall time from sample 0 to the end.

What differs stays in the node (:class:`TimeOwnerPort`): how a sample is made (the ZOH model;
the CiA 402 cycle on the bus), what the graph must hold, what a running watchdog checks.
"""
import time
from typing import Any, Callable, List, Optional, Protocol, Tuple

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m
from hfd_control.core.choices import STATE_ALLOCATORS, PlanSource
from hfd_control.nodes.auth import authenticator
from hfd_control.nodes.guard import (DEFAULT_COMMAND_WRITER, DEFAULT_RESET_OPERATORS,
                                     CommandPathGuard)
from hfd_control.nodes.params import Param

#: The parameters of every time owner (a node adds its own, which must include
#: ``step_timeout_s``, ``extra_subscribers``, ``autostart`` and ``auth_key_file``).
TIME_OWNER_PARAMS = [
    Param('start_timeout_s', 60.0, 'stop with an error if the graph is not complete within '
          'this wall time [s]', lo=0.1, hi=3600.0),
    Param('settle_s', 0.3, 'the graph must be complete this long [s] before sample 0',
          lo=0.0, hi=60.0),
    Param('command_writer', DEFAULT_COMMAND_WRITER, 'node name (or /ns/name, fnmatch '
          'pattern) of the one allowed writer of /hfd/force_cmd; empty = the single writer '
          'present at start', read_only=True),
]


def state_readers(scenario) -> int:
    """Subscribers of ``/hfd/joint_states`` in the graph besides the controller: the optimal
    allocator reads the plant state of every sample (``core.optimal``: ``needs_state``)."""
    return 1 if scenario.allocator in STATE_ALLOCATORS else 0


def reference_readers(scenario) -> int:
    """Subscribers of ``/hfd/reference`` in the graph besides the controller: the optimal
    allocator without a plan (``allocator.optimal.plan: hold``) reads ``r[k]`` of every sample
    (``core.optimal``: ``needs_reference``)."""
    optimal = getattr(scenario, 'optimal', None)      # an lti plant's scenario has none
    return 1 if (getattr(scenario, 'allocator', None) in STATE_ALLOCATORS and optimal is not None
                 and optimal.plan == PlanSource.HOLD) else 0


class CommandGate:
    """Stamp check of ``/hfd/force_cmd`` at the time owner, whose clock is the sample ``k`` it
    published last: a command stamped ``t`` is

    * ``future`` if ``t > k*dt`` (its sample was not published),
    * ``stale`` if ``t < k*dt − max_age`` (lock-step: ``max_age = 0``, only the command of
      sample k is taken; free-running: the command watchdog's age),
    * ``out_of_order`` (``ordered``) if ``t`` is not later than the last command taken,

    and before the first sample ``future``, after the last ``stale``. It is a
    :class:`~hfd_control.nodes.messages.StampGate` whose node time is set to ``k*dt``.
    """

    __slots__ = ('_time', '_gate', 'ordered')

    def __init__(self, max_age_ns: int = 0, ordered: bool = True) -> None:
        self._time = m.NodeTime(0.0, 0.0)
        self._time.max_age_ns = int(max_age_ns)
        self._gate = m.StampGate(self._time)
        self.ordered = ordered

    @property
    def last_ns(self) -> Optional[int]:
        """Stamp of the last command taken [ns] (None: none yet)."""
        return self._gate.last_ns

    def check(self, t_ns: int, now_ns: Optional[int], done: bool = False) -> Optional[str]:
        """Reason to drop a command stamped ``t_ns`` while the owner is at ``now_ns`` = k*dt
        [ns] (None: not running; ``done``: the run is over), or None (then it is taken)."""
        if now_ns is None:
            return 'stale' if done else 'future'
        self._time.now_ns = now_ns
        if not self.ordered:
            self._gate.last_ns = None
        return self._gate.check(t_ns)


class TimeOwnerPort(Protocol):
    """What a :class:`TimeOwner` needs of the node that holds it (an ``HfdNode``)."""

    def graph_missing(self) -> List[str]:
        """What the graph still lacks before sample 0 (empty when complete)."""

    def begin(self) -> None:
        """Start sample 0 (the graph is complete and the writer checked)."""

    def watch(self, now: float) -> None:
        """The running watchdog's check at steady time ``now`` [s]."""

    def finish(self, error: Optional[str]) -> None:
        """End the run (it calls :meth:`TimeOwner.end`)."""

    def publish_diagnostics(self) -> None:
        """The node's status on /hfd/diagnostics."""


class TimeOwner:
    """The time owner of ``node`` (see the module): its ``/clock`` and ``/hfd/joint_states``
    publishers, its ``/hfd/force_cmd`` subscription (``on_command(data)``: the node's
    callback, raw CDR bytes), the writer guard, the watchdog timer (``watchdog_period_s``
    [s], steady clock) and the run's record. ``name`` is the executable's name (the start-up
    line). The node sets :attr:`command_gate` (its stamp rule) and, for another plant,
    :attr:`command_codec`. It is also the driver's
    :class:`~hfd_control.cia402.driver_run.RunRecord` (``k``, ``running``, :meth:`active`,
    :meth:`running_from_here`, :meth:`last_command_ns`)."""

    def __init__(self, node: Any, name: str, on_command: Callable[[bytes], None],
                 watchdog_period_s: float = 0.05) -> None:
        v = node.values
        self.node: Any = node              # an HfdNode, and a TimeOwnerPort
        self.n_steps = int(node.scenario.n_steps)
        self.dt_ns = node.dt_ns
        self.auth = authenticator(v['auth_key_file'])
        self._clock_codec = m.ClockCodec()
        self.command_codec = m.FORCE      # the command's channels (another plant sets its own)
        self.command_gate = CommandGate()
        self.pub_clock = node.create_publisher(Clock, m.TOPIC_CLOCK, m.WRITER_QOS)
        self.pub_js = node.sampled_publisher(m.TOPIC_JOINT_STATES)
        self.sub_cmd = node.create_subscription(JointState, m.TOPIC_FORCE_CMD, on_command,
                                                m.SAMPLED_QOS, raw=True)
        self.guard = CommandPathGuard(node, self.sub_cmd, v['command_writer'],
                                      v.get('reset_operators', DEFAULT_RESET_OPERATORS))
        self.k = 0
        self.running = False
        self.error: Optional[str] = None
        self.finished = Future()
        self.t_start = self.t_end = 0.0
        self.cpu_start = self.cpu_end = 0.0     # process CPU time at sample 0 / the end [s]
        self._progress = time.monotonic()      # wall time of the last valid command [s]
        self.watchdog_ticks = 0
        self._ready_since: Optional[float] = None
        self.created = time.monotonic()         # start_timeout_s counts from here [s]
        self._watchdog = node.create_timer(watchdog_period_s, self._on_watchdog,
                                           clock=RosClock(clock_type=ClockType.STEADY_TIME))
        node.counters.state = 'waiting for the graph'
        node.log_startup(f'{name}: owns time, {self.n_steps} samples',
                         lambda: [] if self.running else node.graph_missing(),
                         immediately=False)

    # ---- start-up ----
    def own_endpoints_missing(self, readers: int, clock: bool = True) -> List[str]:
        """The owner's own endpoints not matched yet: a writer of ``/hfd/force_cmd`` (and its
        node name), the readers of ``/hfd/joint_states`` (the controller, ``readers`` more,
        e.g. the optimal allocator: :func:`state_readers`, and ``extra_subscribers``) and,
        with ``clock``, one of ``/clock``."""
        missing = []
        need = 1 + readers + self.node.values['extra_subscribers']
        if self.pub_js.get_subscription_count() < need:
            missing.append(f'{need} subscriber(s) of {m.TOPIC_JOINT_STATES} (matched)')
        if clock and self.pub_clock.get_subscription_count() < 1:
            missing.append(f'a subscriber of {m.TOPIC_CLOCK} (matched)')
        if self.sub_cmd.get_publisher_count() < 1:
            missing.append(f'a publisher of {m.TOPIC_FORCE_CMD} (matched)')
        elif self.guard.writer_unidentified():
            missing.append(f'the node name of the {m.TOPIC_FORCE_CMD} writer (discovery)')
        return missing

    def startup_tick(self, now: float) -> None:
        """Call :meth:`start` once the node's ``graph_missing()`` has been empty for
        ``settle_s``; after ``start_timeout_s`` with something missing, end the run with what
        is missing. ``now`` is steady time [s]."""
        node = self.node
        missing = node.graph_missing()
        if missing:
            self._ready_since = None
            if now - self.created > node.values['start_timeout_s']:
                node.finish(f'{node.get_name()}: the graph was not complete after '
                            f'{node.values["start_timeout_s"]} s; missing: ' + '; '.join(missing))
        elif self._ready_since is None:
            self._ready_since = now
        elif now - self._ready_since >= node.values['settle_s']:
            self.start()

    def start(self) -> None:
        """Begin the run (the node's ``begin()``: sample 0), unless another graph shares the
        domain or ``/hfd/force_cmd`` has a writer that is not the expected one."""
        problem = self.guard.other_graph((m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES)) \
            or self.guard.writer_problem()
        if problem:
            self.node.finish(f'{self.node.get_name()}: refusing to start: {problem}')
            return
        self.node.begin()

    def running_from_here(self) -> None:
        """Mark the start of the run: running, wall clock of sample 0."""
        self.running = True
        self.node.counters.state = 'running'
        self.node.log_waiting(arrival=True)
        self.t_start = time.perf_counter()
        self.cpu_start = time.process_time()
        self._progress = time.monotonic()

    def active(self) -> bool:
        """Running, and the ROS context is up."""
        return self.running and self.node.context.ok()

    def last_command_ns(self) -> Optional[int]:
        """Stamp of the last command taken [ns] (None: none yet)."""
        return self.command_gate.last_ns

    def publish_clock(self, t_ns: int) -> None:
        """``/clock`` at ``t_ns`` [ns]."""
        self.pub_clock.publish(self._clock_codec.encode(t_ns))

    def send(self, publish: Callable[[Any], None], msg: Any) -> None:
        """``publish(msg)``; dropped when a signal shut the context down meanwhile (a queued
        cycle or diagnostics tick after SIGINT/SIGTERM)."""
        try:
            publish(msg)
        except Exception:  # noqa: BLE001 - the context went down between check and publish
            if self.node.context.ok():
                raise

    # ---- the command ----
    def check_command(self, data: bytes) -> Tuple[Optional[str], Optional[int], Tuple[float, ...]]:
        """``(reason, t_ns, u)`` of one ``/hfd/force_cmd`` message (its writer already passed the
        guard): ``unauthenticated`` (HMAC on), a content reason of
        :data:`~hfd_control.nodes.messages.REASONS`, the :class:`CommandGate`'s stamp reason at
        the current sample, or None (then ``u`` = ``(u1, u2)`` [N] of sample ``t_ns``)."""
        if self.auth is not None:
            plain = self.auth.verify(data)
            if plain is None:
                return 'unauthenticated', None, ()
            data = plain
        reason, t_ns, u = self.command_codec.decode(data)
        if reason is None:
            reason = self.command_gate.check(
                t_ns, self.k * self.dt_ns if self.running else None, self.finished.done())
        if reason is None:
            self._progress = time.monotonic()
        return reason, t_ns, u

    def writer_problem_text(self) -> str:
        """Why the writer of ``/hfd/force_cmd`` is refused (the guard's reason, or the number
        of writers)."""
        return self.guard.writer_problem() or (
            f'{self.sub_cmd.get_publisher_count()} writers of {m.TOPIC_FORCE_CMD}')

    # ---- watchdog and the end ----
    def _on_watchdog(self) -> None:
        node = self.node
        if not node.context.ok():
            return                      # a signal: the node is being destroyed
        now = time.monotonic()
        self.watchdog_ticks += 1
        if self.running:
            node.watch(now)
            return
        if self.finished.done() or not node.values['autostart']:
            return
        self.startup_tick(now)

    def since_command_s(self, now: float) -> float:
        """Wall time [s] since the last valid command (or sample 0)."""
        return now - self._progress

    def end(self, error: Optional[str]) -> None:
        """End the run: ``finished`` completes with ``error is None``; the error is logged."""
        node = self.node
        self.running = False
        self.t_end = time.perf_counter()
        self.cpu_end = time.process_time()
        self.error = error
        node.counters.state = 'failed: ' + error if error else 'done'
        self._watchdog.cancel()
        if error:
            node.get_logger().error(error)
        node.publish_diagnostics()
        if not self.finished.done():
            self.finished.set_result(error is None)

    def diagnostics(self) -> List[Tuple[str, Any]]:
        """The sample, the run length, refused foreign samples and the authentication."""
        return [('sample', self.k), ('n_steps', self.n_steps),
                ('foreign_samples', self.guard.foreign_samples),
                ('authentication', 'on' if self.auth is not None else 'off')]

    @property
    def wall_s(self) -> float:
        """Wall time from sample 0 to the end [s]."""
        end = self.t_end if not self.running else time.perf_counter()
        return end - self.t_start

    @property
    def cpu_s(self) -> float:
        """CPU time of the whole process (every thread) from sample 0 to the end [s]: on a
        shared machine a steadier measure of the graph's cost than :attr:`wall_s`."""
        end = self.cpu_end if not self.running else time.process_time()
        return end - self.cpu_start
