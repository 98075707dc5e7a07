"""Held-out cuts (issue 9): the optimal allocator on scenarios it was not designed on.

Each file under config/scenarios/cut_*.yaml changes the cut (DC, harmonics from 4 to 290 Hz,
noise level and bandwidth, window) or the plant (m1 +50 %, k −40 %; m2 −50 %, k +30 %). The
allocator is built from the plant model only and finds the harmonics in the measured force.
Criteria (issue 9): beat SMB; keep tracking identical to no allocator; raw |u1| <= 444 N; and
within 3x the floor where the floor's own forces fit inside the raw limit.
"""
import glob
import os

import pytest

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline

CUTS = sorted(glob.glob(os.path.join(os.path.dirname(__file__), '..', '..', 'config',
                                     'scenarios', 'cut_*.yaml')))


def test_the_held_out_cuts_differ_from_the_reference():
    # the four files of issue 9 (docs/optimal_allocator.md, "Rates and held-out cuts"),
    # each changing the cut or the plant against the reference scenario it was not tuned on
    names = {os.path.splitext(os.path.basename(p))[0] for p in CUTS}
    assert names == {'cut_heavy_screw_plant', 'cut_light_table_plant', 'cut_spindle_harmonics',
                     'cut_tooth_pass'}
    ref = load_scenario()
    for path in CUTS:
        sc = load_scenario(path)
        assert sc.plant != ref.plant or sc.disturbance != ref.disturbance, path
    plants = {os.path.basename(p): load_scenario(p).plant != ref.plant for p in CUTS}
    assert plants == {'cut_heavy_screw_plant.yaml': True, 'cut_light_table_plant.yaml': True,
                      'cut_spindle_harmonics.yaml': False, 'cut_tooth_pass.yaml': False}


@pytest.mark.parametrize('path', CUTS, ids=[os.path.basename(p) for p in CUTS])
def test_optimal_on_a_held_out_cut(path):
    run = {a: run_offline(load_scenario(path, allocator=a)).metrics
           for a in ('optimal', 'smb', 'none')}
    opt, smb, none = run['optimal'], run['smb'], run['none']
    assert opt['P_total_W'] < smb['P_total_W']
    assert abs(opt['max_err_um'] - none['max_err_um']) <= 1e-6 * none['max_err_um']
    assert abs(opt['rms_err_um'] - none['rms_err_um']) <= 1e-6 * none['rms_err_um']
    assert opt['max_raw_force_N'][0] <= 444.0
    assert opt['raw_clamped_samples'] == 0
    limit = opt['raw_limit_N']
    if all(f <= lim for f, lim in zip(opt['P_opt_max_raw_force_N'], limit)):
        assert opt['P_total_W'] <= 3.0 * opt['P_opt_W']
