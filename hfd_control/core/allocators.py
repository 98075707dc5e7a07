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

from typing import Tuple

import numpy as np

from .choices import AllocatorKind
from .errors import ConfigError
from .lti import DiscreteStateSpace


class NoAllocator:
    """``u = u0``: the nominal controller alone."""

    kind = AllocatorKind.NONE
    needs_state = False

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

    kind = AllocatorKind.SMB
    needs_state = False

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

    Blocks (all discrete, built by
    :func:`~hfd_control.core.allocator_design.discrete_pb_blocks`; ``null`` by
    :func:`~hfd_control.core.factory.build_null_map`):

    * ``beta``  — ``[β2, −β1]``: 2 inputs (u1, u2) → proxy; used on ``u0`` and on ``u``;
    * ``hff``   — ``H_ff`` of eq. (3.43) (ZPETC with ``H0``), input ``u_D0``;
    * ``hfb``   — ``H_fb = K_AL W_d`` of eq. (3.40)-(3.41), input ``u_D``;
    * ``null``  — the null-space map ``[−H_v G2; H_v G1]`` (the saturation handler's copy).

    Anti-windup (model recovery, Zaccarian & Teel): when the handler applies ``v̂ ≠ v``, the
    proxy fed to ``H_fb`` is that of the unsaturated forces, ``u + N(z)(v − v̂)``, so the
    integrating ``H_fb`` does not wind up; without saturation it is the measured ``u_D``.
    The joined system is :attr:`system` (:func:`proxy_allocator_system`); per update one
    product ``[x; U] → [x⁺; u_D0; u_D]``.
    """

    kind = AllocatorKind.PB
    needs_state = False

    def __init__(self, beta: DiscreteStateSpace, hff: DiscreteStateSpace,
                 hfb: DiscreteStateSpace, null: DiscreteStateSpace, anti_windup: bool = True):
        self.blocks = dict(beta=beta, hff=hff, hfb=hfb, null=null)
        self.anti_windup = anti_windup
        system = proxy_allocator_system(beta, hff, hfb, null, anti_windup)
        if np.any(system.D[0] != 0):
            raise ConfigError('the proxy allocator\'s H_ff and H_fb must be strictly proper '
                              '(v[k] comes from the state after k-1), got a feedthrough')
        self.system = system
        n = system.n_states
        self._Cv = system.C[0].copy()
        self._M = np.block([[system.A, system.B], [system.C[1:], system.D[1:]]])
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


def proxy_allocator_system(beta: DiscreteStateSpace, hff: DiscreteStateSpace,
                           hfb: DiscreteStateSpace, null: DiscreteStateSpace,
                           anti_windup: bool = True) -> DiscreteStateSpace:
    """The proxy allocator as one block: inputs ``U = [u0_1, u0_2, u1, u2, dv]`` [N] with
    ``dv = v − v̂``, outputs ``[v, u_D0, u_D]`` [N] (eq. 3.2, 3.21)::

        v = H_ff β(u0) + H_fb (β(u) + β(N dv)),   u_D0 = β(u0),   u_D = β(u)

    (the ``β(N dv)`` term, the anti-windup copy, only with ``anti_windup``; ``null`` must be
    strictly proper). States ``[x_β(u0), x_β(u), x_ff, x_fb, x_N(dv), x_β(N dv)]``: the order
    of the hand-written matrices this replaced, so every run stays bit-identical.
    """
    dt = beta.dt
    one = DiscreteStateSpace.static([[1.0]], dt)
    # u0 -> [u_D0, H_ff u_D0]; states [b0, f]
    ff = beta.series(one.stack_outputs(hff))
    composed: Tuple[Tuple[str, DiscreteStateSpace], ...]
    if anti_windup:
        # [u, du] -> [u_D, H_fb (u_D + β du)]; states [b, ba, h]
        hfb_of_sum = DiscreteStateSpace.static([[1.0, 1.0]], dt).series(hfb)
        fb = beta.append(beta).series(
            DiscreteStateSpace.static([[1.0, 0.0]], dt).stack_outputs(hfb_of_sum))
        # [u, dv] -> [u, du = N dv] -> ...; states [n, b, ba, h]
        fb = DiscreteStateSpace.static(np.eye(2), dt).append(null).series(fb)
        composed = (('b0', beta), ('f', hff), ('n', null), ('b', beta), ('ba', beta),
                    ('h', hfb))
    else:
        # [u, dv] -> [u_D, H_fb u_D], dv unused; states [b, h]
        fb = beta.series(one.stack_outputs(hfb)).append(
            DiscreteStateSpace.static(np.zeros((0, 1)), dt))
        composed = (('b0', beta), ('f', hff), ('b', beta), ('h', hfb))
    # [u_D0, v_ff, u_D, v_fb] -> [v, u_D0, u_D]
    pick = DiscreteStateSpace.static([[0.0, 1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0],
                                      [0.0, 0.0, 1.0, 0.0]], dt)
    start, where = 0, {}
    for name, block in composed:
        where[name] = start + np.arange(block.n_states)
        start += block.n_states
    order = np.concatenate([where[name] for name in ('b0', 'b', 'f', 'h', 'n', 'ba')
                            if name in where])
    return ff.append(fb).series(pick).reorder_states(order)
