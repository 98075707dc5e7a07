"""The block factories (core/factory.py): typed blocks, one null-space design, an explicit
calibration step for the force-limited handler."""
import numpy as np
import pytest

from hfd_control.core import protocols
from hfd_control.core.errors import ConfigError
from hfd_control.core.factory import (BLOCKS, Loop, build_null_map, build_saturation,
                                      calibrate, calibration_scenario)
from hfd_control.core.scenario import load_scenario


@pytest.mark.parametrize('allocator', ['none', 'smb', 'pb', 'optimal'])
def test_every_block_has_its_interface(allocator):
    loop = Loop(load_scenario(allocator=allocator, duration_s=0.02)).build()
    assert isinstance(loop.plant, protocols.Plant)
    assert isinstance(loop.trajectory, protocols.Trajectory)
    assert isinstance(loop.controller, protocols.Controller)
    assert isinstance(loop.allocator, protocols.Allocator)
    assert loop.allocator.kind == allocator
    assert isinstance(loop.saturation, protocols.Saturation)
    assert loop.disturbance.shape == (loop.n_steps,)
    assert set(BLOCKS) <= set(vars(loop))


def test_a_loop_builds_a_block_only_when_asked():
    loop = Loop(load_scenario(allocator='pb', duration_s=0.02))
    loop.trajectory
    assert set(vars(loop)) == {'scenario', 'trajectory'}


@pytest.mark.parametrize('allocator', ['smb', 'pb', 'optimal'])
def test_the_handler_steps_its_own_copy_of_the_allocators_null_space_map(allocator):
    loop = Loop(load_scenario(allocator=allocator, duration_s=0.02))
    null = loop.saturation.null
    assert null is not loop.null_map
    design = build_null_map(loop.scenario, loop.model)     # the same design, built again
    for name in 'ABCD':
        assert np.array_equal(getattr(null, name), getattr(design, name)), name
    assert loop.null_map.n_states == {'smb': 0, 'pb': 4, 'optimal': 4}[allocator]


def test_a_force_limited_handler_needs_the_calibration_of_its_own_scenario():
    sc = load_scenario(allocator='pb', force_limit=100.0, duration_s=0.02)
    null = Loop(sc).null_map
    with pytest.raises(ConfigError, match=r'calibrate\(scenario\).*got none'):
        build_saturation(sc, null.copy())
    other = calibrate(sc.replace(seed=sc.seed + 1))
    with pytest.raises(ConfigError, match='another scenario'):
        build_saturation(sc, null.copy(), other)
    cal = calibrate(sc)
    # the calibration runs sc without limits, on seed + 1000, over the whole move (5.62 s)
    assert cal.key == repr(calibration_scenario(sc))
    assert cal.u0.shape == (56_200, 2) and cal.v.shape == (56_200,)
    assert build_saturation(sc, null.copy(), cal).forecaster is not None


def test_no_force_limit_no_calibration():
    assert calibrate(load_scenario(allocator='pb', duration_s=0.02)) is None
