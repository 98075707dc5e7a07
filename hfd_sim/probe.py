"""The observer node of a graph of node processes: the run's signals and counters from topics.

:class:`Probe` subscribes to ``/hfd/reference``, ``/hfd/joint_states``, ``/hfd/nominal_force``,
``/hfd/force_cmd``, ``/hfd/proxy`` and ``/hfd/diagnostics`` and stores each signal by its sample
index ``k = stamp / dt`` in the :class:`~hfd_control.core.simulation.SampleLog` the in-process
runner's blocks fill (:func:`hfd_sim.recording.blank_log`), the saturation and allocator
counters from the diagnostics of the nodes, and the wall time from the first joint state to the
last force command.
"""
from __future__ import annotations

import time
from typing import Any, Dict, Optional

import numpy as np

from hfd_control.core.choices import PROXY_ALLOCATORS
from hfd_control.core.simulation import counters_from_values
from hfd_sim.recording import blank_log


class Probe:
    """Subscribes to the signals the metrics need and stores them by sample index."""

    def __init__(self, sc, disturbance, ctx):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        from hfd_control.nodes import messages as m
        self.m = m
        self.n = sc.n_steps
        self.dt_ns = m.dt_to_ns(sc.dt)
        self.log = blank_log(sc, disturbance)
        self.seen_u = np.zeros(self.n, dtype=bool)
        self.got = {'ref': 0, 'z': 0, 'u': 0, 'proxy': 0}
        self.t_first: Optional[float] = None
        self.t_last: Optional[float] = None
        self.counters: Dict[str, Any] = counters_from_values({})
        self.allocator: Dict[str, Any] = {}
        self.diag_after_end = 0
        self.last_status: Dict[str, str] = {}
        self.node = Node('hfd_probe', context=ctx)
        sub = self.node.create_subscription
        sub(JointState, m.TOPIC_REFERENCE, self._on_ref, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_JOINT_STATES, self._on_z, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_FORCE_CMD, self._on_u, m.SAMPLED_QOS, raw=True)
        sub(JointState, m.TOPIC_NOMINAL_FORCE, self._on_u0, m.SAMPLED_QOS, raw=True)
        self.want_proxy = sc.allocator in PROXY_ALLOCATORS
        # always subscribed: plant_sim waits for `extra_subscribers` on the proxy too
        sub(JointState, m.TOPIC_PROXY, self._on_proxy, m.SAMPLED_QOS, raw=True)
        sub(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diag, m.DIAGNOSTICS_QOS)

    @property
    def wall_s(self) -> float:
        """From the first joint state to the last force command received [s]."""
        return self.t_last - self.t_first

    def _take(self, codec, data):
        reason, t_ns, values = codec.decode(data)
        k = t_ns // self.dt_ns
        return (values, k) if reason is None and 0 <= k < self.n else (None, k)

    def _on_ref(self, data):
        values, k = self._take(self.m.REFERENCE, data)
        if values:
            self.log.y_d[k] = values[0]
            self.got['ref'] += 1

    def _on_z(self, data):
        if self.t_first is None:
            self.t_first = time.perf_counter()
        values, k = self._take(self.m.JOINT_STATES, data)
        if values:
            self.log.z[k] = values
            self.got['z'] += 1

    def _on_u0(self, data):
        values, k = self._take(self.m.FORCE, data)
        if values:
            self.log.u0[k] = values

    def _on_u(self, data):
        values, k = self._take(self.m.FORCE, data)
        if values:
            self.log.u[k] = values
            self.seen_u[k] = True
            self.got['u'] += 1
            if self.got['u'] == self.n:
                self.t_last = time.perf_counter()

    def _on_proxy(self, data):
        values, k = self._take(self.m.PROXY, data)
        if values:
            self.log.proxy[k] = values
            self.got['proxy'] += 1

    def _on_diag(self, msg):
        from hfd_control.nodes.diagnostics import parse_counts
        for st in msg.status:
            self.last_status[st.name] = st.message + ' ' + ', '.join(
                f'{kv.key}={kv.value}' for kv in st.values if kv.key != 'state')
            if st.name == 'hfd/allocator' and self.t_last is not None:
                values, _ = parse_counts(st)      # malformed values are left out
                if 'u0_model_mismatches' in values:
                    raw = {kv.key: kv.value for kv in st.values}
                    try:
                        found = [float(x) for x in str(raw.get('harmonics_hz', '')).split()]
                    except ValueError:
                        found = []
                    self.allocator = {
                        'u0_model_mismatches': int(values['u0_model_mismatches']),
                        'harmonics_hz': found}
                    if 'controller_switches' in values:      # forecast: agnostic
                        self.allocator['controller_switches'] = values['controller_switches']
                    if 'late_identifications' in values:
                        self.allocator['late_identifications'] = values['late_identifications']
                    if 'late_fits' in values:                # forecast: agnostic
                        self.allocator['late_fits'] = values['late_fits']
                    if 'bound_qp_solves' in values:          # saturation.bound: qp
                        for key in ('bound_qp_solves', 'bound_qp_failures',
                                    'bound_infeasible_samples',
                                    'bound_raw_infeasible_samples'):
                            self.allocator[key] = values.get(key)
                        try:
                            self.allocator['bound_max_excess_N'] = float(
                                raw['bound_max_excess_N'])
                        except (KeyError, ValueError):
                            pass
            if st.name == 'hfd/saturation':
                values, _ = parse_counts(st)      # malformed values are left out
                if self.t_last is not None:
                    raw = {kv.key: kv.value for kv in st.values}
                    try:
                        values['raw_clamp_max_N'] = float(raw['raw_clamp_max_N'])
                    except (KeyError, ValueError):
                        pass
                    self.counters = counters_from_values(values)
                    self.diag_after_end += 1

    def complete(self) -> bool:
        g = self.got
        return (g['u'] >= self.n and g['z'] >= self.n and g['ref'] >= self.n
                and (not self.want_proxy or g['proxy'] >= self.n))
