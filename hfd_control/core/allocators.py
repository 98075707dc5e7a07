"""Control allocators behind one interface (thesis Fig. 3.1-3.2, §3.3, §3.4.2.2, eq. 1.15).

Per sample ``k``: ``output(z)`` gives ``v[k]`` from the state after ``k−1`` (strictly proper;
``z`` is the plant state of sample k, which only
:class:`~hfd_control.core.optimal.OptimalAllocator` reads: ``needs_state``), the saturation
handler turns it into the applied ``v̂[k]`` and the forces ``u[k]``, then
``update(u0_1, u0_2, u1, u2, v_applied, z)`` advances the allocator.

* :class:`NoAllocator` — ``v = 0``.
* :class:`SmbAllocator` — Zaccarian's static-model-based allocator (eq. 1.15): ``u = u0 + B⊥ w``,
  ``ẇ = −K_z B⊥ᵀ R u`` (forward Euler); ``w`` follows the applied value (no wind-up).
* :class:`ProxyAllocator` — proxy-based allocator: ``v = H_ff u_D0 + H_fb u_D`` with
  ``u_D0 = β2 u0,1 − β1 u0,2`` and ``u_D = β2 u1 − β1 u2`` (eq. 3.2, 3.21).
* :class:`~hfd_control.core.optimal.OptimalAllocator` — causal LQ-preview allocator (beyond the
  thesis; its own module).
"""
from __future__ import annotations

import numpy as np

from .lti import DiscreteStateSpace


class NoAllocator:
    """``u = u0``: the nominal controller alone."""

    kind = 'none'

    def __init__(self):
        self.proxy = (0.0, 0.0)

    def output(self, z=None) -> float:
        return 0.0

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        pass

    def reset(self) -> None:
        pass


class SmbAllocator:
    """Static-model-based dynamic allocation (Zaccarian 2009; thesis eq. 1.14-1.15).

    ``w[k+1] = ŵ[k] − dt K_z B⊥ᵀ R u[k]``, ``v = w``; ``B⊥ = [1, −1]ᵀ/√2``. The state restarts
    from the applied ``ŵ`` so that a bounded ``w`` cannot wind up.
    """

    kind = 'smb'

    def __init__(self, R: np.ndarray, kz: float, dt: float):
        b = np.array([1.0, -1.0]) / np.sqrt(2.0)
        g = dt * kz * (b @ R)                      # row: dt K_z B⊥ᵀ R
        self._g1, self._g2 = float(g[0]), float(g[1])
        self.w = 0.0
        self.proxy = (0.0, 0.0)

    def output(self, z=None) -> float:
        return self.w

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        self.w = v_applied - (self._g1 * u1 + self._g2 * u2)

    def reset(self) -> None:
        self.w = 0.0


class ProxyAllocator:
    """Proxy-based allocator as one discrete linear system plus model-recovery anti-windup.

    Blocks (all discrete, built by :mod:`hfd_control.core.design`):

    * ``beta``  — ``[β2, −β1]``: 2 inputs (u1, u2) → proxy; used on ``u0`` and on ``u``;
    * ``hff``   — ``H_ff`` of eq. (3.43) (ZPETC with ``H0``), input ``u_D0``;
    * ``hfb``   — ``H_fb = K_AL W_d`` of eq. (3.40)-(3.41), input ``u_D``;
    * ``null``  — the null-space map ``[−H_v G2; H_v G1]`` (the saturation handler's copy).

    Anti-windup (model recovery, Zaccarian & Teel): when the handler applies ``v̂ ≠ v``, the
    proxy fed to ``H_fb`` is that of the unsaturated forces, ``u + N(z)(v − v̂)``, so the
    integrating ``H_fb`` does not wind up; without saturation it is the measured ``u_D``.
    """

    kind = 'pb'

    def __init__(self, beta: DiscreteStateSpace, hff: DiscreteStateSpace,
                 hfb: DiscreteStateSpace, null: DiscreteStateSpace, anti_windup: bool = True):
        self.blocks = dict(beta=beta, hff=hff, hfb=hfb, null=null)
        self.anti_windup = anti_windup
        nb, nf, nh = beta.n_states, hff.n_states, hfb.n_states
        nn = null.n_states if anti_windup else 0
        nba = nb if anti_windup else 0
        # state X = [x_beta(u0), x_beta(u), x_ff, x_fb, x_null(aw), x_beta(aw)]
        n = 2 * nb + nf + nh + nn + nba
        sb0, sb, sf, sh = slice(0, nb), slice(nb, 2 * nb), slice(2 * nb, 2 * nb + nf), \
            slice(2 * nb + nf, 2 * nb + nf + nh)
        sn = slice(sh.stop, sh.stop + nn)
        sba = slice(sn.stop, n)
        # inputs U = [u0_1, u0_2, u1, u2, dv] with dv = v − v̂
        A = np.zeros((n, n))
        B = np.zeros((n, 5))
        Cb, Db = beta.C, beta.D                   # 1x nb, 1x2
        # beta filters
        A[sb0, sb0] = beta.A
        B[sb0, 0:2] = beta.B
        A[sb, sb] = beta.A
        B[sb, 2:4] = beta.B
        # H_ff driven by u_D0 = Cb x_b0 + Db u0
        A[sf, sf] = hff.A
        A[sf, sb0] = hff.B @ Cb
        B[sf, 0:2] = hff.B @ Db
        if anti_windup:  # copy: du = N(z) dv; proxy_aw = beta(du)
            A[sn, sn] = null.A
            B[sn, 4:5] = null.B
            A[sba, sba] = beta.A
            A[sba, sn] = beta.B @ null.C          # null has D = 0
        # H_fb driven by u_D + proxy_aw (the proxy of u + N (v − v̂))
        A[sh, sh] = hfb.A
        A[sh, sb] = hfb.B @ Cb
        B[sh, 2:4] = hfb.B @ Db
        if anti_windup:
            A[sh, sba] = hfb.B @ Cb
            A[sh, sn] = hfb.B @ Db @ null.C
        Cv = np.zeros(n)
        Cv[sf] = hff.C[0]
        Cv[sh] = hfb.C[0]
        Cp = np.zeros((2, n))
        Cp[0, sb0] = Cb[0]
        Cp[1, sb] = Cb[0]
        Dp = np.zeros((2, 5))
        Dp[0, 0:2] = Db[0]
        Dp[1, 2:4] = Db[0]
        self._Cv = Cv
        self._M = np.block([[A, B], [Cp, Dp]])        # one product per update
        self._n = n
        self._xU = np.zeros(n + 5)
        self.x = np.zeros(n)
        self._v = 0.0
        self.proxy = (0.0, 0.0)

    def output(self, z=None) -> float:
        self._v = float(self._Cv @ self.x)
        return self._v

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        n = self._n
        xU = self._xU
        xU[:n] = self.x
        xU[n:] = (u0_1, u0_2, u1, u2, self._v - v_applied)
        out = self._M @ xU
        self.x = out[:n]
        self.proxy = (float(out[n]), float(out[n + 1]))

    def reset(self) -> None:
        self.x = np.zeros_like(self.x)
        self._v = 0.0
        self.proxy = (0.0, 0.0)
