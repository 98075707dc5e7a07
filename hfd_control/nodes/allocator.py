"""Allocator node: publishes ``v[k]``; updates on ``u0[k]``, ``u[k]``, ``v̂[k]``.

``v[k]`` depends only on the allocator state after sample k-1 (its filters are strictly proper),
so it is published as soon as the update with sample k-1 is done; ``v`` of the first sample goes
out when the first nominal force arrives. The optimal allocator (``needs_state``) also reads the
plant state ``z[k]`` of ``/hfd/joint_states`` for ``v[k]`` (it measures the cut force of sample
k-1 from it): its ``v[k]`` goes out once that joint state is in too — in parallel with the
controller's ``u0[k]``, so the critical path stays plant -> controller -> saturation -> plant.

Where its planned move comes from (``allocator.optimal.plan``, the ``plan`` parameter): the
scenario's ``trajectory:`` (``scenario``); the whole plan of ``/hfd/plan`` (``topic``: latched,
taken before sample 0; a plan of another sample period or length is refused and logged, and
``v[0]`` waits until a good one is in); or none (``hold``: ``v[k]`` also waits for ``r[k]`` of
``/hfd/reference``).
"""
from typing import Any, Optional

from sensor_msgs.msg import JointState

from hfd_control.core.choices import AllocatorKind, ForecastKind, PlanSource
from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main
from hfd_control.nodes.inputs import SampleInputs

U0_QUEUE = 64   # nominal forces waiting for their u and v_applied (lock-step: at most 2)

SUMMARY = ('Control allocator of the scenario (allocator:=pb proxy-based, optimal causal LQ '
           'preview, smb, none). Publishes the null-space command v[k] [N] as soon as it has '
           'updated with sample k-1; updates its proxy u_D0, u_D [sqrt(W)] and filters once '
           'u0[k], u[k] and v_applied[k] (optimal: and the joint state z[k]) are in.')
SUBSCRIBES = m.topic_docs(m.TOPIC_NOMINAL_FORCE, m.TOPIC_FORCE_CMD, m.TOPIC_ALLOCATION_APPLIED,
                          m.TOPIC_JOINT_STATES, m.TOPIC_REFERENCE, m.TOPIC_PLAN)
PUBLISHES = m.topic_docs(m.TOPIC_ALLOCATION, m.TOPIC_PROXY, m.TOPIC_DIAGNOSTICS)


def describe_allocator(sc) -> str:
    """What the allocator of ``sc`` is, for its start-up line (kind; optimal: its forecast)."""
    if sc.allocator != AllocatorKind.OPTIMAL:
        return sc.allocator
    plan = {PlanSource.SCENARIO: "plan: the scenario's trajectory",
            PlanSource.TOPIC: f'plan: {m.TOPIC_PLAN}',
            PlanSource.HOLD: f'plan: none, {m.TOPIC_REFERENCE} extrapolated (order '
                             f'{sc.optimal.hold_order})'}[sc.optimal.plan]
    if sc.optimal.forecast == ForecastKind.MODEL:
        return f'optimal (u0 forecast: model of the Table 3.1 controller; {plan})'
    return (f'optimal (u0 forecast: agnostic, controller identified online, ARX order '
            f'{sc.optimal.controller_order}; {plan})')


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
        # plan hold: and the reference r[k] of each sample (core.optimal: needs_reference)
        self._needs_ref = bool(getattr(self.allocator, 'needs_reference', False))
        self._z = SampleInputs(queued=('z', 'r') if self._needs_ref else ('z',), depth=U0_QUEUE)
        self._v_pending: Optional[int] = None    # stamp whose v waits for its joint state
        if self._needs_state:
            self.sampled_input(m.TOPIC_JOINT_STATES, m.JOINT_STATES, self._on_joint_states)
        if self._needs_ref:
            self.sampled_input(m.TOPIC_REFERENCE, m.REFERENCE, self._on_reference)
        # plan topic: the whole plan of /hfd/plan (latched) before v[0]
        self._plan_missing = bool(getattr(self.allocator, 'needs_plan', False))
        self._plan_info = 'no message yet'
        if self._plan_missing:
            self._sub_plan = self.create_subscription(JointState, m.TOPIC_PLAN, self._on_plan,
                                                      m.PLAN_QOS, raw=True)
        # the optimal allocator's controller fits (agnostic) and disturbance identifications
        # run on a worker thread, off the sample path: lock-step joins them fit_delay /
        # identify_delay samples later (the run equals offline bit for bit), free-running
        # applies one not ready by then at the first sample it is (late_fits,
        # late_identifications)
        if hasattr(self.allocator, 'set_fit_mode'):
            self.allocator.set_fit_mode('lockstep' if self.lockstep else 'free')
        self.counters.state = 'waiting for the plan' if self._plan_missing else 'running'
        self.log_startup(f'allocator {describe_allocator(self.scenario)}', self._waiting_for)

    def _waiting_for(self):
        """What the node still waits for: the plan (plan topic), then the sampled inputs that
        have had no message yet."""
        missing = []
        if self._plan_missing:
            missing.append(f'{m.TOPIC_PLAN} ({self._sub_plan.get_publisher_count()} '
                           f'publisher(s) matched, {self._plan_info}; latched: the whole plan '
                           f'of {self.scenario.n_steps} samples at {1e9 / self.dt_ns:g} Hz)')
        missing += [f'{t} ({sub.get_publisher_count()} publisher(s) matched, no message yet)'
                    for t, sub in self._inputs.items() if not self.counters.accepted.get(t)]
        return missing

    def _on_plan(self, data: bytes) -> None:
        """The whole plan: take it if it fits the run (sample period, length, lock-step: row 0
        at stamp 0), else refuse it with the reason (a good plan may follow)."""
        if not self._plan_missing:
            return
        reason, start_ns, dt_ns, fields = m.PLAN.decode(data)
        n = self.scenario.n_steps
        if reason is None and dt_ns != self.dt_ns:
            reason = (f'its sample period is {dt_ns} ns, the run\'s {self.dt_ns} ns '
                      f'({1e9 / self.dt_ns:g} Hz)')
        if reason is None and len(fields[0]) != n:
            reason = f'it has {len(fields[0])} samples, the run {n}'
        if reason is None and self.lockstep and start_ns != 0:
            reason = f'its sample 0 is stamped {start_ns} ns; lock-step sample 0 is stamped 0'
        if reason is not None:
            self.counters.reject(m.TOPIC_PLAN, 'wrong_plan')
            self._plan_info = f'refused a plan: {reason}'
            self.get_logger().error(f'refused the plan on {m.TOPIC_PLAN}: {reason}; waiting '
                                    f'for a plan of {n} samples at {self.dt_ns} ns')
            return
        import numpy as np
        self.allocator.set_plan(np.column_stack(fields))
        self._plan_missing = False
        self.count(m.TOPIC_PLAN)
        self.counters.state = 'running'
        self.get_logger().info(f'plan taken from {m.TOPIC_PLAN}: {n} samples, '
                               f'{n * self.dt_ns / 1e9:g} s, y_d {fields[0][0]:g} -> '
                               f'{fields[0][-1]:g} m')
        self.log_waiting(arrival=True)
        if self._v_pending is not None:
            self._try_publish_v()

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
        if self._plan_missing or not self._z.complete(t_ns):
            return
        z = self._z.pop('z')
        self._v_pending = None
        if self._needs_ref:
            v = self.allocator.output(z, self._z.pop('r'))
        else:
            v = self.allocator.output(z)
        self._pub_v.publish(m.ALLOCATION.encode(t_ns, v))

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

    def _on_reference(self, t_ns: int, r) -> None:
        self._z.put('r', t_ns, r)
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
