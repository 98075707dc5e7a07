"""LTI scenario files (core/mimo/scenario.py) are read through the hardened YAML entry of the
feed-drive scenarios (core/input_checks.read_yaml_file), so the same bad files are refused
with the same messages (issue 20: a duplicated key used to be silently accepted here)."""
import subprocess
import sys
from pathlib import Path

import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.mimo.scenario import is_lti_file, load_scenario

SINE = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'thesis_4_4_sine.yaml'


def _with_duplicate_amplitude(tmp_path: Path) -> Path:
    """thesis_4_4_sine.yaml with ``amplitude: .nan`` and then ``amplitude: 5`` in one mapping
    (the case of issue 20: a plain yaml.safe_load keeps the last one and runs)."""
    text = SINE.read_text()
    assert text.count('  amplitude: 100.0') == 1
    bad = tmp_path / 'dup.yaml'
    bad.write_text(text.replace('  amplitude: 100.0', '  amplitude: .nan\n  amplitude: 5'))
    return bad


def test_a_duplicated_key_is_refused_with_both_lines(tmp_path):
    bad = _with_duplicate_amplitude(tmp_path)
    lines = bad.read_text().split('\n')
    first = lines.index('  amplitude: .nan') + 1          # 1-based, as the message counts
    with pytest.raises(ConfigError, match=rf"duplicate key 'amplitude' at line {first + 1} "
                                          rf"\(first at line {first}\)"):
        load_scenario(bad)


def test_the_unchanged_file_still_loads():
    sc = load_scenario(SINE)
    assert sc.disturbance.amplitude == 100.0                # the file's value
    assert is_lti_file(SINE)


def test_directory_and_binary_are_refused_like_a_feed_drive_scenario(tmp_path):
    with pytest.raises(ConfigError, match='is a directory'):
        load_scenario(tmp_path)
    binary = tmp_path / 'b.yaml'
    binary.write_bytes(b'plant:\x00')
    with pytest.raises(ConfigError, match='binary file'):
        load_scenario(binary)
    assert not is_lti_file(binary)


def test_the_runner_stops_with_the_duplicate_key_message(tmp_path):
    # hfd_sim.run: the file is not recognised as lti (it cannot be read), so the feed-drive
    # loader reads it and reports the same refusal, exit 2 (core errors)
    bad = _with_duplicate_amplitude(tmp_path)
    out = subprocess.run([sys.executable, '-m', 'hfd_sim.run', '--scenario', str(bad), '--json'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert "duplicate key 'amplitude'" in out.stderr
