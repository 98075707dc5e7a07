"""test/bench/baseline.py's compare: keys added since the baseline are listed, not failed;
a changed or removed value fails (issue 20's behaviour baseline)."""
import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    'baseline', Path(__file__).resolve().parent / 'bench' / 'baseline.py')
baseline = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(baseline)


def test_added_keys_do_not_fail_changed_or_removed_ones_do(capsys):
    saved = {'case': {'P_total_W': 0.190, 'rows': [{'rms_um': 8.9}]}}
    grown = {'case': {'P_total_W': 0.190, 'leak_um': 0.1, 'rows': [{'rms_um': 8.9, 'n': 0}]},
             'new_case': {}}
    assert baseline.compare(saved, grown) == 0
    out = capsys.readouterr().out
    assert 'case/leak_um: 0.1' in out and 'case/rows[0]/n: 0' in out and 'new_case' in out
    assert 'ALL EQUAL (with additions)' in out
    changed = {'case': {'P_total_W': 0.191, 'leak_um': 0.1, 'rows': [{'rms_um': 8.9}]}}
    assert baseline.compare(saved, changed) == 1
    assert 'case/P_total_W: 0.19 -> 0.191' in capsys.readouterr().out
    removed = {'case': {'rows': [{'rms_um': 8.9}]}}
    assert baseline.compare(saved, removed) == 1
    assert 'P_total_W: missing now' in capsys.readouterr().out
