"""The reference scenario at 10 kHz against thesis Table 3.2 (issue 2 "Must show").

Reference values: thesis Table 3.2 (simulation). Tolerances are those the issue states. The
thesis bounds no raw force, so these rows run under its conditions (``raw_limit_N: null``).
"""
import dataclasses

import pytest

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline

THESIS_NONE = dict(max_err_um=22.73, rms_err_um=8.96, P_total_W=21.982)   # Table 3.2 row 1


@pytest.fixture(scope='module')
def rows():
    return {key: run_offline(load_scenario(allocator=key[0], force_limit=key[1])
                             .with_raw_limit(None)).metrics
            for key in (('none', None), ('smb', None), ('pb', None), ('pb', 100.0))}


def test_no_allocator_within_10_percent_of_thesis(rows):
    m = rows['none', None]
    for key, ref in THESIS_NONE.items():
        assert m[key] == pytest.approx(ref, rel=0.10), key


def test_smb_halves_the_power_and_costs_tracking(rows):
    none, smb = rows['none', None], rows['smb', None]
    assert 0.45 <= smb['P_total_W'] / none['P_total_W'] <= 0.56
    assert smb['rms_err_um'] >= none['rms_err_um']


def test_pb_cuts_power_without_touching_tracking(rows):
    none, pb = rows['none', None], rows['pb', None]
    assert pb['P_total_W'] / none['P_total_W'] <= 0.065
    # the null space is exact for the sampled plant: identical tracking to ~1e-9 µm
    assert pb['max_err_um'] == pytest.approx(none['max_err_um'], rel=0.01)
    assert pb['rms_err_um'] == pytest.approx(none['rms_err_um'], rel=0.01)
    assert abs(pb['rms_err_um'] - none['rms_err_um']) < 1e-6


def test_energy_floor_is_below_every_row(rows):
    for key, m in rows.items():
        assert m['P_opt_W'] <= m['P_total_W'], key
        # the floor depends only on the table motion, which no allocator changes much
        assert m['P_opt_W'] == pytest.approx(rows['none', None]['P_opt_W'], rel=0.05), key


def test_pb_constrained_keeps_tracking(rows):
    none, pbc = rows['none', None], rows['pb', 100.0]
    assert pbc['max_err_um'] == pytest.approx(none['max_err_um'], rel=0.01)
    assert pbc['rms_err_um'] == pytest.approx(none['rms_err_um'], rel=0.01)


def test_pb_constrained_energy(rows):
    none, pb, pbc = rows['none', None], rows['pb', None], rows['pb', 100.0]
    assert pbc['P_total_W'] <= 2 * pb['P_total_W']
    assert pbc['P_total_W'] <= 0.13 * none['P_total_W']
    # the handler does act: the low-passed screw force is lower than unconstrained
    assert pbc['max_lowpass_force_N'] < pb['max_lowpass_force_N'] - 5


def test_pb_constrained_lowpass_bound(rows):
    # issue 2: <= 105 N; the handler holds the limit itself (100 N, tightened by its 1.5 N
    # margin for the 1.3 N (std) forecast error 5 ms ahead, core/forecast.py) to within 0.5 N
    assert rows['pb', 100.0]['max_lowpass_force_N'] <= 105.0
    assert rows['pb', 100.0]['max_lowpass_force_N'] <= 100.5


def test_energy_objective_holds_the_bound_below_the_bound_objective(rows):
    # saturation.objective 'energy' also re-assigns the predictable low-frequency force PB
    # leaves on the linear motor (docs/architecture.md "Constraint handler": 1.263 W against
    # 1.996 W, seed 0)
    sc = load_scenario(allocator='pb', force_limit=100.0).with_raw_limit(None)
    sc = sc.replace(saturation=dataclasses.replace(sc.saturation, objective='energy'))
    m = run_offline(sc).metrics
    assert m['max_lowpass_force_N'] <= 100.5
    assert m['P_total_W'] < 0.8 * rows['pb', 100.0]['P_total_W']
    assert m['rms_err_um'] == pytest.approx(rows['none', None]['rms_err_um'], rel=0.01)
