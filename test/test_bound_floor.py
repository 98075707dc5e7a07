"""test/bench/bench_bound_floor.py's QP: the non-causal least heat under the low-passed force bound
(issue 19, docs/optimal_allocator.md "±100 N").

The 1 kHz preset's whole run keeps it fast (5,620 samples, moves of one sample: the held-move
QP is the exact sampled problem); the 10 kHz figures are the bench's (0.0806 W without the bound
= P_opt, 0.6365 W under ±100 N). The whole run, because the frequency-domain floor counts the
heat after the last sample too (zero-padded horizon): it equals the QP's only for a run that
ends at rest.
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.filters import lowpass_apply, lowpass_block
from hfd_control.core.machine import scenario_machine_plant
from hfd_control.core.metrics import energy_floor
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline

_spec = importlib.util.spec_from_file_location(
    'bench_bound_floor', Path(__file__).resolve().parent / 'bench' / 'bench_bound_floor.py')
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

RAW = (444.0, 1000.0)      # N, the Roh'lix nut (thesis §2.3.1) and our linear-motor figure


@pytest.fixture(scope='module')
def run():
    from hfd_sim.run import preset_scenario
    sc = load_scenario(preset_scenario(1000.0), allocator='none')
    log = run_offline(sc).log
    plant = scenario_machine_plant(sc)
    return sc, log.u0, dynamic_null_space(plant), plant, log.d


def _heat(sc, u):
    R = sc.motors.R
    return sc.dt * float(np.sum(u ** 2 * np.array([R[0, 0], R[1, 1]]))) / (len(u) * sc.dt)


def test_held_moves_reach_the_floor_and_the_bound_holds(run):
    sc, u0, null, plant, _ = run
    F = lowpass_block(sc.saturation.lowpass_hz, sc.dt)
    L = 1                                        # 1 ms moves at 1 kHz
    v, status, _, _ = bench.bounded_floor(u0, null, F, sc.motors.R, L, None, RAW)
    assert status == 'Solved'
    free = _heat(sc, u0 + bench.simulate(null, v))
    # Without the bound the QP is the sampled non-causal optimum: the frequency-domain floor
    # (docs/design_basis.md §3) within 1 % (measured 0.1775 W both, to four digits; at 10 kHz
    # with 1 ms moves 0.0806 W both)
    assert free == pytest.approx(energy_floor(u0, plant, sc.motors) / (len(u0) * sc.dt),
                                 rel=0.01)
    v, status, _, _ = bench.bounded_floor(u0, null, F, sc.motors.R, L, 100.0, RAW)
    assert status == 'Solved'
    u = u0 + bench.simulate(null, v)
    lp = lowpass_apply(u, sc.saturation.lowpass_hz, sc.dt)
    # imposed at every move boundary, here every sample: held to the solver's tolerance (the
    # 10 kHz bench checks every sample between the 1 ms points: 100.01 N)
    assert np.max(np.abs(lp)) <= 100.01
    assert np.max(np.abs(u[:, 0])) <= RAW[0] + 1e-6 and np.max(np.abs(u[:, 1])) <= RAW[1] + 1e-6
    # the cut's DC (−100 N) and 10 Hz need more than 100 N of low-passed screw force: the bound
    # costs heat (measured 0.1775 -> 0.7524 W; at 10 kHz 0.0806 -> 0.6365 W)
    assert _heat(sc, u) > 2 * free


def test_the_causal_mpc_holds_the_bound_and_does_not_beat_the_floor(run):
    sc, u0, null, plant, d = run
    F = lowpass_block(sc.saturation.lowpass_hz, sc.dt)
    v = bench.causal_mpc(sc, u0, d, null, F, 100.0, horizon_ms=100, L=1)
    u = u0 + bench.simulate(null, v)
    lp = lowpass_apply(u, sc.saturation.lowpass_hz, sc.dt)
    assert np.max(np.abs(lp)) <= 100.01                  # hard rows at every sample (L = 1)
    floor_v, _, _, _ = bench.bounded_floor(u0, null, F, sc.motors.R, 1, 100.0, None)
    floor = _heat(sc, u0 + bench.simulate(null, floor_v))
    # a causal policy cannot beat the non-causal optimum under the same bound (the MPC holds no
    # raw bound, so neither does this floor); knowing the cut's structure it stays close to it
    # (measured 1 kHz: 0.8309 vs 0.7524 W, 1.104x; 10 kHz 0.6596 vs 0.6365 W, 1.036x): <= 1.15x
    assert floor <= _heat(sc, u) <= 1.15 * floor
