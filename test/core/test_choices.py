"""The choice tables (core.choices): spellings, the one check, and who reads them.

The spellings are those of the scenario files (config/scenarios/*.yaml,
docs/scenario_files.md) and of the command lines, which must not change.
"""
import dataclasses

import pytest

from hfd_control.core.choices import (ALLOCATORS, CONTROLLER_CHOICES, NULL_SPACE_ALLOCATORS,
                                      AllocatorKind, Backend, FeedbackKind, FeedforwardKind,
                                      GainSet, PlantKind, SaturationObjective)
from hfd_control.core.errors import ConfigError
from hfd_control.core.nominal_ch2 import NominalSpec, with_controller
from hfd_control.core.saturation import RecedingHorizon
from hfd_control.core.scenario import SaturationConfig, Scenario


def test_the_spellings_of_scenarios_and_command_lines():
    assert ALLOCATORS == ('none', 'smb', 'pb', 'optimal')
    assert NULL_SPACE_ALLOCATORS == ('pb', 'optimal')
    assert SaturationObjective.values() == ('bound', 'energy')
    assert FeedforwardKind.values() == ('rb', 'neo')
    assert FeedbackKind.values() == ('pid', 'state')
    assert GainSet.values() == ('full', 'ee_direct', 'ee_indirect')
    assert CONTROLLER_CHOICES == ('pid', 'full', 'ee_direct', 'ee_indirect')
    assert PlantKind.values() == ('sim', 'cia402')
    assert Backend.values() == ('offline', 'ros')
    # a member is its string: comparisons, dict keys and formatting see the value
    assert AllocatorKind.PB == 'pb' and {'pb': 1}[AllocatorKind.PB] == 1
    assert f'{AllocatorKind.OPTIMAL}' == 'optimal'


def test_check_returns_the_plain_string_or_names_the_allowed_values():
    value = AllocatorKind.check(AllocatorKind.SMB, 'allocator.kind')
    assert value == 'smb' and type(value) is str
    with pytest.raises(ConfigError, match="allocator.kind must be one of none, smb, pb, optimal, "
                                          "got 'lqr'"):
        AllocatorKind.check('lqr', 'allocator.kind')
    with pytest.raises(ConfigError, match='saturation.objective must be one of bound, energy, '
                                          'got 1'):
        SaturationObjective.check(1, 'saturation.objective')


@pytest.mark.parametrize('build, message', [
    (lambda: Scenario(allocator='lqr'), "allocator.kind must be one of none, smb, pb, optimal"),
    (lambda: SaturationConfig(objective='fast'), 'saturation.objective must be one of bound, '
                                                 'energy'),
    (lambda: RecedingHorizon((2,), 1, 1, objective='fast'), 'saturation.objective must be one '
                                                            'of bound, energy'),
    (lambda: NominalSpec(feedforward='zpetc'), 'controller.feedforward must be one of rb, neo'),
    (lambda: NominalSpec(feedback='lqr'), 'controller.feedback must be one of pid, state'),
    (lambda: NominalSpec(gains='best'), 'controller.gains must be one of full, ee_direct, '
                                        'ee_indirect'),
    (lambda: with_controller(Scenario(), 'lqr'), '--controller must be one of pid, full, '
                                                 'ee_direct, ee_indirect'),
])
def test_every_reader_refuses_with_the_table(build, message):
    with pytest.raises(ConfigError, match=message):
        build()


def test_members_given_to_a_scenario_leave_its_repr_as_with_strings():
    # a bag stores repr(scenario) and bag.run_data compares it: a member must not show there
    by_member = Scenario(allocator=AllocatorKind.OPTIMAL,
                         saturation=SaturationConfig(objective=SaturationObjective.ENERGY),
                         nominal=NominalSpec(feedforward=FeedforwardKind.NEO,
                                             feedback=FeedbackKind.STATE,
                                             gains=GainSet.EE_DIRECT))
    by_string = Scenario(allocator='optimal', saturation=SaturationConfig(objective='energy'),
                         nominal=NominalSpec(feedforward='neo', feedback='state',
                                             gains='ee_direct'))
    assert repr(by_member) == repr(by_string)
    assert "allocator='optimal'" in repr(by_member) and "objective='energy'" in repr(by_member)
    spec = with_controller(Scenario(), 'ee_indirect').nominal
    assert dataclasses.astuple(spec)[:4] == ('rb', 1000.0, 'state', 'ee_indirect')
    assert type(spec.feedback) is str


@pytest.mark.parametrize('argv, allowed', [
    (['--allocator', 'lqr'], ALLOCATORS),
    (['--controller', 'lqr'], CONTROLLER_CHOICES),
    (['--plant', 'hil'], PlantKind.values()),
    (['--backend', 'gpu'], Backend.values()),
])
def test_run_command_line_offers_the_tables(argv, allowed, capsys):
    from hfd_sim.run import main
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert 'invalid choice' in err
    for value in allowed:
        assert repr(value) in err or value in err
