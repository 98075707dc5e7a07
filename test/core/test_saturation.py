"""Saturation handler: transparent without active limits; internal-model forecast."""
import numpy as np
import pytest

from hfd_control.core.filters import lowpass_block
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.plant import PlantParams, TwoMassPlant
from hfd_control.core.saturation import ForceLimits, HarmonicPredictor, SaturationHandler

DT = 1e-4


def _null():
    return dynamic_null_space(TwoMassPlant(PlantParams(), DT))


def test_without_limits_forces_are_u0_plus_null_space_map():
    sat, ref = SaturationHandler(_null()), _null()
    rng = np.random.default_rng(0)
    for u01, u02, v in rng.normal(0, 50, (500, 3)):
        u1, u2, vh = sat.step(u01, u02, v)
        du = ref.step((v,))
        assert vh == v
        assert (u1, u2) == (u01 + du[0], u02 + du[1])


def test_inactive_limits_change_nothing_bit_for_bit():
    free = SaturationHandler(_null())
    wide = SaturationHandler(_null(), ForceLimits.symmetric(1e6), lowpass_block(16.0, DT))
    rng = np.random.default_rng(1)
    for u01, u02, v in rng.normal(0, 50, (2000, 3)):
        assert free.step(u01, u02, v) == wide.step(u01, u02, v)
    assert wide.clipped_count == 0 and wide.infeasible_count == 0


def test_active_limit_moves_force_to_the_other_motor_at_low_frequency():
    # constant demand of 150 N on the screw drive against a 100 N limit: in steady state the
    # handler re-assigns 50 N to the linear motor through the null space ([−1, 1] at DC)
    sat = SaturationHandler(_null(), ForceLimits.symmetric(100.0), lowpass_block(16.0, DT))
    for _ in range(20000):
        u1, u2, _ = sat.step(150.0, 0.0, 0.0)
    assert u1 == pytest.approx(100.0, abs=1.0)
    assert u2 == pytest.approx(50.0, abs=1.0)


def test_harmonic_predictor_forecasts_dc_plus_harmonic():
    w0 = 20 * np.pi
    pred = HarmonicPredictor(w0, DT, q=1e-4)
    t = np.arange(20000) * DT
    y = 80.0 + 25.0 * np.cos(w0 * t + 0.3)
    for yk in y:
        pred.update((yk, -yk))
    p = 200                                   # 20 ms ahead
    f = pred.forecast(np.linalg.matrix_power(pred.A, p))
    t_ahead = (len(t) - 1 + p + 1) * DT       # forecast of the sample after the next p
    expect = 80.0 + 25.0 * np.cos(w0 * t_ahead + 0.3)
    assert f[0] == pytest.approx(expect, abs=0.5)
    lo, hi = pred.envelope()
    assert hi[0] == pytest.approx(105.0, abs=0.5) and lo[0] == pytest.approx(55.0, abs=0.5)
