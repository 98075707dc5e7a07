"""Master ↔ simulated drives on the python-can virtual bus: NMT, SDO, PDO mapping, SYNC cycle.

Reference model: the same TwoMassPlant stepped directly with the forces quantised the way the
drive quantises them (round to per mille of rated torque) and positions floored to encoder
counts; the bus must reproduce it exactly (float equality up to 1e-12 relative).
"""
import dataclasses

import numpy as np
import pytest

from cia402_rig import RATE_HZ, Rig, unique_channel
from hfd_control.cia402 import od
from hfd_control.cia402.driver import Cia402Driver
from hfd_control.cia402.errors import BusError
from hfd_control.cia402.sim_drive import SimulatedDrivePair
from hfd_control.cia402.state_machine import DriveState
from hfd_control.cia402.units import load_config
from hfd_control.core.plant import PlantParams, TwoMassPlant


@pytest.fixture
def rig():
    r = Rig('bus')
    yield r
    r.close()


def test_start_up_reaches_operation_enabled_at_rest(rig):
    fb = rig.fb0
    assert fb.k == 0 and fb.states == (DriveState.OPERATION_ENABLED,) * 2
    assert fb.position_m == (0.0, 0.0)       # counts at enable are the zero (offsets 123456...)
    for drive in rig.sim.drives:
        assert drive.node.nmt.state == 'OPERATIONAL'
        assert drive.mode == od.MODE_CYCLIC_SYNC_TORQUE
        assert drive.position_counts == drive.offset_counts != 0


def test_pdo_mapping_written_by_the_master(rig):
    for drive in rig.sim.drives:
        nid = drive.node.id
        assert drive.rpdo == {0x200 + nid: [(0x6040, 0, 16), (0x6071, 0, 16)]}
        assert drive.tpdo == [(0x180 + nid, 1, [(0x6041, 0, 16), (0x6064, 0, 32)]),
                              (0x280 + nid, 1, [(0x606C, 0, 32), (0x6077, 0, 16)])]
        assert drive._int(od.MAX_TORQUE) == drive.axis.max_torque_per_mille
        assert drive._int(od.COMM_CYCLE_PERIOD) == 1000                      # µs at 1 kHz


def test_sdo_reads_live_values(rig):
    node = rig.driver.master.nodes[1]
    assert node.sdo[od.STATUSWORD].raw & 0x6F == 0x27          # operation enabled
    assert node.sdo[od.POSITION_ACTUAL].raw == rig.sim.drives[1].position_counts
    assert node.sdo[od.MOTOR_RATED_TORQUE].raw == 120000       # mN, 120 N rated


def test_cycle_matches_directly_quantised_plant(rig):
    """Forces and positions through the bus equal the plant stepped with quantised values."""
    ref = TwoMassPlant(PlantParams(), 1.0 / RATE_HZ)
    sd, lm = rig.config.axes
    rng = np.random.default_rng(0)
    for k in range(200):
        u = (float(rng.uniform(-100, 100)), float(rng.uniform(-50, 50)))
        rig.sup.submit_command(*u)
        fb = rig.driver.step()
        q = (sd.force_from_drive(sd.force_to_drive(u[0])),
             lm.force_from_drive(lm.force_to_drive(u[1])))
        ref.update(q[0], q[1], 0.0)
        z1, z2, _, _ = ref.output()
        assert fb.k == k + 1
        assert fb.force_N == pytest.approx(q, rel=1e-12, abs=1e-12)
        assert fb.position_m[0] == pytest.approx(sd.position_from_drive(
            sd.position_to_drive(z1)), abs=1e-15)
        assert fb.position_m[1] == pytest.approx(lm.position_from_drive(
            lm.position_to_drive(z2)), abs=1e-15)
        assert abs(fb.position_m[1] - z2) <= lm.metres_per_count
    assert rig.plant.x == pytest.approx(ref.x, rel=1e-12, abs=1e-18)


def test_rated_torque_mismatch_refused():
    cfg = load_config()
    channel = unique_channel('rated')
    drive_cfg = dataclasses.replace(cfg, linear_motor=dataclasses.replace(cfg.linear_motor,
                                                                          rated=150.0))
    sim = SimulatedDrivePair(drive_cfg, TwoMassPlant(PlantParams(), 1e-3), channel=channel)
    sim.start()
    driver = Cia402Driver(cfg, RATE_HZ, interface='virtual', channel=channel)
    try:
        with pytest.raises(BusError, match='0x6076 = 150000 but the units file says 120000'):
            driver.start()
    finally:
        driver.shutdown()
        sim.stop()


def test_no_drive_on_the_bus_is_a_clear_error():
    cfg = load_config()
    driver = Cia402Driver(dataclasses.replace(cfg, bus=dataclasses.replace(
        cfg.bus, sdo_timeout_s=0.05)), RATE_HZ, interface='virtual',
        channel=unique_channel('empty'))
    try:
        with pytest.raises(BusError, match='node 1: SDO read 0x1000 failed'):
            driver.start()
    finally:
        driver.shutdown()


def test_fault_at_power_up_gets_one_reset():
    cfg = load_config()
    channel = unique_channel('powerup')
    sim = SimulatedDrivePair(cfg, TwoMassPlant(PlantParams(), 1e-3), channel=channel).start()
    sim.drives[0].machine.state = DriveState.FAULT
    driver = Cia402Driver(cfg, RATE_HZ, interface='virtual', channel=channel)
    try:
        assert driver.start().states == (DriveState.OPERATION_ENABLED,) * 2
    finally:
        driver.shutdown()
        sim.stop()
