"""Test rig: a Cia402Driver against a SimulatedDrivePair on a python-can virtual bus whose
channel name is unique per rig (virtual buses with the same name in one process share frames)."""
import dataclasses
import itertools
import os

from hfd_control.cia402.driver import Cia402Driver
from hfd_control.cia402.sim_drive import SimulatedDrivePair
from hfd_control.cia402.units import load_config
from hfd_control.core.plant import PlantParams, TwoMassPlant

RATE_HZ = 1000.0
_ids = itertools.count()


def fail_next_exchange(master, times: int = 1) -> None:
    """Make the next ``times`` cycle exchanges of ``master`` raise what python-can raises when
    the SocketCAN send buffer is full."""
    import can
    real = master.exchange
    left = {'n': times}

    def exchange(cws, torques, timeout_s=None):
        if left['n']:
            left['n'] -= 1
            raise can.CanOperationError('Failed to transmit: No buffer space available')
        return real(cws, torques, timeout_s)
    master.exchange = exchange


def unique_channel(tag: str) -> str:
    return f'test_{tag}_{os.getpid()}_{next(_ids)}'


class Rig:
    def __init__(self, tag: str, disturbance=None, **safety):
        cfg = load_config()
        if safety:
            cfg = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, **safety))
        self.config = cfg
        self.channel = unique_channel(tag)
        self.plant = TwoMassPlant(PlantParams(), 1.0 / RATE_HZ)
        self.sim = SimulatedDrivePair(cfg, self.plant, disturbance, channel=self.channel).start()
        self.driver = Cia402Driver(cfg, RATE_HZ, interface='virtual', channel=self.channel)
        self.sup = self.driver.supervisor
        self.fb0 = self.driver.start()

    @property
    def applied(self):
        """Per-mille torques the simulated drives apply until the next SYNC."""
        return tuple(d.torque_per_mille for d in self.sim.drives)

    def steps(self, n, u=None, y_d=None):
        out = []
        for _ in range(n):
            if u is not None:
                self.sup.submit_command(*u)
            if y_d is not None:
                self.sup.submit_reference(y_d)
            fb = self.driver.step()
            out.append((fb, self.applied))
        return out

    def close(self):
        self.driver.shutdown()
        self.sim.stop()
