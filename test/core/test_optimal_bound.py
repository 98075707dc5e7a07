"""The low-passed force bound inside the optimal allocator's own QP (``saturation.bound: qp``,
issue 19; hfd_control/core/optimal_bound.py).

Runs at the 1 kHz preset (a few thousand samples) keep the file fast. The infeasible case: a
DC cut force the two bounded low-passed forces cannot carry together.
"""
import dataclasses
from pathlib import Path

import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.filters import lowpass_apply
from hfd_control.core.scenario import SaturationConfig, load_scenario
from hfd_control.core.simulation import run_offline

PRESET_1K = Path(__file__).resolve().parents[2] / 'config/scenarios/cia402_1khz.yaml'


def _qp(sc, limit=100.0):
    sc = sc.with_force_limit(limit)
    return sc.replace(saturation=dataclasses.replace(sc.saturation, bound='qp'))


def test_bound_choice_is_checked():
    with pytest.raises(ConfigError, match='saturation.bound must be one of handler, qp'):
        SaturationConfig(bound='lp')
    sc = load_scenario(PRESET_1K, allocator='pb', duration_s=0.1)
    with pytest.raises(ConfigError, match='needs allocator optimal'):
        _qp(sc)
    # without a force limit the choice changes nothing: the scenario's repr (bags) neither
    assert "bound='" not in repr(SaturationConfig())
    assert "bound='qp'" in repr(SaturationConfig(bound='qp'))


def _dc_cut(allocator, limit, dc):
    sc = load_scenario(PRESET_1K, allocator=allocator, duration_s=2.5)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, dc=dc, harmonics=(),
                                                    noise_sigma=0.0, t_on=0.5, t_off=10.0))
    return _qp(sc, limit) if limit else sc


def test_infeasible_bound_keeps_raw_limit_and_counts():
    # A −300 N DC cut on the table: at DC the null space moves force between the motors only
    # as (Δu1, Δu2) = (δ, −δ) (both act on the same rigid body, the DC gains of G1 and G2 are
    # equal: docs/design_basis.md §3), so F(u1) + F(u2) -> 300 N whatever v is, and no v keeps
    # both low-passed forces under 100 N. The raw limit stays hard (444 N), the solves that
    # cannot meet the bound are counted, and tracking is the nominal loop's.
    run = run_offline(_dc_cut('optimal', 100.0, -300.0))
    none = run_offline(_dc_cut('none', None, -300.0)).metrics
    m = run.metrics
    assert m['max_raw_force_N'][0] <= 444.0 + 1e-9
    assert m['raw_clamped_samples'] == 0
    assert m['bound_infeasible_samples'] > 1000          # of the 2000 samples in the cut
    assert m['bound_max_excess_N'] > 50.0                # at least (300 − 200) / 2 N
    assert abs(m['max_err_um'] - none['max_err_um']) <= 1e-3 * none['max_err_um']
    assert abs(m['rms_err_um'] - none['rms_err_um']) <= 1e-3 * none['rms_err_um']
    lp = lowpass_apply(run.log.u, 16.0, 1e-3)
    end = lp[-200:].mean(axis=0)
    assert abs(end.sum() - 300.0) <= 15.0                # the DC balance, ±5 %
    assert end.min() > 100.0                             # both over: the excess is shared
