"""The ``cia402_driver`` node's start-up parameters as one checked object, without ROS.

The node turns its read-only parameters into one :class:`DriverSettings` in one place
(issue 20, item 5); what can change while it runs (``step_timeout_s``, ``stall_timeout_s``,
``max_stamp_lead_s``) stays in the node's live parameter values. Bad values raise one
``ValueError`` naming what was wrong and what is allowed.
"""
from __future__ import annotations

import enum
import os
import time
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .realtime import GcMode, RealtimeRequest


class CycleMode(str, enum.Enum):
    """Free-running: where the bus cycle runs (docs/real_drives.md)."""

    THREAD = 'thread'     # its own real-time thread (timing diagnostics, policy, rt_*)
    CHAIN = 'chain'       # that thread also steps the co-located chain (intra-process bus)
    TIMER = 'timer'       # a steady timer of the executor


class GraphWait(str, enum.Enum):
    """What the driver waits for before it enables the drives."""

    LOCKSTEP = 'lockstep'   # every endpoint of the lock-step graph
    OWN = 'own'             # its own endpoints only


#: Why ``simulate_drives`` is refused, and what to do instead (docs/cia402_drives.md).
SIMULATE_DRIVES_REMOVED = (
    'cia402_driver: simulate_drives was removed (issue 20): the hardware driver no longer '
    'starts simulated drives. Start them beside it on the same bus: in one process with '
    '"python -m hfd_sim.run --backend ros --plant cia402" (the runner puts them on '
    'python-can\'s virtual bus), or in their own process with "python -m '
    'hfd_control.cia402.sim_drives --channel 47000" and the driver\'s '
    'interface:=hfd_udp channel:="\'47000\'" (docs/cia402_drives.md)')


@dataclass(frozen=True)
class DriverSettings:
    """The read-only parameters of ``cia402_driver`` (see its ``--help``)."""

    units_file: Optional[str]     # drive units YAML; None = config/cia402.yaml
    interface: Optional[str]      # python-can interface; None = the units file's
    channel: Optional[str]        # python-can channel; None = the units file's
    lockstep: bool                # True: one cycle per command (simulation)
    wait_for_graph: GraphWait
    cycle: CycleMode              # free-running only
    realtime: RealtimeRequest     # free-running cycle thread

    @property
    def chain(self) -> bool:
        """Free-running with ``cycle: chain`` (read -> update of the chain -> write)."""
        return not self.lockstep and self.cycle is CycleMode.CHAIN

    @property
    def timer(self) -> bool:
        """Free-running on the executor's steady timer."""
        return not self.lockstep and self.cycle is CycleMode.TIMER

    @classmethod
    def from_values(cls, values: Mapping[str, Any], lockstep: bool,
                    intra_process: bool = False) -> 'DriverSettings':
        """From the node's parameter values; ``intra_process``: the node has a bus of
        co-located nodes (``cycle: chain`` needs one)."""
        if values.get('simulate_drives'):
            raise ValueError(SIMULATE_DRIVES_REMOVED)
        settings = cls(units_file=values['units_file'] or None,
                       interface=values['interface'] or None,
                       channel=values['channel'] or None, lockstep=bool(lockstep),
                       wait_for_graph=GraphWait(values['wait_for_graph']),
                       cycle=CycleMode(values['cycle']), realtime=realtime_request(values))
        if settings.chain and not intra_process:
            raise ValueError("cia402_driver: cycle 'chain' steps the co-located chain on the "
                             "cycle thread and needs the nodes in this process on an "
                             "intra-process bus (hfd_sim.inprocess.make_bus); without one "
                             "use cycle 'thread'")
        return settings


def realtime_request(values: Mapping[str, Any]) -> RealtimeRequest:
    """The ``rt_*`` parameters as a request (bad values: one error naming what is allowed)."""
    text = str(values['rt_cpus'])
    try:
        cpus = frozenset(int(c) for c in text.split(',') if c.strip())
    except ValueError:
        raise ValueError(f"cia402_driver: rt_cpus must be comma-separated CPU numbers (e.g. "
                         f"'1' or '0,1'), got {text!r}") from None
    try:
        return RealtimeRequest(int(values['rt_priority']), cpus, bool(values['rt_lock_memory']),
                               GcMode(values['rt_gc']))
    except ValueError as exc:
        raise ValueError(f'cia402_driver: {exc}') from None


def process_age_s() -> float:
    """Seconds since this process started (Linux ``/proc``; 0 where unknown)."""
    try:
        with open('/proc/self/stat') as f:
            start_ticks = int(f.read().rsplit(')', 1)[1].split()[19])
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME)
                   - start_ticks / os.sysconf('SC_CLK_TCK'))
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0
