"""``plant_sim`` for a generic LTI plant (``plant.kind: lti``, thesis §4.4): the lock-step owner
of simulated time of :class:`hfd_sim.plant_node.PlantSimNode` on the sampled plant of the core
loop (:class:`hfd_control.core.mimo.loop.LtiPlantBlock`).

Sample k: publishes /clock, /hfd/joint_states ``[y1..ym]`` = y[k] and /hfd/disturbance d[k];
waits for /hfd/force_cmd ``[u1..un]`` stamped k (from the allocator node), then advances to
k+1. Topics and channels: :data:`hfd_control.contract.LTI_TOPICS`.
"""
from typing import Any

from hfd_control.nodes import messages as m
from hfd_control.contract import (LTI_EXTRA_TOPICS, LTI_GRAPH_MATCHES, LTI_GRAPH_NODES,
                                  LTI_GRAPH_TOPICS, lti_codecs)
from hfd_sim.plant_node import PlantSimNode


class LtiPlantSimNode(PlantSimNode):
    """Plant simulator of the LTI graph: controller and allocator are its only peers."""

    PARAMS = [p._replace(default='allocator') if p.name == 'command_writer' else p
              for p in PlantSimNode.PARAMS]
    GRAPH_NODES = LTI_GRAPH_NODES
    GRAPH_TOPICS = LTI_GRAPH_TOPICS
    GRAPH_MATCHES = LTI_GRAPH_MATCHES
    EXTRA_TOPICS = LTI_EXTRA_TOPICS
    CLOCK_READERS = 0
    COMMAND_PATH = f'the allocator, which needs {m.TOPIC_NOMINAL_FORCE} (controller)'

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__(loop=loop, **kwargs)
        codecs = lti_codecs(self.loop.channels)
        for codec in set(codecs.values()):
            m.check_layout(codec)
        self._output_codec = codecs[m.TOPIC_JOINT_STATES]
        self.owner.command_codec = codecs[m.TOPIC_FORCE_CMD]
        self.disturbance_codec = codecs[m.TOPIC_DISTURBANCE]

    def state_readers(self) -> int:
        """Nobody but the controller reads y."""
        return 0

    def encode_state(self, t_ns: int) -> bytes:
        """/hfd/joint_states ``[y1..ym]``: y[k] = C x[k] + D_d d[k]."""
        return self._output_codec.encode(t_ns, *self.plant.output(self._d[self.owner.k]))

    def apply_command(self, u, d: float) -> None:
        """x[k+1] = A x[k] + B [u[k]; d[k]]."""
        self.plant.update(u, d)
