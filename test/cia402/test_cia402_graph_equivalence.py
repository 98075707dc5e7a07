"""The reference scenario at 1 kHz through cia402_driver + simulated drives vs plant_sim.

1. Exactness: the graph through the driver equals the offline core loop with the drive-unit
   quantisers inserted (position floored to encoder counts before the controller, forces
   rounded to per mille of rated torque before the plant) to 1e-9 relative: the CANopen path
   adds nothing but quantisation.
2. Tolerance vs plant_sim (a-priori, hfd_control/cia402/quantisation.py): max and RMS error
   within the hard bound B_e = ‖T‖₁ q_z + ‖G2 S‖₁ q2/2 + ‖G1 S‖₁ q1/2 (4.7 µm at 1 kHz);
   powers within (2 rms(u) σ_Δu + σ_Δu²)/Km².

Allocator 'none' for the exactness check. PB without a raw limit commands |u1| up to ~900 N,
beyond the screw drive's 444 N, which the driver rightly rejects (OUT_OF_RANGE); with the raw
limit (the default, issue 9) PB and the optimal allocator run through it (last test).
"""
import os

import numpy as np
import pytest

from hfd_control.cia402.pid_design import PRESETS
from hfd_control.cia402.quantisation import quantisation_bounds
from hfd_control.cia402.units import load_config
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import build_loop, result_metrics, run_loop

pytest.importorskip('rclpy')

SCENARIO = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios',
                        'cia402_1khz.yaml')
KEYS = ('max_err_um', 'rms_err_um', 'P1_W', 'P2_W', 'P_total_W')


def next_domain() -> int:
    from ros_support import next_domain as _next
    return _next('cia402')


class _QuantisedController:
    """The controller sees z2 as the driver reports it (encoder counts)."""

    def __init__(self, block, axis):
        self._b, self._q = block, axis.quantise_position

    def step(self, y_d, v_d, a_d, z2):
        return self._b.step(y_d, v_d, a_d, self._q(z2))


class _QuantisedPlant:
    """The plant gets the forces the drives apply (per mille of rated torque)."""

    def __init__(self, block, axes):
        self._b, self._q1, self._q2 = block, axes[0].quantise_force, axes[1].quantise_force

    def output(self):
        return self._b.output()

    def update(self, u1, u2, d):
        self._b.update(self._q1(u1), self._q2(u2), d)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    from hfd_sim.graph import run_ros
    sc = load_scenario(SCENARIO, allocator='none')
    cfg = load_config()
    loop = build_loop(sc)
    inner = loop.plant
    loop.controller = _QuantisedController(loop.controller, cfg.linear_motor)
    loop.plant = _QuantisedPlant(inner, cfg.axes)
    log = run_loop(loop)
    log.u[:, 0] = [cfg.screw_drive.quantise_force(u) for u in log.u[:, 0]]
    log.u[:, 1] = [cfg.linear_motor.quantise_force(u) for u in log.u[:, 1]]
    replica = result_metrics(sc, log, inner)
    replica['rms_u'] = np.sqrt(np.mean(log.u ** 2, axis=0))
    return dict(sc=sc, cfg=cfg, replica=replica,
                cia402=run_ros(sc, plant='cia402', domain_id=next_domain()),
                sim=run_ros(sc, domain_id=next_domain()))


def test_driver_path_is_the_quantised_loop_exactly(runs):
    for key in KEYS:
        assert runs['cia402'][key] == pytest.approx(runs['replica'][key], rel=1e-9), key
    assert runs['cia402']['steps'] == runs['sim']['steps'] == 5620


def test_same_tracking_and_power_as_plant_sim_within_quantisation(runs):
    sc, cfg = runs['sc'], runs['cfg']
    b = quantisation_bounds(PRESETS[1000.0], 1000.0, cfg)
    hw, sim = runs['cia402'], runs['sim']
    bound_um = b.error_bound_m * 1e6
    assert bound_um < 8.0              # 7.95 µm at 1 kHz (40 Hz preset; 4.74 µm before issue 17)
    assert abs(hw['max_err_um'] - sim['max_err_um']) <= bound_um
    assert abs(hw['rms_err_um'] - sim['rms_err_um']) <= bound_um
    tol1, tol2 = b.power_tolerance_W(runs['replica']['rms_u'],
                                     (sc.motors.Km1, sc.motors.Km2))
    assert abs(hw['P1_W'] - sim['P1_W']) <= tol1
    assert abs(hw['P2_W'] - sim['P2_W']) <= tol2
    print(f"\n1 kHz none: plant_sim {sim['max_err_um']:.3f}/{sim['rms_err_um']:.3f} um "
          f"{sim['P_total_W']:.4f} W; cia402 {hw['max_err_um']:.3f}/{hw['rms_err_um']:.3f} um "
          f"{hw['P_total_W']:.4f} W; tolerances {bound_um:.2f} um, {tol1:.2e} W, {tol2:.3f} W")


@pytest.mark.parametrize('allocator', ['pb', 'optimal'])
def test_null_space_allocators_run_through_the_driver(allocator):
    # issue 9: with the raw limit (444 N on the screw drive, the driver's force_limit_N) PB and
    # the optimal allocator run through the driver to the end without a fault; tracking within
    # 2 % of plant_sim, power within 2 % or within the quantisation's a-priori tolerance
    # issue 17: through the driver the chain saturates to what the drives carry
    # (limit_to_drives: u2 400 N of config/cia402.yaml, not the scenario's 1000 N), so
    # plant_sim runs the same scenario with those limits
    from hfd_control.cia402.units import limit_to_drives
    from hfd_sim.graph import run_ros
    sc = limit_to_drives(load_scenario(SCENARIO, allocator=allocator))[0]
    cfg = load_config()
    hw = run_ros(sc, plant='cia402', domain_id=next_domain())
    sim = run_ros(sc, domain_id=next_domain())
    assert hw['steps'] == sim['steps'] == 5620                 # no fault stopped the run
    assert hw['max_raw_force_N'][0] <= 444.0 and hw['max_raw_force_N'][1] <= 400.0
    for key in ('max_err_um', 'rms_err_um'):
        assert hw[key] == pytest.approx(sim[key], rel=0.02), key
    b = quantisation_bounds(PRESETS[1000.0], 1000.0, cfg)
    km = (sc.motors.Km1, sc.motors.Km2)
    rms_u = np.array([km[0] * np.sqrt(hw['P1_W']), km[1] * np.sqrt(hw['P2_W'])])  # eq. 3.31
    tol1, tol2 = b.power_tolerance_W(rms_u, km)
    assert abs(hw['P_total_W'] - sim['P_total_W']) <= max(0.02 * sim['P_total_W'], tol1 + tol2)
    print(f"\n1 kHz {allocator}: plant_sim {sim['max_err_um']:.3f}/{sim['rms_err_um']:.3f} um "
          f"{sim['P_total_W']:.4f} W; cia402 {hw['max_err_um']:.3f}/{hw['rms_err_um']:.3f} um "
          f"{hw['P_total_W']:.4f} W; 2 % = {0.02 * sim['P_total_W']:.4f} W, quantisation "
          f"{tol1 + tol2:.4f} W")
