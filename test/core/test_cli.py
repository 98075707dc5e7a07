"""The commands of issue 2: ``python -m hfd_sim.run`` and ``python -m hfd_control.design``."""
import json

import pytest

from hfd_control import design
from hfd_sim import run

RUN_KEYS = {'allocator', 'rate_hz', 'seed', 'duration_s', 'max_err_um', 'rms_err_um', 'P1_W',
            'P2_W', 'P_total_W', 'P_opt_W', 'wall_s', 'max_lowpass_force_N'}   # issue 2


def test_run_json_has_the_issue_keys(capsys):
    assert run.main(['--allocator', 'pb', '--json', '--duration', '0.2']) == 0
    out = json.loads(capsys.readouterr().out)
    assert RUN_KEYS <= set(out)
    assert out['allocator'] == 'pb' and out['steps'] == 2000 and out['backend'] == 'offline'


def test_run_table_prints_every_row(capsys):
    assert run.main(['--duration', '0.1']) == 0
    text = capsys.readouterr().out
    for label in ('no allocator', 'SMB allocator', 'PB allocator', 'PB allocator ±100 N'):
        assert label in text


@pytest.mark.parametrize('argv, fragment', [
    (['--force-limit', '-5'], '--force-limit must be > 0 N, got -5.0'),
    (['--record', 'x'], 'need --backend ros'),
    (['--backend', 'ros', '--domain-id', '500'], '--domain-id must be in 0..101'),
])
def test_run_refuses_bad_arguments(capsys, argv, fragment):
    with pytest.raises(SystemExit) as exc:
        run.main(argv)
    assert exc.value.code == 2
    assert fragment in capsys.readouterr().err


def test_run_reports_a_bad_scenario_file(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('plant:\n  m1_kg: -1.0\n')
    assert run.main(['--scenario', str(bad), '--allocator', 'none']) == 2
    assert 'plant.m1 must be a finite number > 0' in capsys.readouterr().err


def test_design_json(capsys):
    assert design.main(['--json']) == 0
    fig = json.loads(capsys.readouterr().out)
    assert fig['kff_min'] == pytest.approx(30.3, rel=0.01)      # thesis §2.4.1
