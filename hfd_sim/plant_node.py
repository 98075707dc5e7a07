"""Two-mass plant simulator node: owns simulated time and advances in lock-step.

For sample k it publishes ``/clock`` = k*dt, ``/hfd/joint_states`` (z[k]) and ``/hfd/disturbance``
(d[k]), then waits for ``/hfd/force_cmd`` stamped k; only then does it integrate to k+1 (ZOH) and
publish sample k+1 (the PX4 lockstep pattern, SPEC §4). A command with any other stamp is dropped
and counted. Nothing drives the simulation but the arrival of the command; the two wall-clock
timers only wait for the graph at start-up and stop the run with a clear error if the command
does not come within ``step_timeout_s`` (a node died) instead of hanging.
"""
import time
from typing import Any, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hfd_control.contract import EXTRA_TOPICS, GRAPH_MATCHES, GRAPH_NODES, GRAPH_TOPICS
from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import authenticator
from hfd_control.nodes.base import HfdNode, node_main, spin_until_done
from hfd_control.nodes.diagnostics import parse_counts
from hfd_control.nodes.guard import DEFAULT_COMMAND_WRITER, CommandPathGuard
from hfd_control.nodes.params import Param

SUMMARY = ('Two-mass plant simulator (thesis eq. 2.9-2.11, ZOH at the scenario rate) owning '
           'simulated time: publishes /clock, /hfd/joint_states and /hfd/disturbance of sample k '
           'and integrates to k+1 only when /hfd/force_cmd stamped k has arrived. Waits for the '
           'whole graph before sample 0; stops with an error naming the missing topic if a '
           'command does not come within step_timeout_s. Exits when the scenario is done.')
SUBSCRIBES = m.topic_docs(m.TOPIC_FORCE_CMD)
PUBLISHES = m.topic_docs(m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES, m.TOPIC_DISTURBANCE,
                         m.TOPIC_DIAGNOSTICS)


def state_readers(scenario) -> int:
    """Subscribers of ``/hfd/joint_states`` in the graph besides the controller: the
    optimal allocator reads the plant state of every sample."""
    return 1 if scenario.allocator == 'optimal' else 0


class PlantSimNode(HfdNode):
    """Lock-step owner of simulated time. ``finished`` completes with ``True`` when the scenario
    is done, or with ``False`` and :attr:`error` set when the run had to stop."""

    PARAMS = [
        Param('step_timeout_s', 5.0, 'stop with an error if the force command of a sample does '
              'not arrive within this wall time [s]', lo=0.01, hi=3600.0),
        Param('start_timeout_s', 60.0, 'stop with an error if the graph is not complete within '
              'this wall time [s]', lo=0.1, hi=3600.0),
        Param('settle_s', 0.3, 'the graph must be complete this long [s] before sample 0',
              lo=0.0, hi=60.0),
        Param('extra_subscribers', 0, 'additional subscribers (recorder, probe) of '
              '/hfd/joint_states, reference, force_cmd and proxy to wait for', lo=0, hi=100,
              read_only=True),
        Param('autostart', True, 'start sample 0 by itself once the graph is complete',
              read_only=True),
        Param('command_writer', DEFAULT_COMMAND_WRITER, 'node name (or /ns/name, fnmatch '
              'pattern) of the one allowed writer of /hfd/force_cmd; empty = the single writer '
              'present at start', read_only=True),
        Param('auth_key_file', '', 'shared HMAC key file (mode 0600): take only signed force '
              'commands; empty = off', read_only=True),
    ]

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('plant_sim', loop=loop, **kwargs)
        self.plant = self.loop.plant
        self.n_steps = int(self.scenario.n_steps)
        self._d: List[float] = [float(x) for x in self.loop.disturbance[:self.n_steps]]
        self._clock_codec = m.ClockCodec()
        self._pub_clock = self.create_publisher(Clock, m.TOPIC_CLOCK, m.WRITER_QOS)
        self._pub_js = self.sampled_publisher(m.TOPIC_JOINT_STATES)
        self._pub_d = self.sampled_publisher(m.TOPIC_DISTURBANCE)
        self._peers: Dict[str, Dict[str, int]] = {}
        self.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diagnostics,
                                 m.DIAGNOSTICS_QOS)
        self._sub = self.create_subscription(JointState, m.TOPIC_FORCE_CMD, self._on_force_cmd,
                                             m.SAMPLED_QOS, raw=True)
        self.guard = CommandPathGuard(self, self._sub, self.values['command_writer'])
        self._auth = authenticator(self.values['auth_key_file'])
        self.k = 0
        self._k_ns = 0
        self.running = False
        self.error: Optional[str] = None
        self.finished = Future()
        self.t_start = self.t_end = 0.0
        self._progress = time.monotonic()
        self.init_startup()
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self.create_timer(0.05, self._on_watchdog, clock=steady)
        self.counters.state = 'waiting for the graph'

    # ---- start-up ----
    def graph_missing(self) -> List[str]:
        """What the lock-step graph still lacks (empty when complete)."""
        extra = self.values['extra_subscribers']
        missing = []
        # the optimal allocator reads the joint states too (core.optimal: needs_state)
        readers = state_readers(self.loop.scenario)
        for topic, n_pub, n_sub, who in GRAPH_TOPICS:
            extra_here = extra if topic in EXTRA_TOPICS else 0
            if topic == m.TOPIC_JOINT_STATES:
                n_sub += readers
            if self.count_publishers(topic) < n_pub:
                missing.append(f'a publisher of {topic} ({who})')
            if self.count_subscribers(topic) < n_sub + extra_here:
                missing.append(f'{n_sub + extra_here} subscriber(s) of {topic} ({who})')
        if self._pub_js.get_subscription_count() < 1 + readers + extra:
            missing.append(f'matched subscriber(s) of {m.TOPIC_JOINT_STATES}')
        if self._pub_clock.get_subscription_count() < 1:
            missing.append(f'matched subscriber of {m.TOPIC_CLOCK}')
        if self._sub.get_publisher_count() < 1:
            missing.append(f'matched publisher of {m.TOPIC_FORCE_CMD}')
        elif self.guard.writer_unidentified():
            missing.append(f'the node name of the {m.TOPIC_FORCE_CMD} writer (discovery)')
        for name, wants in GRAPH_MATCHES.items():
            status = self._peers.get(name, {})
            for topic, n, plus_extra in wants:
                need = n + (extra if plus_extra else 0)
                if int(status.get(f'matched/{topic}', 0)) < need:
                    missing.append(f'{name[4:]} reporting {need} matched subscriber(s) of {topic}')
        return missing

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.running:
            return
        for st in msg.status:
            if st.name in GRAPH_MATCHES:
                counts, bad = parse_counts(st)      # a foreign 'lots' is counted, not raised
                self._peers[st.name] = counts
                if bad:
                    self.counters.reject(m.TOPIC_DIAGNOSTICS, 'malformed')

    def start(self) -> None:
        """Publish sample 0 (the graph must be complete), unless another graph shares the
        domain or /hfd/force_cmd has a writer that is not the expected one."""
        problem = self.guard.other_graph((m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES)) \
            or self.guard.writer_problem()
        if problem:
            self._finish(f'plant_sim: refusing to start: {problem}')
            return
        self.running = True
        self.counters.state = 'running'
        self.t_start = time.perf_counter()
        self._progress = time.monotonic()
        self._publish_sample()

    def _publish_sample(self) -> None:
        t_ns = self._k_ns
        self._pub_clock.publish(self._clock_codec.encode(t_ns))
        self._pub_js.publish(m.JOINT_STATES.encode(t_ns, *self.plant.output()))
        if self._pub_d.get_subscription_count():
            self._pub_d.publish(m.DISTURBANCE.encode(t_ns, self._d[self.k]))

    # ---- lock-step ----
    def _on_force_cmd(self, data: bytes) -> None:
        if not self.guard.sample_ok():
            self.reject(m.TOPIC_FORCE_CMD, 'foreign_writer')
            if self.running:
                self._refuse_writer()
            return
        if self._auth is not None:
            plain = self._auth.verify(data)
            if plain is None:
                self.reject(m.TOPIC_FORCE_CMD, 'unauthenticated')
                return
            data = plain
        reason, t_ns, u = m.FORCE.decode(data)
        if not reason and self.running:
            if t_ns < self._k_ns:
                reason = 'stale'
            elif t_ns > self._k_ns:
                reason = 'future'
        elif not reason:
            reason = 'stale' if self.finished.done() else 'future'
        if reason:
            self.reject(m.TOPIC_FORCE_CMD, reason, t_ns)
            return
        self.count(m.TOPIC_FORCE_CMD)
        k = self.k
        self.plant.update(u[0], u[1], self._d[k])
        k += 1
        self.k = k
        self._k_ns = k * self.dt_ns
        self._progress = time.monotonic()
        if k >= self.n_steps:
            self._finish(None)
        else:
            self._publish_sample()

    def _finish(self, error: Optional[str]) -> None:
        self.running = False
        self.t_end = time.perf_counter()
        self.error = error
        self.counters.state = 'failed: ' + error if error else 'done'
        self._watchdog.cancel()
        self.publish_diagnostics()
        if error:
            self.get_logger().error(error)
        if not self.finished.done():
            self.finished.set_result(error is None)

    def _refuse_writer(self) -> None:
        problem = self.guard.writer_problem() or (
            f'{self._sub.get_publisher_count()} writers of {m.TOPIC_FORCE_CMD}')
        self._finish(f'plant_sim: refused {m.TOPIC_FORCE_CMD} at sample {self.k}: {problem}; '
                     f'stopping the simulation (no command of another writer was applied)')

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        if self.running:
            if self.guard.writer_problem():
                self._refuse_writer()
            elif now - self._progress > self.values['step_timeout_s']:
                self._finish(self._timeout_message())
            return
        if self.finished.done() or not self.values['autostart']:
            return
        self.startup_tick(now)

    def _timeout_message(self) -> str:
        try:
            present = set(self.get_node_names())
        except Exception:  # noqa: BLE001 - the graph query is only a hint in the message
            present = set(GRAPH_NODES)
        gone = [n for n in GRAPH_NODES if n not in present]
        lacking = [f'{topic} ({who})' for topic, n_pub, _, who in GRAPH_TOPICS
                   if topic != m.TOPIC_CLOCK and self.count_publishers(topic) < n_pub]
        text = (f'plant_sim: no {m.TOPIC_FORCE_CMD} stamped {self._k_ns / 1e9:.4f} s '
                f'(sample {self.k} of {self.n_steps}) within {self.values["step_timeout_s"]} s; '
                f'it comes from saturation, which needs {m.TOPIC_NOMINAL_FORCE} (controller) and '
                f'{m.TOPIC_ALLOCATION} (allocator). Stopping the simulation.')
        if gone:
            text += ' Node(s) gone from the graph: ' + ', '.join(gone) + '.'
        if lacking:
            text += ' Topic(s) without a publisher: ' + ', '.join(lacking) + '.'
        return text

    def diagnostic_values(self):
        """The current sample and the number of samples of the run."""
        return [('sample', self.k), ('n_steps', self.n_steps),
                ('foreign_samples', self.guard.foreign_samples),
                ('authentication', 'on' if self._auth is not None else 'off')]

    @property
    def wall_s(self) -> float:
        """Wall time from sample 0 to the end [s]."""
        end = self.t_end if not self.running else time.perf_counter()
        return end - self.t_start


def _run(node: PlantSimNode, executor: Any) -> int:
    spin_until_done(executor, node.finished)
    if node.error:
        return 1
    sim_s = node.k * node.scenario.dt
    node.get_logger().info(f'done: {node.k} samples, {sim_s:.3f} s simulated in '
                           f'{node.wall_s:.3f} s wall (rtf {sim_s / node.wall_s:.3f})')
    return 0


def main(args=None) -> int:
    """Entry point of ``plant_sim``."""
    return node_main(PlantSimNode, 'plant_sim', SUMMARY, SUBSCRIBES, PUBLISHES, args, run=_run)


if __name__ == '__main__':
    raise SystemExit(main())
