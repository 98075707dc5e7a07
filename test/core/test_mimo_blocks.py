"""The per-sample MIMO loop (core.mimo.loop: the blocks the graph's nodes wrap, in the graph's
order; the reference the graph equals bit for bit) gives the composite offline run
(simulation.closed_loop) to rounding: same sample order, same matrices.

Rounding is amplified in the PB loop: H_fb (H∞, γ ≈ 1e4) has quasi-integrator poles
(1 − ε dt = 1 − 1e-9 per sample) and gains ~1e3, so the two summation orders drift apart by
6e-8 of max |u| in 0.3 s (5e-6 absolute, 6e-7 relative, after 10 s, then bounded — measured
over 30 s); none and SMB agree to 1e-9. The tolerance for PB is therefore 1e-6 relative."""
import warnings
from pathlib import Path

import numpy as np
import pytest

from hfd_control.core.mimo.loop import (build_mimo_loop, channel_names, proxy_of,
                                        run_per_sample)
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
    run = run_per_sample(build_mimo_loop(system, kind, n))
    rel = 1e-6 if kind == 'pb' else 1e-9
    run_ud = run['u_D'] if kind == 'pb' else proxy_of(system, run['u'])
    for key, ours in (('u', run['u']), ('u0', run['u0']), ('y', run['y']), ('u_D', run_ud)):
        scale = max(np.abs(ref[key]).max(), 1e-300)
        assert np.abs(ours - ref[key]).max() <= rel * scale, key
    assert np.array_equal(run['u'], run['u0'] + run['du'])   # u = u0 + Δu, sample by sample
    if kind == 'none':
        assert not run['du'].any()


def test_per_sample_loop_is_the_graph_order(system):
    """The reference's first samples by hand: y[0] = D_d d[0] = 0 (x = 0, D_d = 0 for §4.4's
    G_d = G(:, 1)), u0[0] = 0 (x_c = 0); y[1] = C B_d d[0] + C B u[0] with u[0] = 0 and
    d[0] = 100 sin(0) = 0, so y[1] = 0 too; from sample 2 on the sine is in."""
    run = run_per_sample(build_mimo_loop(system, 'pb', 3))
    p = system.plant
    assert run['y'][0, 0] == 0.0 and run['u'][0].tolist() == [0.0, 0.0, 0.0]
    d1 = run['d'][1]
    y2 = p.C @ (p.B[:, 3] * d1)               # x[1] = 0, so x[2] = B_d d[1] + B u[1]
    u1 = run['u'][1]
    y2 = y2 + p.C @ (p.B[:, :3] @ u1)
    assert abs(run['y'][2, 0] - y2[0]) <= 1e-12 * max(abs(y2[0]), 1e-300)


def test_channel_names():
    assert channel_names(3, 1, 2) == (('u1', 'u2', 'u3'), ('y1',), ('u_D1', 'u_D2'))


def test_per_sample_loop_needs_a_strictly_proper_plant(system):
    import dataclasses

    from hfd_control.core.errors import ConfigError
    p = system.plant
    D = p.D.copy()
    D[0, 2] = 0.5
    bad = dataclasses.replace(system, plant=dataclasses.replace(p, D=D))
    with pytest.raises(ConfigError, match=r'needs plant.D = 0.*\[\[0.0, 0.0, 0.5\]\]'):
        build_mimo_loop(bad, 'pb', 10)
    with pytest.raises(ConfigError, match="one of none, smb, pb for an lti plant, got 'optimal'"):
        build_mimo_loop(system, 'optimal', 10)


def test_mimo_core_imports_without_rclpy():
    """STYLE §1 for the new package: the MIMO core and its CLI import with rclpy unavailable."""
    import subprocess
    import sys
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'import hfd_control.core.mimo.blocks, hfd_control.core.mimo.loop\n'
            'import hfd_control.mimo\n'
            'assert "rclpy" not in {m for m in sys.modules if sys.modules[m] is not None}\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
