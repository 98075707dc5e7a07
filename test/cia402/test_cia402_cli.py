"""``python -m hfd_sim.run --plant cia402 --rate HZ``: argument checks and preset selection."""
import os

import pytest

from hfd_sim import run


def test_rate_picks_the_preset_file():
    assert os.path.basename(run.preset_scenario(1000)) == 'cia402_1khz.yaml'
    assert os.path.basename(run.preset_scenario(2000.0)) == 'cia402_2khz.yaml'
    assert os.path.basename(run.preset_scenario(10000)) == 'thesis_table_3_2.yaml'
    assert os.path.isfile(run.preset_scenario(1000))


@pytest.mark.parametrize('argv, message', [
    (['--plant', 'cia402'], '--plant cia402 needs --backend ros'),
    (['--rate', '1000', '--scenario', 'x.yaml'], 'give --rate or --scenario, not both'),
    (['--rate', '500'], 'invalid choice'),
])
def test_bad_arguments(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        run.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_rate_runs_offline_preset(capsys):
    assert run.main(['--rate', '1000', '--allocator', 'none', '--duration', '0.2',
                     '--json']) == 0
    assert '"rate_hz": 1000.0' in capsys.readouterr().out
