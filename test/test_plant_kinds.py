"""The plant-kind registry (hfd_control.plant_kinds, issue 20): every scenario file and the
reference bag find their kind, each kind's entry gives its own loader, topics and codecs, and
the runner dispatches by it."""
import pathlib

import pytest

from hfd_control import contract as c
from hfd_control.core.choices import PlantModel
from hfd_control.plant_kinds import KINDS, of_bag, of_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / 'config' / 'scenarios').glob('*.yaml'))
#: the §4.4 files are the lti plant's; every other shipped file is the feed drive's
LTI_FILES = {'thesis_4_4_step.yaml', 'thesis_4_4_sine.yaml'}


def test_every_kind_has_an_entry_of_its_own():
    assert set(KINDS) == set(PlantModel)
    assert all(entry.kind == kind for kind, entry in KINDS.items())


@pytest.mark.parametrize('path', SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_finds_its_kind(path):
    want = PlantModel.LTI if path.name in LTI_FILES else PlantModel.TWO_MASS
    assert of_scenario(str(path)).kind == want
    assert sum(entry.is_scenario(str(path)) for entry in KINDS.values()) == 1   # exactly one


def test_default_scenario_and_reference_bag_are_the_feed_drive():
    assert of_scenario(None).kind == PlantModel.TWO_MASS
    assert of_bag(str(ROOT / 'bags' / 'reference')).kind == PlantModel.TWO_MASS


def test_each_kind_loads_its_own_files_with_its_own_topics():
    two = KINDS[PlantModel.TWO_MASS]
    sc = two.load(None, allocator='pb')
    assert sc.allocator == 'pb' and sc.rate_hz == 10000.0        # thesis Table 3.1: 10 kHz
    assert two.topics() is c.TOPICS and two.codecs() is c.CODECS
    lti = KINDS[PlantModel.LTI]
    msc = lti.load(str(ROOT / 'config' / 'scenarios' / 'thesis_4_4_sine.yaml'), duration=0.5)
    assert msc.duration == 0.5
    assert lti.topics() is c.LTI_TOPICS


def test_the_runner_has_a_runner_for_every_kind():
    from hfd_sim.run import RUNNERS
    assert set(RUNNERS) == set(PlantModel)
