"""Nominal controller node: ``u0[k] = controller.step(y_d[k], v_d[k], a_d[k], z2[k])``."""
from typing import Any, Optional

from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main

SUMMARY = ('Nominal controller (rigid-body feedforward + PID on the table error, thesis '
           'eq. 3.37-3.38). In lock-step it steps once both /hfd/joint_states and /hfd/reference '
           'of sample k are in and publishes the nominal forces u0[k] [N] stamped k; free-running '
           '(lockstep:=false) it steps on each joint state with the newest reference.')
SUBSCRIBES = m.topic_docs(m.TOPIC_JOINT_STATES, m.TOPIC_REFERENCE)
PUBLISHES = m.topic_docs(m.TOPIC_NOMINAL_FORCE, m.TOPIC_DIAGNOSTICS)


class ControllerNode(HfdNode):
    """Pairs the measured table position with the reference of the same sample."""

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('controller', loop=loop, **kwargs)
        self.controller = self.loop.controller
        self._pub = self.sampled_publisher(m.TOPIC_NOMINAL_FORCE)
        self._gate_z = self.gate()
        self._gate_r = self.gate()
        self._z_ns: Optional[int] = None      # stamp of the pending measurement
        self._z2 = 0.0                        # [m]
        self._z = (0.0, 0.0, 0.0, 0.0)        # z1, z2 [m], ż1, ż2 [m/s] (Ch. 2 state feedback)
        self._full_state = getattr(self.controller, 'full_state', False)
        self._r_ns: Optional[int] = None      # stamp of the pending reference
        self._ref = (0.0, 0.0, 0.0)           # y_d [m], v_d [m/s], a_d [m/s^2]
        self.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_joint_states,
                                 m.SAMPLED_QOS, raw=True)
        self.create_subscription(JointState, m.TOPIC_REFERENCE, self._on_reference,
                                 m.SAMPLED_QOS, raw=True)
        self.counters.state = 'running'

    def _on_joint_states(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_JOINT_STATES, m.JOINT_STATES, self._gate_z, data)
        if got is None:
            return
        t_ns, z = got
        self._z_ns = t_ns
        self._z2 = z[1]
        self._z = z
        if self._r_ns == t_ns or (not self.lockstep and self._r_ns is not None):
            self._step()

    def _on_reference(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_REFERENCE, m.REFERENCE, self._gate_r, data)
        if got is None:
            return
        t_ns, ref = got
        self._r_ns = t_ns
        self._ref = ref
        if self.lockstep and self._z_ns == t_ns:
            self._step()

    def _step(self) -> None:
        t_ns = self._z_ns
        self._z_ns = None
        y_d, v_d, a_d = self._ref
        if self._full_state:
            u0_1, u0_2 = self.controller.step_z(y_d, v_d, a_d, self._z)
        else:
            u0_1, u0_2 = self.controller.step(y_d, v_d, a_d, self._z2)
        self._pub.publish(m.FORCE.encode(t_ns, u0_1, u0_2))


def main(args=None) -> int:
    """Entry point of ``controller``."""
    return node_main(ControllerNode, 'controller', SUMMARY, SUBSCRIBES, PUBLISHES, args)


if __name__ == '__main__':
    raise SystemExit(main())
