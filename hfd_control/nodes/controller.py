"""Nominal controller node: ``u0[k] = controller.step(y_d[k], v_d[k], a_d[k], z2[k])``."""
from typing import Any, Optional

from hfd_control.nodes import messages as m
from hfd_control.nodes.base import HfdNode, node_main
from hfd_control.nodes.inputs import SampleInputs

SUMMARY = ('Nominal controller (rigid-body feedforward + PID on the table error, thesis '
           'eq. 3.37-3.38). In lock-step it steps once both /hfd/joint_states and /hfd/reference '
           'of sample k are in and publishes the nominal forces u0[k] [N] stamped k; free-running '
           '(lockstep:=false) it steps on each joint state with the reference of its stamp '
           'when the trajectory is in step (it answered the previous joint state), else at once '
           'with the newest reference; a '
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
        # z = (z1, z2 [m], ż1, ż2 [m/s]) (the PID uses z2; a Ch. 2 state feedback all of it),
        # ref = (y_d [m], v_d [m/s], a_d [m/s^2]); z is consumed by the step, ref is kept
        self._in = SampleInputs({'z': (0.0, 0.0, 0.0, 0.0), 'ref': (0.0, 0.0, 0.0)})
        self._full_state = self.controller.full_state      # protocols.Controller
        # Ch. 2 state feedback under an allocator: u[k-1] must be in before sample k is stepped
        self._track = self.controller.null_motion is not None
        self._stepped_ns: Optional[int] = None    # stamp of the last stepped sample
        self._applied_ns: Optional[int] = None    # stamp of the last u fed to the controller
        # free-running: the stamp of the previous joint state, and whether the newest one
        # waits for the reference of its own stamp (see _on_joint_states)
        self._previous_z_ns: Optional[int] = None
        self._deferred = False
        # free-running: the inputs of the last stepped sample (t_ns, y_d, v_d, a_d, z)
        self._last: Optional[tuple] = None
        self.gap_steps = 0          # samples stepped through (never seen: feedback lost)
        if self._track:
            self.sampled_input(m.TOPIC_FORCE_CMD, m.FORCE, self._on_force_cmd)
        self.sampled_input(m.TOPIC_JOINT_STATES, m.JOINT_STATES, self._on_joint_states)
        self.sampled_input(m.TOPIC_REFERENCE, m.REFERENCE, self._on_reference)
        self.counters.state = 'running'
        self.log_startup(f'nominal controller {type(self.controller).__name__} (feedforward '
                         f'{self.scenario.nominal.feedforward}, feedback '
                         f'{self.scenario.nominal.feedback})')

    def _on_joint_states(self, t_ns: int, z) -> None:
        previous, self._previous_z_ns = self._previous_z_ns, t_ns
        if self._in.put('z', t_ns, z):
            if self._waits_for_u():
                return
            self._step()
        elif not self.lockstep:
            # free-running, the trajectory triggered by joint states: when it answered the
            # previous one, the reference of this sample is on its way (it is computed from
            # this joint state, so it arrives after it): step when it comes. Stepping now on
            # the previous reference lags y_d one sample (v_d dt of false error), and after
            # samples the chain never saw (feedback lost) it jumps back by as many: a kick of
            # the PID's derivative (hundreds of N at 10 mm/s). A reference that did not come by
            # the next joint state is stale: that one steps at once (hold logic in _step).
            # The first joint state (sample 0, no reference yet) waits for its reference too:
            # stepping needs one, and the driver starts its cycle on the answer to sample 0.
            ref_ns = self._in.stamp['ref']
            if not self._deferred and (ref_ns is None or ref_ns == previous):
                self._deferred = True
                return
            if ref_ns is not None:
                self._step()

    def _on_reference(self, t_ns: int, ref) -> None:
        if self._in.put('ref', t_ns, ref) and (self.lockstep or self._deferred):
            if self._waits_for_u():
                return
            self._step()

    def _waits_for_u(self) -> bool:
        """Lock-step with allocation tracking: the applied u of the last stepped sample is not
        in yet (it arrives from the saturation node, the next z from the plant)."""
        return (self._track and self.lockstep and self._stepped_ns is not None
                and self._applied_ns != self._stepped_ns)

    def _on_force_cmd(self, t_ns: int, u) -> None:
        if t_ns != self._stepped_ns:          # free-running: a u of an older sample
            return
        self.controller.applied(u[0], u[1])
        self._applied_ns = t_ns
        if self._in.complete(self._in.stamp['z']):
            self._step()

    def _step(self) -> None:
        inputs = self._in
        t_ns = inputs.stamp['z']
        inputs.consume('z')
        self._deferred = False
        self._stepped_ns = t_ns
        y_d, v_d, a_d = inputs.value['ref']
        if not self.lockstep:
            r_ns = inputs.stamp['ref']
            age_ns = t_ns - r_ns
            if age_ns > self.time.max_age_ns:
                # free-running on a reference that stopped: hold where it was, no feedforward
                v_d = a_d = 0.0
                self.reject(m.TOPIC_REFERENCE, 'stale_hold', r_ns)
                self.counters.state = (f'holding y_d = {y_d:.6g} m: the newest '
                                       f'{m.TOPIC_REFERENCE} is {age_ns / 1e9:.3f} s old '
                                       f'(> max_stamp_age_s)')
            elif self.counters.state != 'running':
                self.counters.state = 'running'
        z = inputs.value['z']
        if not self.lockstep and not self._track:
            self._step_through_gap(t_ns, y_d, v_d, a_d, z, inputs.stamp['ref'] == t_ns)
        if self._full_state:
            u0_1, u0_2 = self.controller.step_z(y_d, v_d, a_d, z)
        else:
            u0_1, u0_2 = self.controller.step(y_d, v_d, a_d, z[1])
        self._pub.publish(m.FORCE.encode(t_ns, u0_1, u0_2))

    def _step_through_gap(self, t_ns: int, y_d: float, v_d: float, a_d: float, z,
                          in_step: bool) -> None:
        """Free-running: samples the chain never saw (the driver lost the drives' feedback,
        or its cycle missed periods) between the last stepped one and ``t_ns`` are stepped
        through with the inputs interpolated linearly, their outputs discarded: the discrete
        controller (designed for a uniform dt) then sees the error move over the samples it
        moved in, not in one. Stepped once over a j-sample gap, the PID's derivative takes the
        whole change of e as one sample's: 1.9e7 N/m x 35 µm = 650 N at the 1 kHz preset,
        measured at a 4-period stall (docs/real_drives.md). At most max_stamp_lead_s, and only
        between samples stepped with their own reference (``in_step``; a stale reference is
        held, not interpolated)."""
        last, self._last = self._last, ((t_ns, y_d, v_d, a_d, z) if in_step else None)
        if last is None or not in_step:
            return
        gap = (t_ns - last[0]) // self.dt_ns
        if not 1 < gap <= self.time.max_lead_ns // self.dt_ns:
            return
        _, y0, v0, a0, z0 = last
        for i in range(1, gap):
            w = i / gap
            zi = tuple(p + w * (q - p) for p, q in zip(z0, z))
            yi, vi, ai = y0 + w * (y_d - y0), v0 + w * (v_d - v0), a0 + w * (a_d - a0)
            if self._full_state:
                self.controller.step_z(yi, vi, ai, zi)
            else:
                self.controller.step(yi, vi, ai, zi[1])
        self.gap_steps += gap - 1


def main(args=None) -> int:
    """Entry point of ``controller``."""
    return node_main(ControllerNode, 'controller', SUMMARY, SUBSCRIBES, PUBLISHES, args)


if __name__ == '__main__':
    raise SystemExit(main())
