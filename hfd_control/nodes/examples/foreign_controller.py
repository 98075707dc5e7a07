"""A position controller that is not ours, written only against the topic contract (issue 19).

It shows what the allocator needs of *your* controller: nothing but its forces on
``/hfd/nominal_force``. The allocator (``allocator:=optimal``, ``forecast: agnostic``) identifies
the controller from those forces, the joint states and the reference; it reads no gain,
structure or file of it. This node uses only rclpy, ``sensor_msgs/JointState`` and
``diagnostic_msgs`` — no ``hfd_control`` import in the node — so it stands for a drive's or a
CNC's position loop:

* in: ``/hfd/joint_states`` (``position`` = [z1, z2] [m], ``velocity`` = [ż1, ż2] [m/s]) and
  ``/hfd/reference`` (``position`` y_d [m], ``velocity`` v_d [m/s], ``effort`` a_d [m/s²]), both
  stamped with the sample time; it steps once both of a stamp are in;
* out: ``/hfd/nominal_force`` (``name`` = [screw_drive, linear_motor], ``effort`` = [u0_1, u0_2]
  [N]) with the stamp of its inputs, reliable (the lock-step graph loses nothing);
* lock-step start-up handshake: ``/hfd/diagnostics`` with a status named ``hfd/controller``
  whose key ``matched//hfd/nominal_force`` counts its matched readers (the simulator waits for
  it before sample 0; hardware does not need it).

The control law, :class:`SplitLoop`, is deliberately not the Table 3.1 PID: a mass-split
feedforward (70 % of the rigid-body force on the screw drive), a low-passed P term on the screw
drive and a PI-lead on the linear motor, all on the table error ``e = y_d − z2``, Tustin
discretised. Run it in place of the controller node::

    python -m hfd_control.nodes.examples.foreign_controller --ros-args -p rate_hz:=10000.0
"""
from __future__ import annotations

import sys
from typing import Dict, Tuple

import numpy as np
from scipy import signal

#: rigid-body parameters the feedforward uses [kg], [kg/s] (thesis Table 2.1: m1 + m2, b1 + b2)
MASS, DAMPING = 662.5, 128.1


class _Tustin:
    """``y = H(s) x`` discretised by the bilinear transform, direct form II transposed."""

    def __init__(self, num, den, dt: float):
        b, a = signal.bilinear(num, den, 1.0 / dt)
        self.b, self.a = b / a[0], a / a[0]
        self.s = np.zeros(len(self.a) - 1)

    def step(self, x: float) -> float:
        b, a, s = self.b, self.a, self.s
        y = b[0] * x + (s[0] if len(s) else 0.0)
        for i in range(len(s) - 1):
            s[i] = s[i + 1] + b[i + 1] * x - a[i + 1] * y
        if len(s):
            s[-1] = b[-1] * x - a[-1] * y
        return float(y)

    def reset(self) -> None:
        self.s[:] = 0.0


class SplitLoop:
    """``step(y_d, v_d, a_d, z2) -> (u0_1, u0_2)`` [N]: the example's control law.

    Feedforward ``f = MASS a_d + DAMPING v_d`` split ``share`` / ``1 − share`` between the screw
    drive and the linear motor; feedback on ``e = y_d − z2`` [m]: ``k1/(τ s + 1)`` on the screw
    drive and ``kp (1 + ωi/s)(s/ωz + 1)/(s/ωp + 1)`` on the linear motor (a PI-lead; gains in
    N/m, corner frequencies in rad/s)."""

    def __init__(self, dt: float, share: float = 0.7, k1: float = 1.0e6, tau: float = 0.01,
                 kp: float = 6.0e6, wi: float = 3.0, wz: float = 60.0, wp: float = 3000.0):
        self.share = share
        self.screw = _Tustin([k1], [tau, 1.0], dt)
        # kp (s + ωi)(s/ωz + 1) / (s (s/ωp + 1))
        num = kp * np.polymul([1.0, wi], [1.0 / wz, 1.0])
        den = np.polymul([1.0, 0.0], [1.0 / wp, 1.0])
        self.motor = _Tustin(num, den, dt)

    def step(self, y_d: float, v_d: float, a_d: float, z2: float) -> Tuple[float, float]:
        f = MASS * a_d + DAMPING * v_d
        e = y_d - z2
        return (self.share * f + self.screw.step(e),
                (1.0 - self.share) * f + self.motor.step(e))

    def reset(self) -> None:
        self.screw.reset()
        self.motor.reset()


def build_node(**kwargs):
    """The node (an ``rclpy.node.Node`` named ``controller``; ``kwargs`` go to ``Node``, e.g.
    ``context``, ``parameter_overrides``): rclpy only (see the module docstring)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    reader = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
    writer = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

    class ForeignControllerNode(Node):
        def __init__(self, **kwargs) -> None:
            super().__init__('controller', **kwargs)
            rate = self.declare_parameter('rate_hz', 10000.0).value
            self.law = SplitLoop(1.0 / rate)
            self.pub = self.create_publisher(JointState, '/hfd/nominal_force', writer)
            self.diag = self.create_publisher(DiagnosticArray, '/hfd/diagnostics', 10)
            self.z2: Dict[Tuple[int, int], float] = {}
            self.ref: Dict[Tuple[int, int], Tuple[float, float, float]] = {}
            self.create_subscription(JointState, '/hfd/joint_states', self.on_state, reader)
            self.create_subscription(JointState, '/hfd/reference', self.on_reference, reader)
            self.create_timer(0.1, self.on_timer)
            self.get_logger().info('foreign controller (SplitLoop); waiting for '
                                   '/hfd/joint_states and /hfd/reference')

        def on_state(self, msg: JointState) -> None:
            key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            self.z2[key] = float(msg.position[1])
            self.try_step(key, msg)

        def on_reference(self, msg: JointState) -> None:
            key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            self.ref[key] = (float(msg.position[0]), float(msg.velocity[0]),
                             float(msg.effort[0]))
            self.try_step(key, msg)

        def try_step(self, key, msg: JointState) -> None:
            if key not in self.z2 or key not in self.ref:
                return
            y_d, v_d, a_d = self.ref.pop(key)
            u1, u2 = self.law.step(y_d, v_d, a_d, self.z2.pop(key))
            out = JointState()
            out.header.stamp = msg.header.stamp
            out.name = ['screw_drive', 'linear_motor']
            out.effort = [u1, u2]
            self.pub.publish(out)

        def on_timer(self) -> None:
            st = DiagnosticStatus(name='hfd/controller', hardware_id='foreign',
                                  message='running')
            st.values = [KeyValue(key='matched//hfd/nominal_force',
                                  value=str(self.pub.get_subscription_count()))]
            arr = DiagnosticArray(status=[st])
            arr.header.stamp = self.get_clock().now().to_msg()
            self.diag.publish(arr)

    return ForeignControllerNode(**kwargs)


def main(args=None) -> int:
    """Entry point: ``python -m hfd_control.nodes.examples.foreign_controller``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=sys.argv if args is None else args)
    node = None
    try:
        node = build_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
