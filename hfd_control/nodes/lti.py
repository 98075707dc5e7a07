"""Controller and allocator nodes of the lock-step graph of a generic LTI plant (thesis §4.4).

Sample k: ``plant_sim`` publishes y[k] -> ``controller`` (the LQG) publishes u0[k] ->
``allocator`` forms u[k] = u0[k] + Δu[k] (Δu strictly proper: from its state after k-1),
publishes it on /hfd/force_cmd (and Δu, u_D for recorders), then updates with u[k] ->
``plant_sim`` advances to k+1. Each node calls its block of the core loop
(:mod:`hfd_control.core.mimo.loop`) exactly as :func:`~hfd_control.core.mimo.loop.run_per_sample`
does, so the graph gives the offline reference bit for bit. Topics and channels:
:data:`hfd_control.contract.LTI_TOPICS`.

The nodes take the blocks of a loop built by the in-process runner (``hfd_sim.lti_graph``).
"""
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

from hfd_control.core.errors import ConfigError
from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode
from hfd_control.contract import lti_codecs


class LtiNode(HfdNode):
    """:class:`HfdNode` on a :class:`~hfd_control.core.mimo.loop.MimoLoop` (required)."""

    def __init__(self, name: str, *, loop: Any = None, **kwargs: Any) -> None:
        if loop is None:
            raise ConfigError(f'{name}: the lti nodes take the loop of the in-process runner '
                              f'(python -m hfd_sim.run --scenario <lti file> --backend ros); '
                              f'got no loop')
        super().__init__(name, loop=loop, **kwargs)
        self.codecs = lti_codecs(loop.channels)
        for codec in set(self.codecs.values()):
            m.check_layout(codec)
        self.counters.state = 'running'


class LtiControllerNode(LtiNode):
    """``u0[k] = controller.step(y[k])`` on each /hfd/joint_states (strictly proper LQG)."""

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('controller', loop=loop, **kwargs)
        self.controller = self.loop.controller
        self._pub = self.sampled_publisher(m.TOPIC_NOMINAL_FORCE)
        self._y = self.codecs[m.TOPIC_JOINT_STATES]
        self._u0 = self.codecs[m.TOPIC_NOMINAL_FORCE]
        self._gate = self.gate()
        self.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_output,
                                 m.SAMPLED_QOS, raw=True)

    def _on_output(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_JOINT_STATES, self._y, self._gate, data)
        if got is None:
            return
        t_ns, y = got
        self._pub.publish(self._u0.encode(t_ns, *self.controller.step(y)))


class LtiAllocatorNode(LtiNode):
    """On u0[k]: ``u = u0 + allocator.output()``, publish u[k], ``allocator.update(u)``."""

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('allocator', loop=loop, **kwargs)
        self.allocator = self.loop.allocator
        self._pub_u = self.sampled_publisher(m.TOPIC_FORCE_CMD)
        self._pub_du = self.sampled_publisher(m.TOPIC_ALLOCATION)
        self._proxy = hasattr(self.allocator, 'proxy')
        self._pub_proxy = self.sampled_publisher(m.TOPIC_PROXY)
        c = self.codecs
        self._u0, self._u = c[m.TOPIC_NOMINAL_FORCE], c[m.TOPIC_FORCE_CMD]
        self._du, self._ud = c[m.TOPIC_ALLOCATION], c[m.TOPIC_PROXY]
        self._gate = self.gate()
        self.create_subscription(JointState, m.TOPIC_NOMINAL_FORCE, self._on_nominal,
                                 m.SAMPLED_QOS, raw=True)

    def _on_nominal(self, data: bytes) -> None:
        got = self.receive(m.TOPIC_NOMINAL_FORCE, self._u0, self._gate, data)
        if got is None:
            return
        t_ns, u0 = got
        du = self.allocator.output()
        u = np.add(u0, du)
        self._pub_u.publish(self._u.encode(t_ns, *u))
        if self._pub_du.get_subscription_count():
            self._pub_du.publish(self._du.encode(t_ns, *du))
        self.allocator.update(u)
        if self._proxy and self._pub_proxy.get_subscription_count():
            self._pub_proxy.publish(self._ud.encode(t_ns, *self.allocator.proxy))
