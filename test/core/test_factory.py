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


class _OnlyReset:
    def reset(self):
        pass


def test_an_object_with_only_reset_has_no_block_interface():
    # each Protocol declares its per-sample methods and capabilities, so a bare Block is none
    # of them (before issue 20 protocols.Controller declared nothing and this passed)
    for proto in (protocols.Plant, protocols.Controller, protocols.Allocator,
                  protocols.Saturation):
        assert not isinstance(_OnlyReset(), proto), proto.__name__
    assert isinstance(_OnlyReset(), protocols.Block)


# (controller.feedforward, controller.feedback, full_state, tracks the null motion): the
# Table 3.1 loop (RB FF + PID) reads z2 only; a Ch. 2 controller takes z through step_z and,
# as a state feedback under PB, tracks the motion the allocation adds. A given K (eq. 2.32)
# instead of the H∞ design keeps this fast; its values do not matter here.
@pytest.mark.parametrize('ff, fb, full_state, tracks', [
    ('rb', 'pid', False, False), ('neo', 'pid', True, False), ('rb', 'state', True, True)])
def test_controller_capabilities_are_declared(ff, fb, full_state, tracks):
    import dataclasses

    from hfd_control.core.nominal_ch2 import NominalSpec
    spec = NominalSpec(feedforward=ff, feedback=fb, K=((0.0,) * 5,) * 2)
    sc = dataclasses.replace(load_scenario(allocator='pb', duration_s=0.02), nominal=spec)
    ctrl = Loop(sc).controller
    assert isinstance(ctrl, protocols.Controller)
    assert ctrl.full_state is full_state
    assert (ctrl.null_motion is not None) is tracks


def test_output_feedback_step_z_is_step_on_z2():
    # NominalController.step_z(z) = step(z2): the same PID state, so the same forces exactly
    a = Loop(load_scenario(allocator='none', duration_s=0.02)).controller
    b = Loop(load_scenario(allocator='none', duration_s=0.02)).controller
    for k in range(5):
        z = (1e-6 * k, 2e-6 * k, 0.0, 1e-5)
        assert a.step_z(1e-5 * k, 1e-4, 1e-3, z) == b.step(1e-5 * k, 1e-4, 1e-3, z[1])


def test_allocator_needs_state_is_declared():
    for kind, needs in (('none', False), ('smb', False), ('pb', False), ('optimal', True)):
        alloc = Loop(load_scenario(allocator=kind, duration_s=0.02)).allocator
        assert alloc.needs_state is needs, kind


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
