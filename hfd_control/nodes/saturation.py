"""Saturation handler node: ``(u1, u2, v̂) = saturation.step(u0_1, u0_2, v)`` for sample k.

It owns the null-space realisation ``u = u0 + C x_v`` and, with a force limit, the
receding-horizon correction that keeps the low-passed forces inside it (thesis §3.3.3,
re-designed: ``hfd_control.core.saturation``); its forecast is calibrated when the node starts
(``core.factory.calibrate``: an unconstrained offline run of the scenario, ~1 s at 10 kHz). The
node builds only the handler, its null-space map and that calibration, not the allocator.
"""
from typing import Any

from hfd_control.core.choices import BoundMethod
from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import authenticator
from hfd_control.nodes.base import HfdNode, node_main
from hfd_control.nodes.inputs import SampleInputs
from hfd_control.nodes.params import Param

SUMMARY = ('Saturation handler: once the nominal force u0[k] and the allocator command v[k] of '
           'sample k are in (lock-step), it adds the null-space re-assignment (and, with a force '
           'limit, the correction that keeps the low-passed forces inside it) and publishes the '
           'drive forces u[k] [N] and the applied v_applied[k] [N]. Free-running '
           '(lockstep:=false) it steps on each u0 with the newest v (0 N if none is recent).')
SUBSCRIBES = m.topic_docs(m.TOPIC_NOMINAL_FORCE, m.TOPIC_ALLOCATION)
PUBLISHES = m.topic_docs(m.TOPIC_FORCE_CMD, m.TOPIC_ALLOCATION_APPLIED, m.TOPIC_DIAGNOSTICS)


class SaturationNode(HfdNode):
    """Pairs ``u0[k]`` with ``v[k]`` and calls the saturation handler."""

    PARAMS = [
        Param('auth_key_file', '', 'shared HMAC key file (mode 0600): sign every '
              '/hfd/force_cmd (plant_sim / cia402_driver verify); empty = off', read_only=True),
        Param('units_file', '', 'drive units YAML of the CiA 402 drives this chain feeds (the '
              'cia402_driver\'s): each raw force limit becomes the smaller of the scenario\'s '
              'and the drive\'s force_limit_N; empty = the scenario\'s limits', read_only=True),
    ]

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('saturation', loop=loop, **kwargs)
        self._limit_to_drives(own_loop=loop is None)
        self.saturation = self.loop.saturation
        self._auth = authenticator(self.values['auth_key_file'])
        self._pub_u = self.sampled_publisher(m.TOPIC_FORCE_CMD)
        self._pub_va = self.sampled_publisher(m.TOPIC_ALLOCATION_APPLIED)
        # u0 = (u0_1, u0_2) [N], consumed by the step; v [N], the newest kept
        self._in = SampleInputs({'u0': (0.0, 0.0), 'v': 0.0})
        self.sampled_input(m.TOPIC_NOMINAL_FORCE, m.FORCE, self._on_nominal)
        self.sampled_input(m.TOPIC_ALLOCATION, m.ALLOCATION, self._on_allocation)
        self.counters.state = 'running'
        sat = self.scenario.saturation
        qp = sat.bound == BoundMethod.QP and sat.force_limit
        held = ' held by the allocator\'s QP' if qp else ''
        self.log_startup(f'saturation handler for allocator {self.scenario.allocator} (force '
                         f'limit {sat.force_limit} N low-passed{held}, raw limits '
                         f'{sat.raw_limit} N)')

    def _limit_to_drives(self, own_loop: bool) -> None:
        """``units_file``: saturate to what the drives carry (docs/real_drives.md). A node
        that builds its loop builds it on the scenario with those raw limits; a loop given by
        the caller (one Loop for the in-process graph) must have them already
        (:func:`hfd_control.cia402.units.limit_to_drives`), else the node refuses to start."""
        path = self.values['units_file']
        if not path:
            return
        from hfd_control.cia402.units import drive_raw_limits, load_config
        from hfd_control.core.factory import Loop
        raw = self.scenario.saturation.raw_limit
        limits, text = drive_raw_limits(raw, load_config(path), path)
        if limits != raw:
            if not own_loop:
                raise ValueError(f'saturation: the loop given has raw limits {raw} N, above '
                                 f'what the drives carry ({text}); build it on '
                                 f'cia402.units.limit_to_drives(scenario, ...)')
            self.loop = Loop(self.scenario.with_raw_limit(limits))
            self.scenario = self.loop.scenario
        self.get_logger().info(text)

    def _on_nominal(self, t_ns: int, u0) -> None:
        inputs = self._in
        if inputs.put('u0', t_ns, u0):
            self._step()
        elif not self.lockstep:
            v_ns = inputs.stamp['v']
            if v_ns is None or t_ns - v_ns > self.time.max_age_ns:
                inputs.value['v'] = 0.0
            self._step()

    def _on_allocation(self, t_ns: int, v) -> None:
        if self._in.put('v', t_ns, v[0]) and self.lockstep:
            self._step()

    def diagnostic_values(self):
        """Samples where the force bounds could not all be met (core counter)."""
        from hfd_control.core.simulation import saturation_counters
        return list(saturation_counters(self.saturation).items())

    def _step(self) -> None:
        inputs = self._in
        t_ns = inputs.stamp['u0']
        inputs.consume('u0')
        u0_1, u0_2 = inputs.value['u0']
        u1, u2, v_applied = self.saturation.step(u0_1, u0_2, inputs.value['v'])
        data = m.FORCE.encode(t_ns, u1, u2)
        self._pub_u.publish(data if self._auth is None else self._auth.sign(data))
        self._pub_va.publish(m.APPLIED.encode(t_ns, v_applied))


def main(args=None) -> int:
    """Entry point of ``saturation``."""
    return node_main(SaturationNode, 'saturation', SUMMARY, SUBSCRIBES, PUBLISHES, args)


if __name__ == '__main__':
    raise SystemExit(main())
