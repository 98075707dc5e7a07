"""Nominal PID presets for CANopen rates: stability and margins (python-control, ZOH plant).

Reference: docs/design_basis.md §3 (the Table 3.1 PID crosses over at 10 Hz and ~340 Hz and is
unstable at 1 kHz); the preset figures are those printed by
``python -m hfd_control.cia402.pid_design`` (``--select`` for the selection and its costs);
the selection rule is pid_design's docstring (docs/real_drives.md, issue 17).
"""
import os

import pytest

from hfd_control.cia402.pid_design import (PRESET_DESIGNS, PRESETS, admissible, margins,
                                           preset_scenario, rule_gains, tracking_cost)
from hfd_control.core.scenario import load_scenario

TABLE_3_1 = PRESETS[10000.0]
SCENARIOS = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios')


def test_table_3_1_pid_crossovers_and_instability_at_1khz():
    m10 = margins(TABLE_3_1, 10000.0)
    freqs = [f for f, _ in m10.crossovers]
    assert m10.stable
    assert freqs[0] == pytest.approx(10.0, abs=0.2)          # design_basis.md §3: 10 Hz
    assert freqs[-1] == pytest.approx(340.0, abs=5.0)        # design_basis.md §3: about 340 Hz
    assert not margins(TABLE_3_1, 1000.0).stable              # design_basis.md §3: unstable
    assert not margins(TABLE_3_1, 2000.0, extra_delay=1).stable   # no margin for a drive


@pytest.mark.parametrize('rate', [1000.0, 2000.0])
def test_preset_margins_on_the_loop_the_drives_make(rate):
    """The selection rule: with the drive's one sample of delay PM >= 45 deg, upper GM >= 6 dB;
    with a late command on top (+2) PM >= 30 deg (pid_design.MIN_*)."""
    assert PRESETS[rate] == rule_gains(*PRESET_DESIGNS[rate])
    assert admissible(PRESETS[rate], rate)
    md = margins(PRESETS[rate], rate, extra_delay=1)            # real drive: +1 sample
    fc, pm = md.high_crossover
    assert md.stable and pm >= 45.0 and md.upper_gain_margin_dB >= 6.0
    assert fc < rate / 10                                      # crossover well below Nyquist
    late = margins(PRESETS[rate], rate, extra_delay=2)
    assert late.stable and late.high_crossover[1] >= 30.0
    # pid_design's printout (docs/real_drives.md): 1 kHz 53.5 / 30.2 deg, 2 kHz 48.4 / 31.5 deg
    want = {1000.0: (53.5, 30.2), 2000.0: (48.4, 31.5)}[rate]
    assert (pm, late.high_crossover[1]) == pytest.approx(want, abs=0.05)


def test_the_presets_before_issue_17_fail_the_rule():
    """Selected without delay they keep 31.3 deg (1 kHz, f_c 60 Hz) and 35.5 deg (2 kHz,
    f_c 150 Hz, r 0.15) with the drive's delay: below 45 deg (pid_design docstring)."""
    assert rule_gains(60.0, 0.5) == (3.29e6, 3.29e6, 1.75e4, 4.42e-4)
    assert not admissible(rule_gains(60.0, 0.5), 1000.0)
    pm = margins(rule_gains(60.0, 0.5), 1000.0, 1).high_crossover[1]
    assert pm == pytest.approx(31.3, abs=0.2)
    assert not admissible(rule_gains(150.0, 0.15), 2000.0)


def test_1khz_preset_tracks_best_among_its_admissible_neighbours():
    """select_preset's objective, checked against the admissible designs next to it on the
    grid (the full selection, ``pid_design --select``, takes about a minute): 30 Hz / r 0.75 and
    50 Hz / r 0.15 pass the margins and track worse; 40 Hz / r 0.75 does not pass. RMS errors
    of the reference scenario with the drive's delay printed by ``--select``."""
    sc = preset_scenario(1000.0)
    assert not admissible(rule_gains(40.0, 0.75), 1000.0)
    ours = tracking_cost(PRESETS[1000.0], sc).rms_um
    assert ours == pytest.approx(34.01, abs=0.01)
    for design in ((30.0, 0.75), (50.0, 0.15)):
        assert admissible(rule_gains(*design), 1000.0)
        assert tracking_cost(rule_gains(*design), sc).rms_um > ours + 5.0


@pytest.mark.parametrize('rate, name', [(1000.0, 'cia402_1khz.yaml'),
                                        (2000.0, 'cia402_2khz.yaml')])
def test_scenario_files_hold_the_presets(rate, name):
    sc = load_scenario(os.path.join(SCENARIOS, name))
    assert sc.rate_hz == rate
    c = sc.controller
    assert (c.kp, c.ki, c.kd, c.tf) == pytest.approx(PRESETS[rate], rel=1e-12)
