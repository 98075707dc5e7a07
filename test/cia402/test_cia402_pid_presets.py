"""Nominal PID presets for CANopen rates: stability and margins (python-control, ZOH plant).

Reference: docs/design_basis.md §3 (the Table 3.1 PID crosses over at 10 Hz and ~340 Hz and is
unstable at 1 kHz); the preset figures are those printed by
``python -m hfd_control.cia402.pid_design``.
"""
import os

import pytest

from hfd_control.cia402.pid_design import PRESETS, margins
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
def test_preset_margins(rate):
    m = margins(PRESETS[rate], rate)
    fc, pm = m.high_crossover
    assert m.stable and pm >= 45.0 and m.upper_gain_margin_dB >= 6.0
    assert fc < rate / 10                                      # crossover well below Nyquist
    md = margins(PRESETS[rate], rate, extra_delay=1)            # real drive: +1 sample
    assert md.stable and md.high_crossover[1] >= 30.0 and md.upper_gain_margin_dB >= 3.0


@pytest.mark.parametrize('rate, name', [(1000.0, 'cia402_1khz.yaml'),
                                        (2000.0, 'cia402_2khz.yaml')])
def test_scenario_files_hold_the_presets(rate, name):
    sc = load_scenario(os.path.join(SCENARIOS, name))
    assert sc.rate_hz == rate
    c = sc.controller
    assert (c.kp, c.ki, c.kd, c.tf) == pytest.approx(PRESETS[rate], rel=1e-12)
