"""Two-mass plant simulator node: owns simulated time and advances in lock-step.

For sample k it publishes ``/clock`` = k*dt, ``/hfd/joint_states`` (z[k]) and ``/hfd/disturbance``
(d[k]), then waits for ``/hfd/force_cmd`` stamped k; only then does it integrate to k+1 (ZOH) and
publish sample k+1 (the PX4 lockstep pattern, docs/design_basis.md §4). A command with any other
stamp is dropped and counted. Nothing drives the simulation but the arrival of the command; the
two wall-clock timers only wait for the graph at start-up and stop the run with a clear error if
the command does not come within ``step_timeout_s`` (a node died) instead of hanging. The start-up
handshake, the command path and its stamp gate, the watchdog and the end of the run are those
of every time owner: the node holds a :class:`hfd_control.nodes.time_owner.TimeOwner` as
``owner`` (as ``cia402_driver`` does); this node adds the ZOH model, the disturbance and the
graph it waits for. The run's record (``owner.k``, ``owner.finished``, ``owner.error``,
``owner.wall_s``) is the owner's.
"""
from typing import Any, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray

from hfd_control.contract import EXTRA_TOPICS, GRAPH_MATCHES, GRAPH_NODES, GRAPH_TOPICS
from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main, spin_until_done
from hfd_control.nodes.diagnostics import parse_counts
from hfd_control.nodes.params import Param
from hfd_control.nodes.time_owner import (TIME_OWNER_PARAMS, CommandGate, TimeOwner,
                                          reference_readers, state_readers)

SUMMARY = ('Two-mass plant simulator (thesis eq. 2.9-2.11, ZOH at the scenario rate) owning '
           'simulated time: publishes /clock, /hfd/joint_states and /hfd/disturbance of sample k '
           'and integrates to k+1 only when /hfd/force_cmd stamped k has arrived. Waits for the '
           'whole graph before sample 0; stops with an error naming the missing topic if a '
           'command does not come within step_timeout_s. Exits when the scenario is done.')
SUBSCRIBES = m.topic_docs(m.TOPIC_FORCE_CMD)
PUBLISHES = m.topic_docs(m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES, m.TOPIC_DISTURBANCE,
                         m.TOPIC_DIAGNOSTICS)


class PlantSimNode(HfdNode):
    """Lock-step owner of simulated time. ``owner.finished`` completes with ``True`` when the
    scenario is done, or with ``False`` and ``owner.error`` set when the run had to stop.

    A plant other than the two-mass one (``hfd_sim.lti_plant_node``) sets the class tables
    below and ``owner.command_codec``, and overrides :meth:`encode_state`,
    :meth:`apply_command` and :meth:`state_readers`.
    """

    GRAPH_NODES = GRAPH_NODES
    GRAPH_TOPICS = GRAPH_TOPICS
    GRAPH_MATCHES = GRAPH_MATCHES
    EXTRA_TOPICS = EXTRA_TOPICS
    CLOCK_READERS = 1               # matched subscribers of /clock (the trajectory node)
    COMMAND_PATH = (f'saturation, which needs {m.TOPIC_NOMINAL_FORCE} (controller) and '
                    f'{m.TOPIC_ALLOCATION} (allocator)')

    PARAMS = TIME_OWNER_PARAMS + [
        Param('step_timeout_s', 5.0, 'stop with an error if the force command of a sample does '
              'not arrive within this wall time [s]', lo=0.01, hi=3600.0),
        Param('extra_subscribers', 0, 'additional subscribers (recorder, probe) of '
              '/hfd/joint_states, reference, force_cmd and proxy to wait for', lo=0, hi=100,
              read_only=True),
        Param('autostart', True, 'start sample 0 by itself once the graph is complete',
              read_only=True),
        Param('auth_key_file', '', 'shared HMAC key file (mode 0600): take only signed force '
              'commands; empty = off', read_only=True),
    ]

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('plant_sim', loop=loop, **kwargs)
        self.owner = owner = TimeOwner(self, 'plant_sim', self._on_force_cmd)
        # lock-step: only the command of the sample just published (a repeated stamp is stale)
        owner.command_gate = CommandGate(ordered=False)
        self.plant = self.loop.plant
        self._d: List[float] = [float(x) for x in self.loop.disturbance[:owner.n_steps]]
        self._pub_d = self.sampled_publisher(m.TOPIC_DISTURBANCE)
        self.disturbance_codec = m.DISTURBANCE
        self._peers: Dict[str, Dict[str, int]] = {}
        self.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diagnostics,
                                 m.DIAGNOSTICS_QOS)
        self._k_ns = 0

    # ---- start-up ----
    def graph_missing(self) -> List[str]:
        """What the lock-step graph still lacks (empty when complete)."""
        extra = self.values['extra_subscribers']
        missing = []
        # the optimal allocator reads the joint states too (core.optimal: needs_state)
        readers = self.state_readers()
        # and, without a plan (allocator.optimal.plan hold), the reference
        ref_readers = reference_readers(self.scenario)
        for topic, n_pub, n_sub, who in self.GRAPH_TOPICS:
            extra_here = extra if topic in self.EXTRA_TOPICS else 0
            if topic == m.TOPIC_JOINT_STATES:
                n_sub += readers
            if topic == m.TOPIC_REFERENCE:
                n_sub += ref_readers
            if self.count_publishers(topic) < n_pub:
                missing.append(f'a publisher of {topic} ({who})')
            if self.count_subscribers(topic) < n_sub + extra_here:
                missing.append(f'{n_sub + extra_here} subscriber(s) of {topic} ({who})')
        missing += self.owner.own_endpoints_missing(readers, clock=self.CLOCK_READERS > 0)
        for name, wants in self.GRAPH_MATCHES.items():
            status = self._peers.get(name, {})
            for topic, n, plus_extra in wants:
                need = n + (extra if plus_extra else 0)
                if topic == m.TOPIC_REFERENCE:
                    need += ref_readers
                if int(status.get(f'matched/{topic}', 0)) < need:
                    missing.append(f'{name[4:]} reporting {need} matched subscriber(s) of {topic}')
        return missing

    def state_readers(self) -> int:
        """Subscribers of /hfd/joint_states besides the controller (:func:`state_readers`)."""
        return state_readers(self.scenario)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.owner.running:
            return
        for st in msg.status:
            if st.name in self.GRAPH_MATCHES:
                counts, bad = parse_counts(st)      # a foreign 'lots' is counted, not raised
                self._peers[st.name] = counts
                if bad:
                    self.counters.reject(m.TOPIC_DIAGNOSTICS, 'malformed')

    def begin(self) -> None:
        """Publish sample 0."""
        self.owner.running_from_here()
        self._publish_sample()

    def _publish_sample(self) -> None:
        t_ns = self._k_ns
        owner = self.owner
        owner.publish_clock(t_ns)
        owner.pub_js.publish(self.encode_state(t_ns))
        if self._pub_d.get_subscription_count():
            self._pub_d.publish(self.disturbance_codec.encode(t_ns, self._d[owner.k]))

    def encode_state(self, t_ns: int) -> bytes:
        """/hfd/joint_states of the current sample: z[k] of the two-mass plant."""
        return m.JOINT_STATES.encode(t_ns, *self.plant.output())

    def apply_command(self, u, d: float) -> None:
        """Advance the plant to k+1 with the force command u[k] and the cut force d[k]."""
        self.plant.update(u[0], u[1], d)

    # ---- lock-step ----
    def _on_force_cmd(self, data: bytes) -> None:
        owner = self.owner
        if not owner.guard.sample_ok():
            self.reject(m.TOPIC_FORCE_CMD, 'foreign_writer')
            if owner.running:
                self._refuse_writer()
            return
        reason, t_ns, u = owner.check_command(data)
        if reason:
            self.reject(m.TOPIC_FORCE_CMD, reason, t_ns)
            return
        self.count(m.TOPIC_FORCE_CMD)
        k = owner.k
        self.apply_command(u, self._d[k])
        k += 1
        owner.k = k
        self._k_ns = k * self.dt_ns
        if k >= owner.n_steps:
            self.finish(None)
        else:
            self._publish_sample()

    def _refuse_writer(self) -> None:
        self.finish(f'plant_sim: refused {m.TOPIC_FORCE_CMD} at sample {self.owner.k}: '
                    f'{self.owner.writer_problem_text()}; '
                    f'stopping the simulation (no command of another writer was applied)')

    def watch(self, now: float) -> None:
        """A second writer of the command, or no command within ``step_timeout_s``: stop."""
        if self.owner.guard.writer_problem():
            self._refuse_writer()
        elif self.owner.since_command_s(now) > self.values['step_timeout_s']:
            self.finish(self._timeout_message())

    def finish(self, error: Optional[str]) -> None:
        """End the run (:meth:`TimeOwner.end`)."""
        self.owner.end(error)

    def _timeout_message(self) -> str:
        try:
            present = set(self.get_node_names())
        except Exception:  # noqa: BLE001 - the graph query is only a hint in the message
            present = set(self.GRAPH_NODES)
        gone = [n for n in self.GRAPH_NODES if n not in present]
        lacking = [f'{topic} ({who})' for topic, n_pub, _, who in self.GRAPH_TOPICS
                   if topic != m.TOPIC_CLOCK and self.count_publishers(topic) < n_pub]
        text = (f'plant_sim: no {m.TOPIC_FORCE_CMD} stamped {self._k_ns / 1e9:.4f} s '
                f'(sample {self.owner.k} of {self.owner.n_steps}) within '
                f'{self.values["step_timeout_s"]} s; '
                f'it comes from {self.COMMAND_PATH}. Stopping the simulation.')
        if gone:
            text += ' Node(s) gone from the graph: ' + ', '.join(gone) + '.'
        if lacking:
            text += ' Topic(s) without a publisher: ' + ', '.join(lacking) + '.'
        return text

    def diagnostic_values(self):
        """The current sample and the number of samples of the run."""
        return self.owner.diagnostics()


def _run(node: PlantSimNode, executor: Any) -> int:
    owner = node.owner
    spin_until_done(executor, owner.finished)
    if owner.error:
        return 1
    sim_s = owner.k * node.scenario.dt
    node.get_logger().info(f'done: {owner.k} samples, {sim_s:.3f} s simulated in '
                           f'{owner.wall_s:.3f} s wall (rtf {sim_s / owner.wall_s:.3f})')
    return 0


def main(args=None) -> int:
    """Entry point of ``plant_sim``."""
    return node_main(PlantSimNode, 'plant_sim', SUMMARY, SUBSCRIBES, PUBLISHES, args, run=_run)


if __name__ == '__main__':
    raise SystemExit(main())
