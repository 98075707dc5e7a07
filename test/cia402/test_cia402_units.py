"""Drive units ↔ SI: conversion factors of config/cia402.yaml and its validation.

Reference values: thesis §2.3.1 (lead 5 mm, rotary encoder 157 µrad, linear encoder 0.08 µm);
CiA 402 scaling of 0x6071 in per mille of 0x6076.
"""
import math

import pytest

from hfd_control.cia402.errors import UnitsConfigError
from hfd_control.cia402.units import config_from_dict, load_config


@pytest.fixture(scope='module')
def cfg():
    return load_config()


def test_thesis_encoder_and_lead(cfg):
    sd, lm = cfg.screw_drive, cfg.linear_motor
    # 157 µrad per count (thesis §2.3.1) = 2π/40000 rounded: 2π/40000 = 157.08 µrad
    assert 2 * math.pi / sd.counts_per_rev == pytest.approx(157e-6, rel=1e-3)
    # one count moves the nut by lead/counts = 5 mm / 40000 = 0.125 µm
    assert sd.metres_per_count == pytest.approx(0.125e-6, rel=1e-12)
    assert lm.metres_per_count == pytest.approx(0.08e-6, rel=1e-12)


def test_force_quantum(cfg):
    sd, lm = cfg.screw_drive, cfg.linear_motor
    # 1 ‰ of 2.7 N m through 2π/l: 2.7e-3 · 2π / 0.005 = 3.3929 N (same factor as Km1, §2.3.2)
    assert sd.force_per_count == pytest.approx(2.7e-3 * 2 * math.pi / 0.005, rel=1e-12)
    assert lm.force_per_count == pytest.approx(0.12, rel=1e-12)
    assert sd.rated_drive_units == 2700 and lm.rated_drive_units == 120000   # 0x6076 mN m, mN


def test_force_round_trip_within_half_a_quantum(cfg):
    for axis in cfg.axes:
        for f in (-123.4, -1.0, 0.0, 0.05, 37.7, 99.9):
            back = axis.force_from_drive(axis.force_to_drive(f))
            assert abs(back - f) <= axis.force_per_count / 2 + 1e-12


def test_force_clipped_to_limit(cfg):
    sd = cfg.screw_drive
    assert sd.force_to_drive(1e5) == sd.max_torque_per_mille == 130     # floor(444 / 3.393)
    assert sd.force_from_drive(sd.force_to_drive(-1e5)) >= -sd.force_limit_N


def test_position_counts_floor_like_an_encoder(cfg):
    lm = cfg.linear_motor
    assert lm.position_to_drive(0.079e-6) == 0
    assert lm.position_to_drive(0.081e-6) == 1
    assert lm.position_to_drive(-0.001e-6) == -1
    assert lm.position_from_drive(625000) == pytest.approx(0.05)          # 50 mm stroke


def test_polarity_flips_both_ways():
    raw = {'axes': {
        'screw_drive': {'node_id': 1, 'kind': 'rotary', 'rated_torque_Nm': 2.7, 'lead_m': 0.005,
                        'counts_per_rev': 40000, 'force_limit_N': 444.0, 'polarity': -1},
        'linear_motor': {'node_id': 2, 'kind': 'linear', 'rated_force_N': 120.0,
                         'resolution_m': 8e-8, 'force_limit_N': 400.0}}}
    sd = config_from_dict(raw).screw_drive
    assert sd.force_to_drive(10.0) < 0 and sd.force_from_drive(sd.force_to_drive(10.0)) > 0
    assert sd.position_from_drive(sd.position_to_drive(1e-3)) == pytest.approx(1e-3, abs=2e-7)


@pytest.mark.parametrize('patch, message', [
    ({'node_id': 0}, 'node_id must be an integer 1..127'),
    ({'rated_force_N': -1.0}, 'rated must be a finite number > 0'),
    ({'resolution_m': 0.0}, 'resolution_m must be a finite number > 0'),
    ({'polarity': 2}, 'polarity must be 1 or -1'),
    ({'typo': 1}, 'unknown keys'),
    ({'force_limit_N': 5000.0, 'rated_force_N': 0.1}, 'INTEGER16 range'),
])
def test_bad_units_are_refused_with_a_reason(patch, message):
    lm = {'node_id': 2, 'kind': 'linear', 'rated_force_N': 120.0, 'resolution_m': 8e-8,
          'force_limit_N': 400.0}
    lm.update(patch)
    raw = {'axes': {'screw_drive': {'node_id': 1, 'kind': 'rotary', 'rated_torque_Nm': 2.7,
                                    'lead_m': 0.005, 'counts_per_rev': 40000,
                                    'force_limit_N': 444.0},
                    'linear_motor': lm}}
    with pytest.raises(UnitsConfigError, match=message):
        config_from_dict(raw)


def test_duplicate_node_ids_refused(cfg):
    raw = {'axes': {
        'screw_drive': {'node_id': 3, 'kind': 'rotary', 'rated_torque_Nm': 2.7, 'lead_m': 0.005,
                        'counts_per_rev': 40000, 'force_limit_N': 444.0},
        'linear_motor': {'node_id': 3, 'kind': 'linear', 'rated_force_N': 120.0,
                         'resolution_m': 8e-8, 'force_limit_N': 400.0}}}
    with pytest.raises(UnitsConfigError, match='distinct node ids'):
        config_from_dict(raw)


def test_safety_section_validated():
    with pytest.raises(UnitsConfigError, match='watchdog_cycles'):
        config_from_dict({'axes': load_config_raw()['axes'], 'safety': {'watchdog_cycles': 0}})


def load_config_raw():
    import yaml

    from hfd_control.cia402.units import default_config_path
    with open(default_config_path()) as f:
        return yaml.safe_load(f)


def test_drive_raw_limits_take_the_smaller_of_scenario_and_drive():
    """Issue 17: config/cia402.yaml's force_limit_N (444 N screw drive, 400 N linear motor)
    against the reference scenario's raw limits (444, 1000) N (thesis_table_3_2.yaml)."""
    from hfd_control.cia402.units import drive_raw_limits
    cfg = load_config()
    limits, text = drive_raw_limits((444.0, 1000.0), cfg, 'config/cia402.yaml')
    assert limits == (444.0, 400.0)
    assert 'u2 raw limit 400 N from config/cia402.yaml, scenario asked 1000 N' in text
    assert 'u1 raw limit 444 N from the scenario (config/cia402.yaml allows 444 N)' in text
    assert drive_raw_limits(None, cfg)[0] == (444.0, 400.0)          # thesis conditions
    assert drive_raw_limits((100.0, 100.0), cfg)[0] == (100.0, 100.0)  # tighter: kept
