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
])
def test_bad_values_name_the_field(data, fragment):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert fragment in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='scenario file not found'):
        load_scenario(tmp_path / 'nope.yaml')
