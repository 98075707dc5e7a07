"""Closed-loop runs of an over-actuated LTI plant with no, SMB or PB allocation (thesis §4.4).

Everything is discrete at ``dt``: the plant and the proxy ``[β_p, −β_r]`` by ZOH (inputs are
held between samples), ``H_fb`` by ZOH of the H∞ controller, the LQG designed on the ZOH plant.
The null space is made exact for the *sampled* plant: ``[−N_z; D_z](z) T · a(1)/a(z)`` from the
minimal null-space basis of ``G(z)`` (the same code as in ``s``), ``a(z)`` the Butterworth
pre-filter ``Ψ0`` with its poles mapped by ``z = e^{s dt}``, and the constant ``T`` making it
equal to the continuous ``[−N; D] Ψ0⁻¹`` at DC — so the output moves by rounding only.

Per sample ``k`` (signals are linear in the states and ``d[k]``)::

    u0 = C_c x_c                      (LQG, strictly proper)
    Δu = C_n x_n   (PB)  |  B⊥ w  (SMB)  |  0  (none)
    u  = u0 + Δu ;  u_D = β(u) ;  v = H_fb(u_D)
    y  = C x + D u + D_d d

The loop is one linear map; its matrices are built once by applying the sample to unit
vectors, then the run is ``[x; out] = M [x; d]`` per sample.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np
from scipy import signal

from ..choices import AllocatorKind
from ..errors import DesignError
from . import polymat as pm
from .coprime import CoprimeFraction, numerator_matrix, right_coprime_fraction
from .design import MimoPbAllocatorDesign, Realisation, butterworth, design_allocator, realise
from .nominal import lqg_controller
from .scenario import LtiScenario
from .smb import smb_allocator
from .spectral import ProxyDesign, proxy_design

#: the allocators of the MIMO runner (core.choices; no optimal allocator for a generic plant)
ALLOCATORS = tuple(k.value for k in (AllocatorKind.NONE, AllocatorKind.SMB, AllocatorKind.PB))


@dataclass
class Block:
    """Discrete ``(A, B, C, D)``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def zoh(cls, r: Realisation, dt: float) -> 'Block':
        if r.A.shape[0] == 0:
            return cls(np.zeros((0, 0)), np.zeros((0, r.D.shape[1])),
                       np.zeros((r.D.shape[0], 0)), r.D)
        Ad, Bd, Cd, Dd, _ = signal.cont2discrete((r.A, r.B, r.C, r.D), dt, method='zoh')
        return cls(Ad, Bd, Cd, Dd)

    @property
    def n(self) -> int:
        return self.A.shape[0]


@dataclass
class MimoSystem:
    """Designs (continuous) and discrete blocks of one scenario."""

    scenario: LtiScenario
    fraction: CoprimeFraction
    proxy: ProxyDesign
    allocator: MimoPbAllocatorDesign
    plant: Block            # inputs [u, d]
    controller: Block
    null_map: Block
    beta: Block
    h_fb: Block
    smb: Block
    null_fraction: CoprimeFraction   # minimal basis of the sampled plant


def discrete_null_map(plant_d: Block, n_u: int, X0: np.ndarray, order: int,
                      cutoff_hz: float, dt: float):
    """Exact null space of the sampled plant, equal to ``−X(0)`` at DC (module docstring)."""
    NGz, _ = numerator_matrix(plant_d.A, plant_d.B[:, :n_u], plant_d.C, plant_d.D[:, :n_u])
    frz = right_coprime_fraction(NGz)
    Xz = frz.X
    X1 = pm.evaluate(Xz, 1.0).real
    T = np.linalg.lstsq(X1, X0, rcond=None)[0]
    if np.abs(X1 @ T - X0).max() > 1e-6 * np.abs(X0).max():
        raise DesignError('the sampled and the continuous null spaces differ at DC '
                          '(G(z=1) should equal G(s=0) for a ZOH plant)')
    _, a = butterworth(order, cutoff_hz)
    az = np.real(np.poly(np.exp(np.roots(a) * dt)))
    num = -np.einsum('ikl,kj->ijl', Xz, T) * np.polyval(az, 1.0)
    if pm.col_degrees(num, 1e-12 * np.max(np.abs(num))).max() >= len(az) - 1:
        raise DesignError('the sampled null space is not strictly proper: raise '
                          'allocator.pb.prefilter_order')
    r = realise(num, az)
    return Block(r.A, r.B, r.C, r.D), frz


def build_system(sc: LtiScenario) -> MimoSystem:
    """Design every block of the scenario (coprime fraction, Ψ, β, H∞, LQG, SMB)."""
    p = sc.plant
    NG, _ = numerator_matrix(p.A, p.B, p.C, p.D)
    fraction = right_coprime_fraction(NG, p.n_y)
    proxy = proxy_design(fraction, p.R)
    alloc = design_allocator(proxy, sc.pb)
    Bfull = np.hstack([p.B, p.Bd])
    Dfull = np.hstack([p.D, p.Dd])
    plant = Block.zoh(Realisation(p.A, Bfull, p.C, Dfull), sc.dt)
    Ac, Bc, Cc, Dc = lqg_controller(plant.A, plant.B[:, :p.n_u], plant.C, plant.D[:, :p.n_u],
                                    plant.B[:, p.n_u], sc.dt, sc.nominal)
    X0 = pm.evaluate(fraction.X, 0.0).real
    null_map, frz = discrete_null_map(plant, p.n_u, X0, sc.pb.prefilter_order,
                                      sc.pb.prefilter_cutoff_hz, sc.dt)
    smb = Block(*smb_allocator(p.dcgain(), p.R, sc.smb_kz, sc.dt))
    return MimoSystem(sc, fraction, proxy, alloc, plant, Block(Ac, Bc, Cc, Dc), null_map,
                      Block.zoh(alloc.proxy, sc.dt), Block.zoh(alloc.h_fb, sc.dt), smb, frz)


def closed_loop(sys: MimoSystem, kind: str):
    """One-step matrices ``M = [[A, B], [C, D]]`` of the loop with allocator ``kind``;
    outputs ``[y, u, u0, u_D]``."""
    if kind not in ALLOCATORS:
        raise ValueError(f'allocator must be one of {ALLOCATORS}, got {kind!r}')
    P, K, Bt = sys.plant, sys.controller, sys.beta
    nu = sys.scenario.plant.n_u
    alloc = {'none': [], 'smb': [sys.smb], 'pb': [sys.null_map, sys.h_fb]}[kind]
    blocks = [P, K, Bt] + alloc
    sizes = [b.n for b in blocks]
    offs = np.concatenate([[0], np.cumsum(sizes)])
    nz = int(offs[-1])

    def part(z, i):
        return z[offs[i]:offs[i + 1]]

    pb, smb = kind == AllocatorKind.PB, kind == AllocatorKind.SMB

    def sample(z, d):
        xp, xc, xb = part(z, 0), part(z, 1), part(z, 2)
        u0 = K.C @ xc
        if pb:
            du = sys.null_map.C @ part(z, 3)
        elif smb:
            du = sys.smb.C @ part(z, 3)
        else:
            du = np.zeros(nu)
        u = u0 + du
        ud = Bt.C @ xb + Bt.D @ u
        ud_in = np.concatenate([u, [d]])
        y = P.C @ xp + P.D @ ud_in
        nxt = [P.A @ xp + P.B @ ud_in, K.A @ xc + K.B @ y, Bt.A @ xb + Bt.B @ u]
        if pb:
            xh = part(z, 4)
            v = sys.h_fb.C @ xh + sys.h_fb.D @ ud
            nxt += [sys.null_map.A @ part(z, 3) + sys.null_map.B @ v,
                    sys.h_fb.A @ xh + sys.h_fb.B @ ud]
        elif smb:
            nxt += [sys.smb.A @ part(z, 3) + sys.smb.B @ u]
        return np.concatenate(nxt), np.concatenate([y, u, u0, ud])

    cols = [sample(e, 0.0) for e in np.eye(nz)]
    dcol = sample(np.zeros(nz), 1.0)
    A = np.column_stack([c[0] for c in cols]) if nz else np.zeros((0, 0))
    C = np.column_stack([c[1] for c in cols])
    M = np.block([[A, dcol[0][:, None]], [C, dcol[1][:, None]]])
    rho = np.max(np.abs(np.linalg.eigvals(A)))
    if rho >= 1.0:
        raise DesignError(f'the sampled loop with allocator {kind!r} is unstable (spectral '
                          f'radius {rho:.6f}); a smaller run.dt_s or other weights may help')
    return M, nz


def simulate(sys: MimoSystem, kind: str, n_steps: Optional[int] = None) -> Dict[str, np.ndarray]:
    """Run the loop from rest; returns ``t`` [s], ``y``, ``u``, ``u0``, ``u_D`` (per sample)."""
    sc = sys.scenario
    n = sc.n_steps if n_steps is None else n_steps
    M, nz = closed_loop(sys, kind)
    t = np.arange(n) * sc.dt
    d = sc.disturbance.sample(t)
    ny, nu, nr = sc.plant.n_y, sc.plant.n_u, sys.beta.C.shape[0]
    out = np.empty((n, ny + 2 * nu + nr))
    xd = np.zeros(nz + 1)
    buf = np.empty(M.shape[0])
    for k in range(n):
        xd[nz] = d[k]
        np.dot(M, xd, out=buf)
        xd[:nz] = buf[:nz]
        out[k] = buf[nz:]
    return {'t': t, 'd': d, 'y': out[:, :ny], 'u': out[:, ny:ny + nu],
            'u0': out[:, ny + nu:ny + 2 * nu], 'u_D': out[:, ny + 2 * nu:]}


def power(run: Dict[str, np.ndarray], R: np.ndarray) -> np.ndarray:
    """Per-input power ``u_i (R u)_i`` per sample (sums to ``uᵀ R u``), shape (n, n_u)."""
    return run['u'] * (run['u'] @ R.T)


def metrics(run, ref_y, R, steady_window: float, dt: float) -> Dict[str, object]:
    """Table 4.1's columns: ``max_dy`` (vs the run without allocation), ``P_bar_total_W``
    (mean of ``uᵀRu`` over the run), steady-state ``P_W`` per input and ``P_total_W``
    (means over the last ``steady_window`` seconds), plus ``proxy_power`` (mean ``|u_D|²``
    in the window, the excess over the optimal split by eq. 4.21)."""
    Pk = power(run, R)
    m = max(1, int(round(steady_window / dt)))
    P_ss = Pk[-m:].mean(axis=0)
    return {'max_dy': float(np.max(np.abs(run['y'] - ref_y))),
            'P_bar_total_W': float(Pk.sum(axis=1).mean()),
            'P_W': [float(x) for x in P_ss],
            'P_total_W': float(P_ss.sum()),
            'proxy_power': float(np.mean(np.sum(run['u_D'][-m:] ** 2, axis=1)))}
