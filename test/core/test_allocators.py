"""The proxy-based allocator (core.allocators.ProxyAllocator) against the thesis' equations.

* ``v = H_ff u_D0 + H_fb u_D`` (Fig. 3.2, eq. 3.21 before the loop is closed) with
  ``u_D0 = β2 u0,1 − β1 u0,2`` and ``u_D = β2 u1 − β1 u2`` (eq. 3.2), ``β_i = num_i/ψ``
  (eq. 3.3), ``H_ff = ψ D_d H0/ψ(0)²`` (eq. 3.43), ``H_fb = K_AL ω0²/((s + ε)(s² + 2ζω0 s +
  ω0²))`` (eq. 3.40-3.41), each block sampled with ZOH as the design does: evaluated here
  independently with python-control (``tf → ss``, ``c2d``, ``forced_response``) from the design
  polynomials.
* ``u = u0 + N v`` (eq. 3.15): the null space leaves the table alone, on a ZOH model of the
  plant built here from eq. (3.28) with python-control.
* Model-recovery anti-windup (Fig. 3.2 dotted lines, §3.3.3): with ``v̂ ≠ v`` applied
  (``u = u0 + N v̂``) the allocator's copy of ``N`` is driven by ``v − v̂``, so ``H_fb`` sees the
  proxy of ``u0 + N v`` and ``v`` is that of the unconstrained run.

Reference scenario of thesis Table 3.2 at 10 kHz.
"""
import control
import numpy as np
import pytest

from hfd_control.core.allocator_design import PbDesign, discrete_pb_blocks
from hfd_control.core.allocators import ProxyAllocator, proxy_allocator_system
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.plant import MotorParams, PlantParams, TwoMassPlant

DT = 1e-4                       # [s] thesis Table 3.2 rate, 10 kHz
N_STEPS = 5000                  # 0.5 s
T = np.arange(N_STEPS) * DT


@pytest.fixture(scope='module')
def design():
    plant = TwoMassPlant(PlantParams(), DT)
    blocks, res = discrete_pb_blocks(plant, MotorParams(), PbDesign())
    cfg = PbDesign()        # the null-space map of the same design (core.factory.build_null_map)
    return dict(blocks, null=dynamic_null_space(plant, cfg.hv_order, cfg.hv_cutoff_hz)), res


def _allocator(blocks, anti_windup=True) -> ProxyAllocator:
    return ProxyAllocator(blocks['beta'], blocks['hff'], blocks['hfb'], blocks['null'],
                          anti_windup=anti_windup)


def _u0() -> np.ndarray:
    """A 200 N, 5 Hz sine on the screw drive and a 100 N step at 10 ms on the linear motor [N]."""
    return np.column_stack([200.0 * np.sin(2 * np.pi * 5.0 * T), 100.0 * (T >= 0.01)])


def _zoh(num, den):
    return control.c2d(control.ss(control.tf(num, den)), DT, 'zoh')


def _response(g, x):
    return control.forced_response(g, T=T, U=x).outputs


def _peak(x) -> float:
    return float(np.max(np.abs(x)))


def test_output_and_proxies_follow_eq_3_2_and_3_21(design):
    blocks, res = design
    alloc = _allocator(blocks)
    u0 = _u0()
    # measured forces other than u0 (a 37 Hz sine and a step), so H_fb has its own input
    u = u0 + np.column_stack([30.0 * np.sin(2 * np.pi * 37.0 * T), -20.0 * (T >= 0.2)])
    v, proxy = np.empty(N_STEPS), np.empty((N_STEPS, 2))
    for k in range(N_STEPS):
        v[k] = alloc.output()
        alloc.update(u0[k, 0], u0[k, 1], u[k, 0], u[k, 1], v[k])     # v̂ = v
        proxy[k] = alloc.proxy
    cfg = PbDesign()
    w0 = 2 * np.pi * cfg.omega0_hz
    psi0 = np.polyval(res.psi, 0.0)
    beta1, beta2 = _zoh(res.beta1_num, res.psi), _zoh(res.beta2_num, res.psi)        # eq. 3.3
    h_ff = _zoh(np.polymul(res.psi, res.d_d) / psi0 ** 2, res.h0_den)                 # eq. 3.43
    h_fb = _zoh([res.k_al * w0 ** 2], res.w_d_den)                                    # 3.40-41
    u_d0 = _response(beta2, u0[:, 0]) - _response(beta1, u0[:, 1])                    # eq. 3.2
    u_d = _response(beta2, u[:, 0]) - _response(beta1, u[:, 1])
    v_ref = _response(h_ff, u_d0) + _response(h_fb, u_d)      # strictly proper: v[k] from k−1
    # two realisations of the same sampled transfer functions: equal to rounding (measured
    # 5e-15 relative for the proxies, 2e-14 for v); 1e-10 of the peak leaves room for BLAS
    assert _peak(v_ref) > 1e3 and _peak(u_d0) > 1.0          # a test that sees the signals
    np.testing.assert_allclose(proxy[:, 0], u_d0, rtol=0, atol=1e-10 * _peak(u_d0))
    np.testing.assert_allclose(proxy[:, 1], u_d, rtol=0, atol=1e-10 * _peak(u_d))
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-10 * _peak(v_ref))


def _run_with_handler(blocks, v_hat_of, anti_windup=True):
    """Allocator, the handler's null-space copy ``u = u0 + N v̂`` and ``v̂ = v_hat_of(v)``."""
    alloc = _allocator(blocks, anti_windup)
    null = blocks['null'].copy()
    u0 = _u0()
    v, v_hat, u = np.empty(N_STEPS), np.empty(N_STEPS), np.empty((N_STEPS, 2))
    x_copy = np.empty((N_STEPS, null.n_states))
    n_b, n_f, n_h = (blocks[name].n_states for name in ('beta', 'hff', 'hfb'))
    first = 2 * n_b + n_f + n_h              # the anti-windup copy's x_N (proxy_allocator_system)
    for k in range(N_STEPS):
        v[k] = alloc.output()
        v_hat[k] = v_hat_of(v[k])
        u[k] = u0[k] + null.step((v_hat[k],))                      # eq. 3.15, D = 0
        alloc.update(u0[k, 0], u0[k, 1], u[k, 0], u[k, 1], v_hat[k])
        if anti_windup:
            x_copy[k] = alloc.x[first:first + null.n_states]
    return u0, v, v_hat, u, x_copy


def test_null_space_moves_no_table_force(design):
    blocks, _ = design
    u0, v, v_hat, u, _ = _run_with_handler(blocks, lambda x: x)
    du = u - u0
    # u − u0 is N v: the null map's response to v, independently (measured 1e-16 relative)
    null = blocks['null']
    du_ref = control.forced_response(control.ss(null.A, null.B, null.C, null.D, DT), T=T,
                                     U=v_hat).outputs.T
    np.testing.assert_allclose(du, du_ref, rtol=0, atol=1e-12 * _peak(du_ref))
    # the table position z2 on the ZOH plant of eq. (3.28), inputs [u1, u2, d]
    A, B, C, D = PlantParams().state_space()
    plant = control.c2d(control.ss(A, B, C, D), DT, 'zoh')
    z2_null = control.forced_response(plant, T=T, U=np.vstack([du.T, np.zeros(N_STEPS)])
                                      ).outputs[1]
    z2_one = control.forced_response(plant, T=T, U=np.vstack([du[:, 0], np.zeros((2, N_STEPS))])
                                     ).outputs[1]
    # N v moves up to 2 kN on the screw drive, which alone would move the table by 17 mm;
    # together the two motors' shares cancel: measured 2.3e-11 of the one-motor motion (N is
    # built on the sampled plant's numerators, the ZOH plant here is python-control's own).
    # 1e-8 is 400 times that and 4e4 below the 4e-4 of a null space one sample late
    assert _peak(du[:, 0]) > 1e3 and _peak(z2_one) > 1e-2
    assert _peak(z2_null) < 1e-8 * _peak(z2_one)


def test_anti_windup_recovers_the_unconstrained_v(design):
    blocks, _ = design
    _, v_free, _, u_free, _ = _run_with_handler(blocks, lambda x: x)
    # |v| settles near 100 N after the 5.9 kN transient of the u0 step: ±50 N cuts 4936 of the
    # 5000 samples
    limit = 50.0
    clip = lambda x: min(max(x, -limit), limit)       # noqa: E731
    u0, v, v_hat, u, x_copy = _run_with_handler(blocks, clip)
    assert np.count_nonzero(v != v_hat) > 0.9 * N_STEPS
    # the internal copy of N is driven by v − v̂ (it follows the applied v̂): against the null
    # map's own response, independently
    null = blocks['null']
    x_ref = control.forced_response(control.ss(null.A, null.B, null.C, null.D, DT), T=T,
                                    U=v - v_hat, return_x=True).states.T
    # x_copy is the state after sample k, the reference's at k+1
    np.testing.assert_allclose(x_copy[:-1], x_ref[1:], rtol=0, atol=1e-12 * _peak(x_ref))
    # H_fb sees β(u + N (v − v̂)) = β(u0 + N v): v is the unconstrained run's, to rounding
    # (measured 2e-13 of the peak: two copies of N and the order of the sums differ)
    np.testing.assert_allclose(v, v_free, rtol=0, atol=1e-10 * _peak(v_free))
    assert _peak(u - u_free) > 10.0                   # while the applied forces differ
    # without the copy H_fb integrates the cut proxy: v winds away from the unconstrained run
    # (measured by 152 N, 1.5 times its steady level): the check above can fail
    _, v_wound, _, _, _ = _run_with_handler(blocks, clip, anti_windup=False)
    assert _peak(v_wound - v_free) > limit


def test_without_anti_windup_the_copy_is_left_out(design):
    blocks, _ = design
    with_copy = proxy_allocator_system(blocks['beta'], blocks['hff'], blocks['hfb'],
                                       blocks['null'], anti_windup=True)
    without = proxy_allocator_system(blocks['beta'], blocks['hff'], blocks['hfb'],
                                     blocks['null'], anti_windup=False)
    assert with_copy.n_states - without.n_states == (blocks['null'].n_states
                                                     + blocks['beta'].n_states)
    np.testing.assert_array_equal(without.B[:, 4], 0.0)          # dv reaches nothing
    # the same map from [u0, u] to [v, u_D0, u_D]
    w = np.array([1.0, 30.0, 300.0, 3000.0])
    np.testing.assert_allclose(without.freqresp(w)[:, :, :4], with_copy.freqresp(w)[:, :, :4],
                               rtol=1e-9)
