"""Intra-process hand-off of the sampled topics between nodes that share one executor.

In one process, a DDS hop between two rclpy nodes costs ~25 µs on the ``EventsExecutor`` and
~225 µs on the ``SingleThreadedExecutor`` (SPEC §4): the writer's ``publish``, Fast DDS's
delivery, the executor's wake-up and ``take``. Three such hops per sample make the critical path
of the lock-step graph, and the 1 kHz hardware cycle. :class:`IntraProcessBus` is the rclpy
counterpart of rclcpp's intra-process communication, for serialized (``raw=True``) messages:

* a publisher of a node on the bus (:class:`BusPublisher`) hands each sample (its CDR bytes) to
  the callback of every co-located subscription of the topic, in publish order, from the
  executor's thread: one FIFO per bus, drained in one executor callback (a zero-period timer
  of one member node, :meth:`IntraProcessBus.drain`), up to :attr:`~IntraProcessBus.budget_s`
  of wall time at a go so that timers and DDS callbacks of the process still run;
* the DDS copy goes out only when the topic has a reader that is not on the bus (another
  process, ``ros2 topic echo``, a node of another ``Context``): the writer publishes to DDS when
  its matched subscriptions outnumber the co-located ones, as rclcpp does
  (``get_subscription_count() > get_intra_process_subscription_count()``);
* every co-located subscription keeps its DDS subscription, so discovery, ``matched/<topic>``,
  ``get_publisher_count()`` (the one-writer check) and a foreign writer's samples are what they
  are without the bus; when a DDS copy did go out, the co-located subscription drops it: the
  writer notes each copy in the subscription's :attr:`BusSubscription.copies` and the DDS
  callback drops a sample whose bytes are one of them (de-duplication: every sample reaches
  every subscriber exactly once).

The node-level semantics stay: each node's callback decodes and checks what it receives (names,
lengths, finite values, stamps, the one-writer rule) whether it came from the bus or from DDS.
Only nodes built with the same bus and spun by one executor (one thread) may share it; the
in-process runner (:mod:`hfd_sim.inprocess`) builds one per graph. A process with one node per
process (``--processes``, ``ros2 run``) has no bus and uses DDS as before.
"""
import threading
from collections import deque
from time import perf_counter
from typing import Any, Callable, Deque, Dict, List, Tuple

get_ident = threading.get_ident

#: Wall time one drain may take before it yields to the executor [s].
DRAIN_BUDGET_S = 0.005
#: While the chain runs on the cycle thread (:meth:`IntraProcessBus.inline_here`), what that
#: thread publishes for the other subscriptions (the recorder) is drained by the executor every
#: this often [s], by a timer: the cycle thread never wakes the executor (a cross-thread
#: ``create_task`` cost it ~22 µs of CPU, and the drain it woke competed for the interpreter
#: lock during the cycle, several times a sample).
INLINE_SWEEP_PERIOD_S = 0.005
#: DDS copies noted per co-located subscription (bounded: a subscription whose DDS reader never
#: receives them, e.g. not matched yet, cannot make the list grow).
MAX_COPIES = 1000


class BusSubscription:
    """A co-located subscription: its callback (bytes -> None), its DDS subscription, and the
    DDS copies of bus samples still to be dropped (:attr:`copies`)."""

    __slots__ = ('topic', 'callback', 'node', 'dds', 'copies', 'closed', 'dropped_copies',
                 '_tally', 'inline')

    def __init__(self, callback: Callable[[bytes], None], node: Any,
                 tally: Dict[str, int]) -> None:
        self.topic = ''
        self.callback = callback
        self.node = node
        self.dds: Any = None
        self.copies: Deque[bytes] = deque(maxlen=MAX_COPIES)
        self.closed = False
        self.dropped_copies = 0     # DDS copies of bus samples dropped
        self._tally = tally         # the bus's per-topic count of them
        #: delivered on the cycle thread by :meth:`IntraProcessBus.run_inline` when published
        #: there (a node of the control chain: ``CHAIN_NODE``); else by the executor's drain
        self.inline = bool(getattr(node, 'CHAIN_NODE', False))

    def on_dds(self, data: bytes) -> None:
        """A sample from DDS: dropped if it is the copy of one the bus delivered, else passed
        on (a writer that is not on the bus: another process, or a foreign writer)."""
        copies = self.copies
        if copies:
            try:
                i = copies.index(data)
            except ValueError:
                i = -1
            if i >= 0:
                for _ in range(i + 1):     # earlier copies never came (reader not matched)
                    copies.popleft()
                self.dropped_copies += 1
                self._tally[self.topic] = self._tally.get(self.topic, 0) + 1
                return
        if not self.closed:
            self.callback(data)


class BusPublisher:
    """A publisher of a node on the bus: ``publish(bytes)`` hands the sample to the co-located
    subscriptions and, if the topic has other readers, to DDS. Every other attribute is the
    rclpy publisher's (``get_subscription_count()`` counts DDS matches, co-located ones too)."""

    __slots__ = ('dds', 'topic', 'closed', '_bus', '_local', '_dds_publish', '_dds_count',
                 'dds_samples')

    def __init__(self, bus: 'IntraProcessBus', dds: Any, topic: str) -> None:
        self.dds = dds
        self.topic = topic
        self.closed = False         # its node left the bus: plain rclpy publisher from here
        self._bus = bus
        self._local: List[BusSubscription] = bus.subscriptions(topic)
        # the handle's methods: rclpy's wrappers add ``with handle`` (0.8 µs a call)
        self._dds_publish = dds.handle.publish_raw
        self._dds_count = dds.handle.get_subscription_count
        self.dds_samples = 0        # samples also published to DDS

    def publish(self, data: bytes) -> None:
        """Send ``data`` (serialized message) to every reader once."""
        if self.closed:
            self.dds.publish(data)
            return
        local = self._local
        if local:                                   # IntraProcessBus.post, inline
            bus = self._bus
            if bus._inline_ident is not None and get_ident() == bus._inline_ident:
                # on the cycle thread: the chain's subscriptions run in this thread's
                # run_inline(), the others (recorder) on the executor, swept by its timer
                inline, queue = bus._inline.append, bus._queue.append
                for sub in local:
                    if sub.inline:
                        inline((sub.callback, data))
                    else:
                        queue((sub.callback, data, False))
            else:
                append = bus._queue.append
                for sub in local:
                    append((sub.callback, data, sub.inline))
                if not bus._draining:
                    bus._wake()
        if self._dds_count() > len(local):
            for sub in local:
                sub.copies.append(data)
            self.dds_samples += 1
            tally = self._bus.dds_published
            tally[self.topic] = tally.get(self.topic, 0) + 1
            self._dds_publish(data)

    def get_subscription_count(self) -> int:
        """Matched DDS subscriptions (co-located ones included, as without the bus)."""
        if self.closed:
            return self.dds.get_subscription_count()
        return self._dds_count()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.dds, name)


class IntraProcessBus:
    """The hand-off of one process's co-located nodes (see the module).

    ``budget_s``: wall time one drain may take before it yields to the executor [s].
    """

    def __init__(self, budget_s: float = DRAIN_BUDGET_S) -> None:
        if not budget_s > 0.0:
            raise ValueError(f'drain budget must be > 0 s, got {budget_s!r}')
        self.budget_s = float(budget_s)
        #: (callback, data, chain): ``chain`` callbacks run under :attr:`lock`
        self._queue: Deque[Tuple[Callable[[bytes], None], bytes, bool]] = deque()
        self._subs: Dict[str, List[BusSubscription]] = {}
        self._pubs: List[Tuple[Any, BusPublisher]] = []     # (node, publisher)
        self._nodes: List[Any] = []
        self._timer: Any = None
        self._sweep_timer: Any = None   # drains while the chain runs inline (inline_here)
        self._timer_node: Any = None
        self._executor: Any = None
        self._scheduled = False     # a drain task is queued on the executor
        self._draining = False
        self.drains = 0             # executor callbacks that drained the queue
        self.dds_published: Dict[str, int] = {}    # topic -> samples also sent to DDS
        #: the cycle thread that delivers the chain's samples itself (:meth:`inline_here`)
        self._inline_ident = None
        self._inline: Deque[Tuple[Callable[[bytes], None], bytes]] = deque()
        #: held while a chain callback runs (executor drain or :meth:`run_inline`): the chain's
        #: callbacks never run on two threads at once (the others, the recorder's, run on the
        #: executor only and do not take it: the cycle thread never waits for a bag write)
        self.lock = threading.Lock()
        self.copies_dropped: Dict[str, int] = {}   # topic -> their copies dropped here

    # ---- membership ----
    def join(self, node: Any) -> None:
        """Add ``node`` (it must be spun by the same executor as the other members)."""
        if node not in self._nodes:
            self._nodes.append(node)
        if self._timer is None:
            self._make_timer(node)

    def leave(self, node: Any) -> None:
        """Remove ``node``: its subscriptions get nothing more from the bus (samples already
        queued for them are dropped); the drain timer moves to another member."""
        gone = set()
        for subs in self._subs.values():
            for sub in [s for s in subs if s.node is node]:
                sub.closed = True
                subs.remove(sub)
                gone.add(id(sub.callback))
        if gone:        # what is queued for them is dropped
            kept = [e for e in self._queue if id(e[0]) not in gone]
            self._queue.clear()
            self._queue.extend(kept)
        for owner, pub in self._pubs:
            if owner is node:
                pub.closed = True
        self._pubs = [(o, p) for o, p in self._pubs if o is not node]
        if node in self._nodes:
            self._nodes.remove(node)
        if self._timer_node is node:
            timers = (self._timer, self._sweep_timer)
            sweeping = self._sweep_timer is not None and not self._sweep_timer.is_canceled()
            self._timer = self._sweep_timer = self._timer_node = None
            for timer in timers:
                try:
                    node.destroy_timer(timer)
                except Exception:  # noqa: BLE001 - the node may be half destroyed already
                    pass
            if self._nodes:
                self._make_timer(self._nodes[0])
                if sweeping:
                    self._sweep_timer.reset()
                if self._queue:
                    self._wake()

    def use_executor(self, executor: Any) -> None:
        """Wake the drain with ``executor.create_task`` (the executor that spins the members):
        from the executor's own thread the drain then runs right after the current callback,
        with no thread hop (the timer's wake-up goes through the EventsExecutor's timer thread:
        ~0.2 ms p50 at 1 kHz on a loaded machine). Without it the zero-period timer wakes it."""
        self._executor = executor

    def _make_timer(self, node: Any) -> None:
        # a zero-period timer, cancelled: reset() = "run drain() once, soon" (on the
        # EventsExecutor ~3.4 µs a round trip; repeated resets before it ran coalesce)
        self._timer = node.create_timer(0.0, self.drain)
        self._timer.cancel()
        from rclpy.clock import Clock, ClockType
        self._sweep_timer = node.create_timer(INLINE_SWEEP_PERIOD_S, self._sweep,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._sweep_timer.cancel()
        self._timer_node = node

    def subscriptions(self, topic: str) -> List[BusSubscription]:
        """The co-located subscriptions of ``topic`` (the live list the publishers use)."""
        return self._subs.setdefault(topic, [])

    def subscription(self, node: Any, callback: Callable[[bytes], None]) -> BusSubscription:
        """A co-located subscription of ``node`` with ``callback`` (bytes -> None): create the
        DDS subscription with its :meth:`BusSubscription.on_dds` as callback, then
        :meth:`register` it."""
        self.join(node)
        return BusSubscription(callback, node, self.copies_dropped)

    def register(self, sub: BusSubscription, dds: Any) -> BusSubscription:
        """``sub`` gets the samples of its DDS subscription's topic (resolved, remapped)."""
        sub.dds = dds
        sub.topic = dds.topic_name
        self.subscriptions(sub.topic).append(sub)
        return sub

    def publisher(self, node: Any, dds: Any) -> BusPublisher:
        """Wrap ``node``'s rclpy publisher ``dds`` (its resolved topic)."""
        self.join(node)
        pub = BusPublisher(self, dds, dds.topic_name)
        self._pubs.append((node, pub))
        return pub

    # ---- the hand-off ----
    def post(self, subs: List[BusSubscription], data: bytes) -> None:
        """Queue ``data`` for each of ``subs``; wake the drain unless it is running."""
        append = self._queue.append
        for sub in subs:
            append((sub.callback, data, sub.inline))
        if not self._draining:
            self._wake()

    def _wake(self) -> None:
        if self._executor is not None:
            if not self._scheduled:
                self._scheduled = True
                self._executor.create_task(self.drain)
        elif self._timer is not None:
            self._timer.reset()

    def drain(self) -> None:
        """Executor callback: deliver the queued samples in order (a callback's own publishes
        are queued behind), for at most :attr:`budget_s`; re-arm if some are left."""
        self._scheduled = False
        timer = self._timer
        if timer is not None:
            timer.cancel()
        if self._draining:
            return
        self._draining = True
        self.drains += 1
        queue = self._queue
        popleft = queue.popleft
        end = perf_counter() + self.budget_s
        lock = self.lock
        try:
            while queue:
                callback, data, chain = popleft()
                if chain:
                    with lock:      # one chain callback at a time: run_inline waits one at most
                        callback(data)
                else:
                    callback(data)
                if perf_counter() > end:
                    break
        finally:
            self._draining = False
            if queue:
                self._wake()

    # ---- the chain stepped on the hardware cycle's thread (ros2_control's update) ----
    def inline_here(self) -> None:
        """From now on, a sample published on *this* thread (the driver's cycle thread) to a
        subscription of a control-chain node (``CHAIN_NODE``) is delivered by
        :meth:`run_inline` on this thread, synchronously, not by the executor: read ->
        update -> write in one loop, no thread hop and no interpreter-lock ping-pong on the
        critical path. Other subscriptions (the recorder) and samples published on other
        threads go through the executor's drain as before. :meth:`inline_off` ends it."""
        self._inline_ident = threading.get_ident()
        if self._sweep_timer is not None:
            self._sweep_timer.reset()

    def inline_off(self) -> None:
        self._inline_ident = None
        if self._sweep_timer is not None:
            self._sweep_timer.cancel()
        queue, inline = self._queue, self._inline
        if inline:                  # whatever was left goes to the executor
            queue.extend((cb, data, True) for cb, data in inline)
            inline.clear()
        if queue:
            self._wake()

    def _sweep(self) -> None:
        """Timer callback while the chain runs inline: drain what the cycle thread queued."""
        if self._queue:
            self.drain()

    def run_inline(self) -> int:
        """Deliver the samples published on the cycle thread to the chain, in order, a
        callback's own publishes behind (the whole chain of one sample). Returns how many."""
        inline = self._inline
        popleft = inline.popleft
        n = 0
        with self.lock:
            while inline:
                callback, data = popleft()
                callback(data)
                n += 1
        return n

    def pending(self) -> int:
        """Samples queued and not yet delivered."""
        return len(self._queue)

    def stats(self) -> Dict[str, Any]:
        """Drains so far; per topic the samples also sent to DDS and the copies of them that
        co-located subscriptions dropped (both 0 without a reader elsewhere)."""
        return {'drains': self.drains, 'dds_published': dict(self.dds_published),
                'copies_dropped': dict(self.copies_dropped)}
