"""Allocator node: publishes ``v[k]``; updates on ``u0[k]``, ``u[k]``, ``v̂[k]``.

``v[k]`` depends only on the allocator state after sample k-1 (its filters are strictly proper),
so it is published as soon as the update with sample k-1 is done; ``v`` of the first sample goes
out when the first nominal force arrives. The optimal allocator (``needs_state``) also reads the
plant state ``z[k]`` of ``/hfd/joint_states`` for ``v[k]`` (it measures the cut force of sample
k-1 from it): its ``v[k]`` goes out once that joint state is in too — in parallel with the
controller's ``u0[k]``, so the critical path stays plant -> controller -> saturation -> plant.
"""
from typing import Any, Optional

from hfd_control.core.choices import AllocatorKind, ForecastKind
from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main
from hfd_control.nodes.inputs import SampleInputs

U0_QUEUE = 64   # nominal forces waiting for their u and v_applied (lock-step: at most 2)

SUMMARY = ('Control allocator of the scenario (allocator:=pb proxy-based, optimal causal LQ '
           'preview, smb, none). Publishes the null-space command v[k] [N] as soon as it has '
           'updated with sample k-1; updates its proxy u_D0, u_D [sqrt(W)] and filters once '
           'u0[k], u[k] and v_applied[k] (optimal: and the joint state z[k]) are in.')
SUBSCRIBES = m.topic_docs(m.TOPIC_NOMINAL_FORCE, m.TOPIC_FORCE_CMD, m.TOPIC_ALLOCATION_APPLIED,
                          m.TOPIC_JOINT_STATES)
PUBLISHES = m.topic_docs(m.TOPIC_ALLOCATION, m.TOPIC_PROXY, m.TOPIC_DIAGNOSTICS)


def describe_allocator(sc) -> str:
    """What the allocator of ``sc`` is, for its start-up line (kind; optimal: its forecast)."""
    if sc.allocator != AllocatorKind.OPTIMAL:
        return sc.allocator
    if sc.optimal.forecast == ForecastKind.MODEL:
        return 'optimal (u0 forecast: model of the Table 3.1 controller)'
    return (f'optimal (u0 forecast: agnostic, controller identified online, ARX order '
            f'{sc.optimal.controller_order})')


class AllocatorNode(HfdNode):
    """Moves values between the three inputs of sample k and ``allocator.update``."""

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('allocator', loop=loop, **kwargs)
        self.allocator = self.loop.allocator
        self._pub_v = self.sampled_publisher(m.TOPIC_ALLOCATION)
        self._pub_proxy = self.sampled_publisher(m.TOPIC_PROXY)
        self._next_ns: Optional[int] = None   # stamp of the sample whose v is out
        # u0[k+1] can arrive before u[k] and v_applied[k] (other publishers, other paths):
        # nominal forces (u0_1, u0_2) [N] wait in a short queue; u (u1, u2) [N], v_applied [N]
        self._in = SampleInputs({'u': (0.0, 0.0), 'v_applied': 0.0}, queued=('u0',),
                                depth=U0_QUEUE)
        self.sampled_input(m.TOPIC_NOMINAL_FORCE, m.FORCE, self._on_nominal)
        self.sampled_input(m.TOPIC_FORCE_CMD, m.FORCE, self._on_force_cmd)
        self.sampled_input(m.TOPIC_ALLOCATION_APPLIED, m.APPLIED, self._on_applied)
        # the optimal allocator reads the plant state of each sample: z in a short queue
        self._needs_state = bool(getattr(self.allocator, 'needs_state', False))
        self._z = SampleInputs(queued=('z',), depth=U0_QUEUE)
        self._v_pending: Optional[int] = None    # stamp whose v waits for its joint state
        if self._needs_state:
            self.sampled_input(m.TOPIC_JOINT_STATES, m.JOINT_STATES, self._on_joint_states)
        # the optimal allocator's controller fits (agnostic) and disturbance identifications
        # run on a worker thread, off the sample path: lock-step joins them fit_delay /
        # identify_delay samples later (the run equals offline bit for bit), free-running
        # applies one not ready by then at the first sample it is (late_fits,
        # late_identifications)
        if hasattr(self.allocator, 'set_fit_mode'):
            self.allocator.set_fit_mode('lockstep' if self.lockstep else 'free')
        self.counters.state = 'running'
        self.log_startup(f'allocator {describe_allocator(self.scenario)}')

    def diagnostic_values(self):
        """The optimal allocator's model mismatches and identified harmonics."""
        from hfd_control.core.simulation import allocator_counters
        return [(k, ' '.join(map(str, v)) if isinstance(v, list) else v)
                for k, v in allocator_counters(self.allocator).items()]

    def _publish_v(self, t_ns: int) -> None:
        self._next_ns = t_ns
        if not self._needs_state:
            self._pub_v.publish(m.ALLOCATION.encode(t_ns, self.allocator.output()))
            return
        self._v_pending = t_ns
        self._try_publish_v()

    def _try_publish_v(self) -> None:
        """v of the pending sample once its joint state is in (optimal allocator)."""
        t_ns = self._v_pending
        if not self._z.complete(t_ns):
            return
        z = self._z.pop('z')
        self._v_pending = None
        self._pub_v.publish(m.ALLOCATION.encode(t_ns, self.allocator.output(z)))

    def _on_nominal(self, t_ns: int, u0) -> None:
        complete = self._in.put('u0', t_ns, u0)
        if self._next_ns is None or (not self.lockstep and t_ns > self._next_ns):
            self._publish_v(t_ns)
        if complete:
            self._update(t_ns)

    def _on_force_cmd(self, t_ns: int, u) -> None:
        if self._in.put('u', t_ns, u):
            self._update(t_ns)

    def _on_applied(self, t_ns: int, v_applied) -> None:
        if self._in.put('v_applied', t_ns, v_applied[0]):
            self._update(t_ns)

    def _on_joint_states(self, t_ns: int, z) -> None:
        self._z.put('z', t_ns, z)
        self._try_publish_v()

    def _update(self, t_ns: int) -> None:
        """Sample ``t_ns`` is complete: update the allocator, publish v of the next sample."""
        inputs = self._in
        u0_1, u0_2 = inputs.pop('u0')
        u1, u2 = inputs.value['u']
        self.allocator.update(u0_1, u0_2, u1, u2, inputs.value['v_applied'])
        self._publish_v(t_ns + self.dt_ns)
        if self._pub_proxy.get_subscription_count():
            u_d0, u_d = self.allocator.proxy
            self._pub_proxy.publish(m.PROXY.encode(t_ns, u_d0, u_d))


def main(args=None) -> int:
    """Entry point of ``allocator``."""
    return node_main(AllocatorNode, 'allocator', SUMMARY, SUBSCRIBES, PUBLISHES, args)


if __name__ == '__main__':
    raise SystemExit(main())
