"""The design check runs where designs are built (core.factory), and the force-limit
calibration is fitted on the model, not the machine (issue 18 review items 3 and 7)."""
import dataclasses

import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.factory import build_loop, calibration_scenario, controller_loop_radius
from hfd_control.core.machine import MachineParams
from hfd_control.core.plant import PlantParams
from hfd_control.core.scenario import load_scenario


def test_a_library_caller_building_an_unstable_design_is_refused():
    # the default PID at 1 kHz: the nominal loop is unstable (spectral radius > 1,
    # factory.controller_loop_radius); loading is data-only (issue 20), so the refusal
    # must come from the build itself
    sc = load_scenario(allocator='pb', rate_hz=1000.0).replace(
        pb=dataclasses.replace(load_scenario().pb, h0_cutoff_hz=60.0))
    assert controller_loop_radius(sc) > 1.0
    with pytest.raises(ConfigError, match='controller: the PID .* makes the nominal loop '
                                          'unstable at rate_hz 1000 Hz'):
        build_loop(sc).controller
    # the stability-margin search needs unstable loops: its explicit opt-out builds it
    assert build_loop(sc, check_design=False).controller is not None


def test_smb_gain_too_high_is_refused_at_the_build():
    sc = load_scenario(allocator='smb')
    sc = sc.replace(smb=dataclasses.replace(sc.smb, kz=1.0e8))
    with pytest.raises(ConfigError, match='allocator.smb: the allocator loop is unstable'):
        build_loop(sc).allocator
    assert build_loop(sc, check_design=False).allocator is not None


def test_force_limit_calibration_runs_on_the_model_not_the_machine():
    sc = load_scenario(allocator='optimal', force_limit=300.0).replace(
        machine=MachineParams(plant=PlantParams(m2=60.0)))
    cal = calibration_scenario(sc)
    assert cal.machine is None and cal.plant == sc.plant
    assert sc.machine is not None              # the run itself still simulates the machine
