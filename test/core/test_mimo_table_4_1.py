"""Thesis Table 4.1 through ``python -m hfd_control.mimo`` (both §4.4 scenarios, full runs)."""
import json
from pathlib import Path

import numpy as np
import pytest

from hfd_control import mimo
from hfd_control.core.errors import ConfigError
from hfd_control.core.mimo.scenario import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]
STEP = ROOT / 'config' / 'scenarios' / 'thesis_4_4_step.yaml'
SINE = ROOT / 'config' / 'scenarios' / 'thesis_4_4_sine.yaml'


@pytest.fixture(scope='module')
def results():
    return {'a': mimo.run(STEP), 'b': mimo.run(SINE)}


def test_json_contract(results):
    out = json.loads(json.dumps(results['a']))
    for key in ('psi', 'beta_p', 'beta_r', 'none', 'smb', 'pb'):
        assert key in out
    for k in ('none', 'smb', 'pb'):
        assert set(out[k]) >= {'max_dy', 'P_bar_total_W', 'P_W', 'P_total_W'}
        assert len(out[k]['P_W']) == 3
    assert np.isclose(out['psi'][0][0][0], 4.9913, rtol=0.01)          # eq. (4.35)


def test_pb_keeps_the_output(results):
    """Table 4.1: PB max |Δy| 3e-5 (a), 1e-5 (b); ours must be <= 1e-3 (exact sampled null
    space, so only rounding moves y)."""
    for case in 'ab':
        assert results[case]['pb']['max_dy'] <= 1e-3
        assert results[case]['smb']['max_dy'] > 0.1       # the static null space moves y


def test_case_a_both_reach_the_static_optimum(results):
    """Case (a): PB and SMB steady P_total within 10 % of the thesis' 2.06 / 2.04, and both
    within 1 % of the static optimum min uᵀRu s.t. G(0)(u + e1 d) = 0, which is
    g1² d² / (gᵀ R⁻¹ g), g = G(0) (Lagrange multiplier; d = 1)."""
    sc = load_scenario(STEP)
    g = sc.plant.dcgain()[0]
    p_opt = g[0] ** 2 / (g @ np.linalg.solve(sc.plant.R, g))
    a = results['a']
    assert abs(a['pb']['P_total_W'] - 2.06) <= 0.10 * 2.06
    assert abs(a['smb']['P_total_W'] - 2.04) <= 0.10 * 2.04
    for k in ('pb', 'smb'):
        assert abs(a[k]['P_total_W'] - p_opt) <= 0.01 * p_opt
    assert a['none']['P_total_W'] > 20 * p_opt


def test_case_b_pb_far_below_smb(results):
    """Case (b): PB steady P_total <= 0.2 x SMB's (thesis 0.08 vs 7.97); by eq. (4.21) the
    excess over the optimal split at 1 Hz is the proxy power, so PB's P_total is within
    5 % of none's P_total minus none's proxy power (the OCS optimum of the same output)."""
    b = results['b']
    assert b['pb']['P_total_W'] <= 0.2 * b['smb']['P_total_W']
    p_ocs = b['none']['P_total_W'] - b['none']['proxy_power']
    assert abs(b['pb']['P_total_W'] - p_ocs) <= 0.05 * p_ocs


def test_energy_excess_is_the_proxy_power_eq_4_21(results):
    """Eq. (4.21) in steady state: runs with the same output have the same optimum, so
    P_total − |u_D|² agrees between none and PB (to 0.1 %, the steady window's leakage)."""
    for case in 'ab':
        r = results[case]
        opt = [r[k]['P_total_W'] - r[k]['proxy_power'] for k in ('none', 'pb')]
        assert abs(opt[0] - opt[1]) <= 1e-3 * opt[1]


def test_bad_scenario_names_the_field():
    with pytest.raises(ConfigError, match=r'plant\.R must be'):
        scenario_from_dict({'plant': {'kind': 'lti', 'A': [[-1.0]], 'B': [[1.0, 1.0]],
                                      'C': [[1.0]], 'R': [1.0, -1.0]}})
    with pytest.raises(ConfigError, match=r'more inputs'):
        scenario_from_dict({'plant': {'kind': 'lti', 'A': [[-1.0]], 'B': [[1.0]],
                                      'C': [[1.0]], 'R': [1.0]}})
    with pytest.raises(ConfigError, match=r"disturbance.kind must be 'step' or 'sine'"):
        scenario_from_dict({'plant': {'kind': 'lti', 'A': [[-1.0]], 'B': [[1.0, 2.0]],
                                      'C': [[1.0]], 'R': [1.0, 1.0]},
                            'disturbance': {'kind': 'ramp'}})


def test_cli_json(capsys, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('plant: {kind: lti, A: [[1.0]], B: [[1.0, 1.0]], C: [[1.0]], R: [1, 1]}\n')
    assert mimo.main(['--scenario', str(bad), '--json']) == 2
    assert 'plant.A must be Hurwitz' in capsys.readouterr().err
