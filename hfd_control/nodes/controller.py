"""Nominal controller node: ``u0[k] = controller.step(y_d[k], v_d[k], a_d[k], z2[k])``."""
from typing import Any, Optional

from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main

SUMMARY = ('Nominal controller (rigid-body feedforward + PID on the table error, thesis '
           'eq. 3.37-3.38). In lock-step it steps once both /hfd/joint_states and /hfd/reference '
           'of sample k are in and publishes the nominal forces u0[k] [N] stamped k; free-running '
           '(lockstep:=false) it steps on each joint state with the newest reference; a '
           'reference older than max_stamp_age_s is not used: it holds y_d with v_d = a_d = 0 '
           '(no feedforward of a stale move), counted as rejected/<reference>/stale_hold. The '
           'Ch. 2 state feedback (controller.feedback: state) uses the whole joint state and, '
           'under an allocator, the applied force u[k-1] from /hfd/force_cmd.')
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
        # Ch. 2 state feedback under an allocator: u[k-1] must be in before sample k is stepped
        self._track = getattr(self.controller, 'null_motion', None) is not None
        self._stepped_ns: Optional[int] = None    # stamp of the last stepped sample
        self._applied_ns: Optional[int] = None    # stamp of the last u fed to the controller
        if self._track:
            self._gate_u = self.gate()
            self.create_subscription(JointState, m.TOPIC_FORCE_CMD, self._on_force_cmd,
                                     m.SAMPLED_QOS, raw=True)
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
            if self._waits_for_u():
                return
            self._step()

    def _on_reference(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_REFERENCE, m.REFERENCE, self._gate_r, data)
        if got is None:
            return
        t_ns, ref = got
        self._r_ns = t_ns
        self._ref = ref
        if self.lockstep and self._z_ns == t_ns:
            if self._waits_for_u():
                return
            self._step()

    def _waits_for_u(self) -> bool:
        """Lock-step with allocation tracking: the applied u of the last stepped sample is not
        in yet (it arrives from the saturation node, the next z from the plant)."""
        return (self._track and self.lockstep and self._stepped_ns is not None
                and self._applied_ns != self._stepped_ns)

    def _on_force_cmd(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_FORCE_CMD, m.FORCE, self._gate_u, data)
        if got is None:
            return
        t_ns, u = got
        if t_ns != self._stepped_ns:          # free-running: a u of an older sample
            return
        self.controller.applied(u[0], u[1])
        self._applied_ns = t_ns
        if self._z_ns is not None and self._r_ns == self._z_ns:
            self._step()

    def _step(self) -> None:
        t_ns = self._z_ns
        self._z_ns = None
        self._stepped_ns = t_ns
        y_d, v_d, a_d = self._ref
        if not self.lockstep:
            age_ns = t_ns - self._r_ns
            if age_ns > self.time.max_age_ns:
                # free-running on a reference that stopped: hold where it was, no feedforward
                v_d = a_d = 0.0
                self.reject(m.TOPIC_REFERENCE, 'stale_hold', self._r_ns)
                self.counters.state = (f'holding y_d = {y_d:.6g} m: the newest '
                                       f'{m.TOPIC_REFERENCE} is {age_ns / 1e9:.3f} s old '
                                       f'(> max_stamp_age_s)')
            elif self.counters.state != 'running':
                self.counters.state = 'running'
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
