"""Identification of the two-mass model from a short closed-loop record (core.identification)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.identification import (IdentificationError, estimate_frf, identify_log,
                                             plant_yaml)
from hfd_control.core.scenario import _read_with_base, load_scenario, scenario_from_dict
from hfd_control.core.simulation import run_offline

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
#: a machine that is not the model: the fit must find the machine's figures, not Table 2.1's
#: (every parameter differs from Table 2.1, b2 = 40 against the model's 83.3 kg/s)
MACHINE = {'m1_kg': 520.0, 'm2_kg': 58.0, 'b1_kg_per_s': 70.0, 'b2_kg_per_s': 40.0,
           'c_kg_per_s': 4500.0, 'k_N_per_um': 2.6}
NPERSEG = 8192          # 0.82 s segments: 7 s of excitation give 16 of them


def _short(machine, seconds=10.0):
    data = _read_with_base(SCENARIOS / 'identify_excitation.yaml', ())
    data.update(duration_s=seconds, machine=machine)
    data['disturbance'] = dict(data['disturbance'], t_off_s=seconds)
    data['excitation'] = dict(data['excitation'], t_off_s=seconds)
    return scenario_from_dict(data, 'short identification run')


@pytest.fixture(scope='module')
def identified():
    # the shipped scenario as is (22 s, ~4 s offline): shorter records leave m2 4-6 % off
    sc = _short(MACHINE, seconds=22.0)
    res = run_offline(sc)
    return sc, res, identify_log(sc, res.log)


def test_identifies_the_machine_with_the_cut_running_and_raw_limits_held(identified):
    sc, res, ident = identified
    assert res.metrics['raw_clamped_samples'] == 0          # raw limits 444 / 1000 N held
    assert res.metrics['max_raw_force_N'][0] <= 444.0
    truth, got = sc.machine.plant, ident.plant
    # issue 18: m1, m2, k within 3 %, b1, b2, c within 25 %. Measured: m1, c, k, b1 < 0.01 %
    # (the cut-free rotary balance), m2 within 2 % (FRF), b2 32.9 (-17.7 %, seed 0: the table
    # balance, the cut's noise against b2 v; standard error ~7 kg/s whatever b2 is)
    for name, tol in (('m1', 0.03), ('m2', 0.03), ('k', 0.03), ('b1', 0.25), ('b2', 0.25),
                      ('c', 0.25)):
        assert getattr(got, name) == pytest.approx(getattr(truth, name), rel=tol), name
    assert got.b2 != pytest.approx(sc.plant.b2, rel=0.25)      # not the model's 83.3 kg/s
    # every estimate comes with its standard error, and the error is within 3 of them; b2's
    # is the cut's noise against the move, sigma_d sqrt(2 tau) / sqrt(int v_d^2) ~ 7 kg/s
    se = ident.fit['standard_error']
    assert set(se) == {'m1', 'm2', 'b1', 'b2', 'c', 'k'}
    for name in se:
        assert abs(getattr(got, name) - getattr(truth, name)) <= 3 * se[name] + \
            1e-4 * getattr(truth, name), name
    assert 4.0 < se['b2'] < 12.0
    assert ident.fit['unmodelled_dynamics_above_band'] is False
    assert abs(ident.fit['force_balance']['coulomb_N']) < 0.1           # it has none [N]


def test_a_further_mode_shows_as_residual_above_100_hz():
    sc = _short(dict(MACHINE, modes=[{'frequency_hz': 487.0, 'damping_ratio': 0.02}]))
    ident = identify_log(sc, run_offline(sc).log, nperseg=NPERSEG)
    assert ident.fit['unmodelled_dynamics_above_band'] is True
    # the direct FRFs around the 487 Hz mode leave > 0.2 (1.7 dB / 11 deg) unexplained
    assert ident.fit['max_rms_log_error_above'] > 0.2


@pytest.fixture(scope='module')
def short_run():
    sc = _short(MACHINE)
    return sc, run_offline(sc).log


def test_an_unphysical_force_balance_estimate_is_refused_not_replaced_by_the_model(short_run):
    # forces of the wrong sign (a wiring or sign-convention error): every mass comes out
    # negative; it must be refused, not silently replaced by the model's Table 2.1 value
    sc, log = short_run
    log = dataclasses.replace(log, u=-log.u)
    with pytest.raises(IdentificationError, match=r'force balances give m1 = -.*not physical'):
        identify_log(sc, log, nperseg=NPERSEG)


def test_an_excitation_that_does_not_match_the_recorded_forces_is_refused(short_run):
    sc, log = short_run
    identify_log(sc, log, nperseg=NPERSEG)                      # as recorded: accepted
    shifted = dataclasses.replace(log, u0=np.roll(log.u0, 1, axis=0))   # one sample late
    with pytest.raises(IdentificationError, match='shift of 1 samples'):
        identify_log(sc, shifted, nperseg=NPERSEG)
    other = sc.replace(excitation=dataclasses.replace(sc.excitation, seed=8))
    with pytest.raises(IdentificationError, match='does not carry the excitation on u1'):
        identify_log(other, log, nperseg=NPERSEG)


def test_excitations_over_the_raw_limits_are_refused():
    data = _read_with_base(SCENARIOS / 'identify_excitation.yaml', ())
    data['excitation'] = dict(data['excitation'], amplitude_N=[5000.0, 60.0])
    with pytest.raises(ConfigError, match=r'5000 N on u1 cannot fit under the raw limits'):
        scenario_from_dict(data, 'too strong')
    # 300 N during the move (m1 a = 246 N of feed-forward): the raw limit 444 N clamps it
    data = _read_with_base(SCENARIOS / 'identify_excitation.yaml', ())
    data.update(duration_s=8.0)
    data['excitation'] = dict(data['excitation'], amplitude_N=[300.0, 250.0], t_on_s=0.5,
                              t_off_s=8.0)
    sc = scenario_from_dict(data, 'clamped')
    res = run_offline(sc)
    assert res.metrics['raw_clamped_samples'] > 0
    with pytest.raises(IdentificationError, match=r'hit the raw limit on u1 in \d+ samples'):
        identify_log(sc, res.log, nperseg=NPERSEG)


def test_written_plant_section_loads_as_a_scenario(identified, tmp_path):
    _, _, ident = identified
    path = tmp_path / 'identified.yaml'
    path.write_text(plant_yaml(ident.plant, 'test'))
    sc = load_scenario(path)
    assert sc.plant.k == pytest.approx(ident.plant.k, rel=1e-5)       # 6 significant digits


def test_no_excitation_and_too_short_records_are_refused():
    sc = load_scenario(SCENARIOS / 'thesis_table_3_2.yaml').replace(duration_s=0.01)
    log = run_offline(sc).log
    with pytest.raises(IdentificationError, match='no excitation'):
        identify_log(sc, log)
    u = np.zeros((1000, 2))
    with pytest.raises(IdentificationError, match='too short'):
        estimate_frf(u, u, u + 1.0, 1e-4, nperseg=4096)
    with pytest.raises(IdentificationError, match='no excitation on u2'):
        estimate_frf(u, u, np.column_stack([np.arange(1000.0), np.zeros(1000)]), 1e-4,
                     nperseg=64)


def test_cli_names_what_a_bag_lacks(tmp_path, capsys):
    from hfd_control.runs.offline import write_offline_bag
    from hfd_control.identify import main
    bag = tmp_path / 'plain'
    write_offline_bag(load_scenario(allocator='none', duration_s=0.02), bag)
    assert main([str(bag)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'no excitation' in err[0] and 'excitation' in err[0]
    assert main([str(tmp_path / 'absent')]) == 1
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_quantised_positions_and_differenced_velocities_the_cia402_path(identified):
    # a CiA 402 drive reports encoder counts (here 10 nm) and no velocity: the bag's velocities
    # are backward differences of the quantised positions (hfd_control.cia402). Measured: m1,
    # k, b1 < 0.05 %, m2 -1.7 %, c -2.9 % (the differenced velocity lags half a sample), b2 as
    # with exact data: issue 18's tolerances still hold
    sc, res, _ = identified
    q = 1e-8
    zq = np.round(res.log.z[:, :2] / q) * q
    v = np.vstack([np.zeros((1, 2)), np.diff(zq, axis=0) / sc.dt])
    ident = identify_log(sc, dataclasses.replace(res.log, z=np.column_stack([zq, v])))
    truth, got = sc.machine.plant, ident.plant
    for name, tol in (('m1', 0.03), ('m2', 0.03), ('k', 0.03), ('b1', 0.25), ('b2', 0.25),
                      ('c', 0.25)):
        assert getattr(got, name) == pytest.approx(getattr(truth, name), rel=tol), name
    assert ident.fit['unmodelled_dynamics_above_band'] is False
