"""The run description of an lti run (issue 12 part 5): what the bag stores rebuilds the run's
scenario, and a description that does not fit is refused with what is wrong."""
import dataclasses
from pathlib import Path

import pytest

from hfd_control.bag.errors import BagReadError
from hfd_control.runs.run_data import is_lti_run, lti_run_data, lti_scenario_from_run_data
from hfd_control.core.mimo.scenario import is_lti_file, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
SINE = SCENARIOS / 'thesis_4_4_sine.yaml'


def test_round_trip():
    sc = dataclasses.replace(load_scenario(SINE), duration=0.25)
    data = lti_run_data(sc, 'pb', SINE)
    assert is_lti_run(data) and data['hfd.n_steps'] == '2500'
    back, allocator = lti_scenario_from_run_data(data)
    assert allocator == 'pb'
    assert back.duration == 0.25 and back.n_steps == 2500 and back.dt == sc.dt
    assert (back.plant.A == sc.plant.A).all() and (back.plant.R == sc.plant.R).all()


def test_bad_descriptions_are_refused():
    sc = load_scenario(SINE)
    data = lti_run_data(sc, 'smb', SINE)
    with pytest.raises(BagReadError, match='holds no scenario text'):
        lti_scenario_from_run_data(dict(data, **{'hfd.scenario_yaml': ''}))
    with pytest.raises(BagReadError, match='records 7 samples, its scenario gives 1000000'):
        lti_scenario_from_run_data(dict(data, **{'hfd.n_steps': '7'}))
    bad = SINE.read_text().replace('R: [100, 1, 1]', 'R: [100, 1]')
    with pytest.raises(BagReadError,
                       match='not valid: plant.R must be symmetric positive definite 3x3'):
        lti_scenario_from_run_data(dict(data, **{'hfd.scenario_yaml': bad}))


def test_scenario_kind(tmp_path):
    assert is_lti_file(SINE) and is_lti_file(SCENARIOS / 'thesis_4_4_step.yaml')
    assert not is_lti_file(SCENARIOS / 'thesis_table_3_2.yaml')
    assert not is_lti_file(SCENARIOS / 'no_such_file.yaml')
    (tmp_path / 'binary.yaml').write_bytes(b'\xff\xfe\x00')   # the HFD loader reports these
    assert not is_lti_file(tmp_path / 'binary.yaml') and not is_lti_file(tmp_path)
