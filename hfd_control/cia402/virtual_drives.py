"""Simulated drives for a lock-step driver in the same process, without ROS (issue 20, item 5).

The hardware driver node does not start a simulator: whoever runs it without hardware starts
the drives beside it on the same bus. In one process that is python-can's ``virtual`` bus
(a channel name shared within the process): the in-process runner
(``hfd_sim.run --backend ros --plant cia402``) and the node tests call
:func:`start_virtual_drives` before they build the driver on the same channel, and stop the
drives after they destroyed it (it disables them over the bus). Across processes the drives
run as ``python -m hfd_control.cia402.sim_drives`` on ``hfd_udp`` (docs/real_drives.md).
"""
from __future__ import annotations

from typing import Any, Optional

from .sim_drive import SimulatedDrivePair
from .units import load_config

#: python-can's in-process bus.
VIRTUAL = 'virtual'


def start_virtual_drives(loop: Any, channel: str,
                         units_file: Optional[str] = None) -> SimulatedDrivePair:
    """The screw drive and the linear motor (``DriveClock.SYNC``: one plant sample per SYNC)
    on the virtual bus ``channel``, moving ``loop.plant`` under ``loop.disturbance`` for the
    scenario's ``n_steps`` samples; units and node ids of ``units_file`` (None:
    config/cia402.yaml), as the driver reads them. Started: the caller stops it."""
    n_steps = int(loop.scenario.n_steps)
    return SimulatedDrivePair(load_config(units_file or None), loop.plant,
                              loop.disturbance[:n_steps], interface=VIRTUAL,
                              channel=channel).start()
