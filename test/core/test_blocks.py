"""Trajectory, nominal controller, disturbance, discrete blocks."""
import control
import numpy as np
import pytest
from scipy import signal

from hfd_control.core.disturbance import DisturbanceConfig, disturbance_sequence
from hfd_control.core.lti import DiscreteStateSpace
from hfd_control.core.nominal import PidGains
from hfd_control.core.trajectory import TrajectoryLimits, profile


def test_trajectory_limits_and_timing():
    lim = TrajectoryLimits()
    # docs/design_basis.md §3: with 50 mm the move lasts 5.62 s and cruises from 0.62 s to 5.0 s
    assert lim.duration == pytest.approx(5.62, abs=1e-12)
    t = np.arange(0, 6, 1e-4)
    p, v, a = profile(lim, t)
    assert p[-1] == pytest.approx(0.05, abs=1e-15)
    assert v.max() == pytest.approx(0.010, rel=1e-9) and a.max() == pytest.approx(0.020, rel=1e-9)
    jerk = np.diff(a) / 1e-4
    assert np.abs(jerk).max() <= 0.200 * (1 + 1e-6)
    cruise = t[v >= 0.010 * (1 - 1e-12)]
    assert cruise[0] == pytest.approx(0.62, abs=2e-4)
    assert cruise[-1] == pytest.approx(5.0, abs=2e-4)
    # analytic derivatives agree with numerical differentiation of the position
    np.testing.assert_allclose(np.gradient(p, t), v, atol=1e-8)


def test_pid_tustin_matches_python_control():
    g = PidGains()
    num, den = g.transfer_function()
    blk = DiscreteStateSpace.from_tf(num, den, 1e-4, 'tustin')
    ref = control.c2d(control.tf(num, den), 1e-4, method='tustin')
    e = np.random.default_rng(0).normal(0, 1e-5, 500)
    y = [blk.step((x,))[0] for x in e]
    yr = control.forced_response(ref, U=e).outputs
    np.testing.assert_allclose(y, yr, rtol=1e-7, atol=1e-9)


def test_disturbance_sequence_statistics():
    cfg = DisturbanceConfig()
    dt = 1e-4
    d = disturbance_sequence(cfg, dt, 56200, seed=0)
    t = np.arange(56200) * dt
    assert np.all(d[t < 0.999] == 0) and np.all(d[t > 4.501] == 0)
    inside = (t > 1.0) & (t < 4.5)
    noise = d[inside] - (100 * np.cos(20 * np.pi * t[inside]) - 100)
    # filtered-noise variance σ² (1 − a)/(1 + a), a = e^{−ω_d dt} (ZOH first order)
    a = np.exp(-60 * np.pi * dt)
    assert noise.var() == pytest.approx(100 ** 2 * (1 - a) / (1 + a), rel=0.1)
    np.testing.assert_array_equal(d, disturbance_sequence(cfg, dt, 56200, seed=0))
    assert not np.array_equal(d, disturbance_sequence(cfg, dt, 56200, seed=1))


def test_block_interface_step_equals_output_then_update():
    b = DiscreteStateSpace.from_tf([1.0, 3.0], [1.0, 2.0, 5.0], 1e-3)
    c = DiscreteStateSpace.from_tf([1.0, 3.0], [1.0, 2.0, 5.0], 1e-3)
    for u in (1.0, -2.0, 0.5):
        y = c.output((u,))
        c.update((u,))
        np.testing.assert_allclose(b.step((u,)), y, rtol=1e-14)
    b.reset()
    assert not b.x.any()
    # against scipy.signal.dlsim
    A, B, C, D, _ = signal.cont2discrete(signal.tf2ss([1.0, 3.0], [1.0, 2.0, 5.0]), 1e-3)
    u = np.linspace(-1, 1, 50)
    _, yr, _ = signal.dlsim((A, B, C, D, 1e-3), u)
    y = [b.step((x,))[0] for x in u]
    np.testing.assert_allclose(y, yr[:, 0], rtol=1e-9, atol=1e-12)
