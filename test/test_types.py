"""Type checking of the control core and the topic contract (issue 20): mypy, configured in
setup.cfg (``[mypy]``: files, the untyped libraries, and the modules not yet checked), must
report no error. A wrong annotation or a call that does not fit a declared signature (e.g. a
block that no longer matches its Protocol in core/protocols.py) fails here."""
from pathlib import Path

from mypy import api

ROOT = Path(__file__).resolve().parents[1]


def test_core_and_contract_type_check(monkeypatch):
    monkeypatch.chdir(ROOT)                 # setup.cfg's `files` are relative to the repository
    out, err, status = api.run(['--config-file', str(ROOT / 'setup.cfg')])
    assert status == 0, out + err
    assert 'Success: no issues found' in out
