"""Scenario files: defaults, overrides, and clear errors naming the field."""
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.scenario import load_scenario, scenario_from_dict


def test_default_file_is_thesis_table_3_2():
    sc = load_scenario()
    assert sc.rate_hz == 10000.0 and sc.seed == 0 and sc.allocator == 'pb'
    assert sc.trajectory.stroke == pytest.approx(0.05)
    assert sc.plant.k == pytest.approx(3.1469e6)
    assert sc.n_steps == 56200


@pytest.mark.parametrize('data, fragment', [
    ({'plant': {'m1_kg': -5.0}}, 'plant: plant.m1 must be a finite number > 0, got -5.0'),
    ({'plant': {'mass': 1.0}}, 'unknown key(s) mass'),
    ({'rate_hz': 5.0}, 'rate_hz must be in [10, 1e6] Hz'),
    ({'allocator': {'kind': 'lqr'}}, 'allocator.kind must be one of none, smb, pb'),
    ({'saturation': {'force_limit_N': -1.0}}, 'force_limit_N must be > 0 N or null'),
    ({'trajectory': {'velocity_mm_s': 100.0}}, 'decreasing window lengths'),
    ({'controller': {'kp_N_per_m': 'abc'}}, "controller.kp_N_per_m must be a number, got 'abc'"),
    ({'allocator': {'pb': {'k_al': 0.0}}}, 'k_al must be > 0 or null'),
    ({'seed': 1.5}, 'seed must be an integer'),
    ({'saturation': {'objective': 'fast'}},
     "saturation.objective must be one of bound, energy, got 'fast'"),
    ({'saturation': {'objective': 1}}, 'saturation.objective must be a string'),
    ({'saturation': {'margin_N': -1.0}}, 'saturation.margin_N must be >= 0 N'),
    ({'saturation': {'solve_period_s': 0.03}}, 'solve_period_s must be > 0 s and <= horizon_s'),
    ({'saturation': {'calibration_seed_offset': 0}}, 'calibration_seed_offset must be an integer'),
    ({'allocator': {'kind': 'smb'}, 'saturation': {'force_limit_N': 100.0}},
     'force_limit_N is supported with allocator pb or optimal only'),
])
def test_bad_values_name_the_field(data, fragment):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert fragment in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='scenario file not found'):
        load_scenario(tmp_path / 'nope.yaml')


def test_base_file_is_merged_key_by_key(tmp_path):
    (tmp_path / 'child.yaml').write_text(
        'base: ' + str(load_scenario().source) + '\nrate_hz: 2000.0\n'
        'allocator:\n  pb:\n    h0_cutoff_hz: 75.0\n')
    sc = load_scenario(tmp_path / 'child.yaml')
    assert sc.rate_hz == 2000.0 and sc.pb.h0_cutoff_hz == 75.0
    assert sc.pb.hv_cutoff_hz == 16.0 and sc.allocator == 'pb'      # from the base file
    assert sc.controller.kp == pytest.approx(7.46e6)


def test_circular_base_is_refused(tmp_path):
    (tmp_path / 'a.yaml').write_text('base: b.yaml\n')
    (tmp_path / 'b.yaml').write_text('base: a.yaml\n')
    with pytest.raises(ConfigError, match='circular base'):
        load_scenario(tmp_path / 'a.yaml')
