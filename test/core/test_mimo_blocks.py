"""The per-sample MIMO blocks (what a node would wrap) give the composite offline run
(simulation.closed_loop) to rounding: same sample order, same matrices.

Rounding is amplified in the PB loop: H_fb (H∞, γ ≈ 1e4) has quasi-integrator poles
(1 − ε dt = 1 − 1e-9 per sample) and gains ~1e3, so the two summation orders drift apart by
6e-8 of max |u| in 0.3 s (5e-6 absolute, 6e-7 relative, after 10 s, then bounded — measured
over 30 s); none and SMB agree to 1e-9. The tolerance for PB is therefore 1e-6 relative."""
import warnings
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.lti import DiscreteStateSpace
from hfd_control.core.mimo.blocks import make_allocator
from hfd_control.core.mimo.scenario import load_scenario
from hfd_control.core.mimo.simulation import build_system, simulate

SINE = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'thesis_4_4_sine.yaml'


@pytest.fixture(scope='module')
def system():
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return build_system(load_scenario(SINE))


@pytest.mark.parametrize('kind', ['none', 'smb', 'pb'])
def test_per_sample_equals_composite(system, kind):
    n = 3000                                  # 0.3 s: the allocators' transients are active
    ref = simulate(system, kind, n)
    sc = system.scenario
    p, c = system.plant, system.controller
    plant = DiscreteStateSpace(p.A, p.B, p.C, p.D, sc.dt)
    ctrl = DiscreteStateSpace(c.A, c.B, c.C, c.D, sc.dt)
    alloc = make_allocator(system, kind)
    u_all = np.empty((n, sc.plant.n_u))
    y_all = np.empty((n, sc.plant.n_y))
    d = sc.disturbance.sample(np.arange(n) * sc.dt)
    for k in range(n):
        u0 = ctrl.C @ ctrl.x                  # strictly proper LQG
        u = u0 + alloc.output()
        ud = np.concatenate([u, [d[k]]])
        y = plant.output(ud)
        ctrl.update(y)
        alloc.update(u)
        plant.update(ud)
        u_all[k], y_all[k] = u, y
    rel = 1e-6 if kind == 'pb' else 1e-9
    scale = np.abs(ref['u']).max()
    assert np.abs(u_all - ref['u']).max() <= rel * scale
    assert np.abs(y_all - ref['y']).max() <= rel * np.abs(ref['y']).max()
    if kind == 'pb':
        assert np.abs(alloc.proxy - ref['u_D'][-1]).max() <= rel * np.abs(ref['u_D']).max()


def test_mimo_core_imports_without_rclpy():
    """STYLE §1 for the new package: the MIMO core and its CLI import with rclpy unavailable."""
    import subprocess
    import sys
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'import hfd_control.core.mimo.blocks, hfd_control.core.mimo.simulation\n'
            'import hfd_control.mimo\n'
            'assert "rclpy" not in {m for m in sys.modules if sys.modules[m] is not None}\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
