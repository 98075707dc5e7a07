"""Trajectory node: on ``/clock`` sample k it publishes ``y_d[k]``, ``v_d[k]``, ``a_d[k]``; at
start-up, once, the whole planned move on ``/hfd/plan`` (latched: transient-local), which the
optimal allocator with ``allocator.optimal.plan: topic`` previews."""
from typing import Any

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main
from hfd_control.nodes.params import Param

SUMMARY = ('Reference trajectory (snap-limited rest-to-rest move of the scenario). Reacts to each '
           '/clock sample k (lock-step) or to /hfd/joint_states (trigger:=joint_states, for '
           'hardware) and publishes y_d [m], v_d [m/s] and a_d [m/s^2] stamped with that time; '
           'publishes the whole plan once on /hfd/plan (latched).')
SUBSCRIBES = [(m.TOPIC_CLOCK, 'rosgraph_msgs/Clock, sample time k*dt (trigger:=clock)'),
              (m.TOPIC_JOINT_STATES, 'sensor_msgs/JointState (trigger:=joint_states)')]
PUBLISHES = [(m.TOPIC_REFERENCE, 'sensor_msgs/JointState [table]: position y_d [m], velocity '
              'v_d [m/s], effort a_d [m/s^2]'),
             (m.TOPIC_PLAN, m.TOPIC_DOCS[m.TOPIC_PLAN]),
             (m.TOPIC_DIAGNOSTICS, 'diagnostic_msgs/DiagnosticArray')]


class TrajectoryNode(HfdNode):
    """Publishes ``trajectory.sample(k)`` for every trigger sample k."""

    PARAMS = [Param('trigger', 'clock', 'what starts a sample: clock (/clock, simulation) or '
                    'joint_states (/hfd/joint_states, hardware)',
                    choices=('clock', 'joint_states'), read_only=True)]

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('trajectory', loop=loop, **kwargs)
        self.trajectory = self.loop.trajectory
        self._pub = self.sampled_publisher(m.TOPIC_REFERENCE)
        self._gate = self.gate()
        self._t0_ns = 0 if self.lockstep else None
        if self.values['trigger'] == 'clock':
            self._topic = m.TOPIC_CLOCK
            self.create_subscription(Clock, m.TOPIC_CLOCK, self._on_clock, m.SAMPLED_QOS,
                                     raw=True)
        else:
            self._topic = m.TOPIC_JOINT_STATES
            self.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_joint_states,
                                     m.SAMPLED_QOS, raw=True)
        # the whole plan, once, latched: row 0 is sample 0 (stamp 0 of the lock-step clock;
        # free-running, the first trigger sample)
        plan = self.trajectory.plan()
        self._pub_plan = self.create_publisher(JointState, m.TOPIC_PLAN, m.PLAN_QOS)
        self._pub_plan.publish(m.PLAN.encode(0, self.dt_ns, plan[:, 0], plan[:, 1], plan[:, 2]))
        self.counters.state = 'running'
        tr = self.scenario.trajectory
        self.log_startup(f'trajectory: {tr.stroke * 1e3:g} mm move, '
                         f'{self.scenario.n_steps} samples, trigger {self.values["trigger"]}; '
                         f'plan of {len(plan)} samples on {m.TOPIC_PLAN} (latched)')

    def _on_clock(self, data: bytes) -> None:
        reason, t_ns = m.ClockCodec.decode(data)
        self._sample(reason, t_ns)

    def _on_joint_states(self, data: bytes) -> None:
        reason, t_ns, _ = m.JOINT_STATES.decode(data)
        self._sample(reason, t_ns)

    def _sample(self, reason, t_ns: int) -> None:
        reason = reason or self._gate.check(t_ns)
        if reason:
            self.reject(self._topic, reason, t_ns)
            return
        self.count(self._topic)
        if self._t0_ns is None:
            self._t0_ns = t_ns
        k = (t_ns - self._t0_ns) // self.dt_ns
        y_d, v_d, a_d = self.trajectory.sample(k)
        self._pub.publish(m.REFERENCE.encode(t_ns, y_d, v_d, a_d))


def main(args=None) -> int:
    """Entry point of ``trajectory``."""
    return node_main(TrajectoryNode, 'trajectory', SUMMARY, SUBSCRIBES, PUBLISHES, args)


if __name__ == '__main__':
    raise SystemExit(main())
