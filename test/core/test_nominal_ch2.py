"""Ch. 2 nominal controllers in the scenario and the offline loop (core.nominal_ch2)."""
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.nominal import NominalController
from hfd_control.core.nominal_ch2 import Ch2Controller, build_nominal, with_controller
from hfd_control.core.scenario import load_scenario, scenario_from_dict
from hfd_control.core.simulation import build_loop, run_loop

CH2 = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'thesis_ch2_machining.yaml'


def test_machining_scenario_file():
    sc = load_scenario(CH2)
    # §2.5.2: 15 mm at 300 mm/min with 62.5 mm/s², 3125 mm/s³, 6.25e5 mm/s⁴
    assert sc.trajectory.stroke == pytest.approx(0.015)
    assert sc.trajectory.velocity == pytest.approx(0.005)
    assert sc.duration == pytest.approx(3.0 + 0.08 + 0.02 + 0.005)
    # eq. (2.48): d2 = 200 + 200 sin(120πt) -> 200 + 200 cos(120πt − π/2)
    h = sc.disturbance.harmonics[0]
    assert (sc.disturbance.dc, h.amplitude, h.frequency) == (200.0, 200.0, 60.0)
    assert h.phase == pytest.approx(-np.pi / 2)
    assert sc.nominal.feedback == 'state' and sc.nominal.gains == 'ee_direct'
    assert sc.rate_hz == 10000.0


def test_default_scenario_keeps_the_table_3_1_controller():
    # RB FF + PID builds the unchanged NominalController (the Table 3.2 runs stay bit-identical)
    sc = load_scenario()
    assert sc.nominal.is_thesis_ch3
    assert type(build_nominal(sc)) is NominalController
    assert type(build_nominal(with_controller(load_scenario(CH2), 'pid'))) is NominalController
    neo = scenario_from_dict({'controller': {'feedforward': 'neo', 'k_ff': 100.0}})
    assert type(build_nominal(neo)) is Ch2Controller


@pytest.mark.parametrize('data, fragment', [
    ({'controller': {'feedforward': 'zpetc'}}, 'controller.feedforward must be one of rb, neo'),
    ({'controller': {'k_ff': 'x'}}, "controller.k_ff must be a number, got 'x'"),
    ({'controller': {'k_ff': -3.0}}, 'controller.k_ff must be a finite number >= 0'),
    ({'controller': {'feedback': 'lqr'}}, 'controller.feedback must be one of pid, state'),
    ({'controller': {'gains': 'best'}}, 'controller.gains must be one of full, ee_direct'),
    ({'controller': {'K': [[1.0, 2.0]]}}, 'controller.K must be a 2x5 list of numbers'),
])
def test_bad_nominal_fields(data, fragment):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert fragment in str(exc.value)


def test_given_K_and_pid_fields_together():
    K = [[1e8, -3e6, 1e8, 3e4, 2e5], [4e9, -1e7, 3e7, -3e5, 1.4e5]]
    sc = scenario_from_dict({'controller': {'feedback': 'state', 'K': K, 'kp_N_per_m': 1e6}})
    assert sc.nominal.K == tuple(tuple(r) for r in K)
    assert sc.controller.kp == 1e6


def _u0_z2(sc):
    loop = build_loop(sc)
    log = run_loop(loop)
    return log.u0, log.z[:, 1]


@pytest.mark.parametrize('allocator', ['pb'])
def test_state_feedback_is_blind_to_the_allocation(allocator):
    # with u − u0 run through the model, the controller sees the state without allocation:
    # u0 and z2 equal those of the run without allocator (the null space keeps z2, eq. 2.38);
    # 0.05 s of the cut, given K (no design needed)
    K = [[2.5e10, -3.155e6, 1.03e8, 2.86e4, 1.885e5],
         [3.75e9, -1.275e7, 3.31e7, -3.05e5, 1.351e5]]
    base = load_scenario(CH2, duration_s=0.05)
    base = base.replace(nominal=base.nominal.__class__(feedback='state', K=tuple(map(tuple, K))))
    u0_none, z2_none = _u0_z2(base.replace(allocator='none'))
    u0_a, z2_a = _u0_z2(base.replace(allocator=allocator))
    # rounding of the null-space map only: 1e-9 of the largest force, 1e-12 m
    np.testing.assert_allclose(u0_a, u0_none, rtol=0, atol=1e-9 * np.abs(u0_none).max())
    np.testing.assert_allclose(z2_a, z2_none, rtol=0, atol=1e-12)


def test_neo_ff_with_pid_in_the_sampled_loop():
    # Table 2.2 reference in the 10 kHz loop (ZOH plant, Table 3.1 PID, no disturbance): NEO FF
    # (K_ff = 1000) moves the table as RB FF does (the error is the PID's response to the
    # sample-and-hold of the FF, the same for both) with less than a third of the heat
    # (Table 2.2 on the continuous model: 3.243 J against 11.365 J)
    from hfd_control.core.simulation import run_offline
    base = {'trajectory': {'stroke_mm': 15.0, 'velocity_mm_s': 100.0,
                           'acceleration_mm_s2': 1e4, 'jerk_mm_s3': 1.5e6, 'snap_mm_s4': 5e8},
            'disturbance': {'dc_N': 0.0, 'harmonics': [], 'noise_sigma_N': 0.0},
            'allocator': {'kind': 'none'}, 'duration_s': 0.3,
            # thesis conditions: 10 m/s² asks the screw drive for m1 a = 6.2 kN, far beyond the
            # Roh'lix nut's 444 N, which the default raw limit would clamp (issue 9)
            'saturation': {'raw_limit_N': None}}
    rb = run_offline(scenario_from_dict(dict(base, controller={}))).metrics
    neo = run_offline(scenario_from_dict(dict(base, controller={'feedforward': 'neo',
                                                                'k_ff': 1000.0}))).metrics
    assert neo['feedforward'] == 'neo_1000'
    assert neo['max_err_um'] == pytest.approx(rb['max_err_um'], rel=0.01)
    assert neo['P_total_W'] < 0.33 * rb['P_total_W']


def test_bag_run_data_keeps_the_controller_override():
    # a run recorded with --controller rebuilds to the same scenario (the bag audit compares
    # scenario_repr); the default scenario's repr is the one of bags recorded before Ch. 2
    from hfd_control.runs.run_data import run_data, scenario_from_run_data
    sc = with_controller(load_scenario(CH2, allocator='pb', duration_s=0.1), 'ee_indirect')
    data = run_data(sc)
    assert data['hfd.controller'] == 'ee_indirect'
    assert repr(scenario_from_run_data(data)) == repr(sc)
    assert 'nominal=' not in repr(load_scenario())
