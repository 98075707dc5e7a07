"""Hard raw force limits (issue 9): the governor through the null space, the counted clamp.

The Roh'lix nut carries 444 N without slip (thesis §2.3.1); the thesis' own bounds act on 16 Hz
low-passed forces only (§3.4.3.2), so PB's raw screw-drive force reached 896 N.
"""
import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.nullspace import dynamic_null_space, static_null_space
from hfd_control.core.plant import PlantParams, TwoMassPlant
from hfd_control.core.saturation import SaturationHandler
from hfd_control.core.scenario import load_scenario, scenario_from_dict
from hfd_control.core.simulation import run_offline

DT = 1e-4


def test_pb_with_the_default_raw_limit_keeps_its_tracking():
    pb = run_offline(load_scenario(allocator='pb')).metrics
    none = run_offline(load_scenario(allocator='none')).metrics
    assert pb['raw_limit_N'] == [444.0, 1000.0]
    assert pb['max_raw_force_N'][0] <= 444.0
    assert pb['raw_clamped_samples'] == 0 and pb['raw_infeasible_samples'] == 0
    # the correction goes through the exact null space: the table moves as without allocation
    assert abs(pb['max_err_um'] - none['max_err_um']) <= 1e-6 * none['max_err_um']
    assert abs(pb['rms_err_um'] - none['rms_err_um']) <= 1e-6 * none['rms_err_um']


def test_governor_bounds_a_wish_that_would_cross_the_limit():
    # a 600 N wish on the dynamic null space (DC gain -1 on u1): unbounded, u1 would reach -600 N
    null = dynamic_null_space(TwoMassPlant(PlantParams(), DT))
    free = SaturationHandler(null.copy())
    held = SaturationHandler(null.copy(), raw_limits=(444.0, 1000.0))
    n = 3000
    wish = 600.0 * np.minimum(np.arange(n) / 500.0, 1.0)
    u_free = np.array([free.step(0.0, 0.0, v)[:2] for v in wish])
    u_held = np.array([held.step(0.0, 0.0, v)[:2] for v in wish])
    assert np.max(np.abs(u_free[:, 0])) > 590.0
    assert np.max(np.abs(u_held[:, 0])) <= 444.0
    assert held.raw_clamped_count == 0            # the governor held it, not the final clamp
    assert held.governor.active_count > 0


def test_clamp_is_the_last_guard_and_counts():
    # u0 alone beyond the limit: no v acts within the sample (N is strictly proper), so the
    # clamp cuts the first samples and counts them; the governor then moves u1 back inside
    # through the null space (the force goes to the linear motor)
    null = dynamic_null_space(TwoMassPlant(PlantParams(), DT))
    sat = SaturationHandler(null, raw_limits=(444.0, 1000.0))
    out = np.array([sat.step(500.0, 0.0, 0.0)[:2] for _ in range(200)])
    assert np.max(np.abs(out[:, 0])) <= 444.0
    assert out[0, 0] == 444.0
    assert 1 <= sat.raw_clamped_count < 200
    assert sat.raw_clamp_max_N == pytest.approx(56.0, abs=1e-9)     # 500 − 444 N
    assert np.all(np.abs(out[-10:, 0]) < 444.0)


def test_static_map_bounds_w_exactly():
    # SMB's B⊥ = [1, −1]/√2 has feedthrough: w is bounded at the sample itself
    sat = SaturationHandler(static_null_space(DT), raw_limits=(100.0, 1000.0))
    u1, u2, w = sat.step(50.0, 0.0, 200.0)          # unbounded: u1 = 50 + 141.4 N
    assert u1 == pytest.approx(100.0 - 0.01, abs=1e-9)   # the governor aims 0.01 N inside
    assert w == pytest.approx((100.0 - 0.01 - 50.0) * np.sqrt(2.0), rel=1e-12)
    assert sat.raw_clamped_count == 0


@pytest.mark.parametrize('value', [[444.0], [-1.0, 1000.0], ['a', 1.0], 5.0])
def test_bad_raw_limits_name_the_field(value):
    with pytest.raises(ConfigError, match='raw_limit_N'):
        scenario_from_dict({'saturation': {'raw_limit_N': value}})


def test_raw_limit_null_is_the_thesis_condition():
    sc = scenario_from_dict({'saturation': {'raw_limit_N': None}})
    assert sc.saturation.raw_limit is None
