"""Per-sample blocks of the MIMO loop (the interface a node would wrap, STYLE §3).

Sample ``k``: ``du = allocator.output()`` (strictly proper), ``u = u0 + du``, then
``allocator.update(u)``. The same order as :func:`simulation.closed_loop`'s composite map
(test: equal to rounding).

* :class:`MimoNoAllocator` — ``du = 0``.
* :class:`MimoSmbAllocator` — ``du = B⊥ w``, ``w[k+1] = w[k] − dt K_z B⊥ᵀ R u[k]`` (eq. 1.15).
* :class:`MimoProxyAllocator` — ``du = [−N_z; D_z] T Ψ0⁻¹ v`` with ``v = H_fb u_D`` and
  ``u_D = [β_p, −β_r] u`` (eq. 4.24, 4.12, 4.28); ``proxy`` holds ``u_D[k]`` [√W].
"""
from __future__ import annotations

import numpy as np

from ..choices import AllocatorKind
from ..lti import DiscreteStateSpace
from .simulation import Block, MimoSystem


def _dss(b: Block, dt: float) -> DiscreteStateSpace:
    return DiscreteStateSpace(b.A, b.B, b.C, b.D, dt)


class MimoNoAllocator:
    """``u = u0``."""

    kind = 'none'

    def __init__(self, n_u: int):
        self._zero = np.zeros(n_u)

    def output(self) -> np.ndarray:
        return self._zero

    def update(self, u) -> None:
        pass

    def reset(self) -> None:
        pass


class MimoSmbAllocator:
    """Zaccarian's static-model-based allocator for ``n`` inputs (eq. 1.14-1.15)."""

    kind = 'smb'

    def __init__(self, smb: Block, dt: float):
        self._block = _dss(smb, dt)

    def output(self) -> np.ndarray:
        return self._block.C @ self._block.x

    def update(self, u) -> None:
        self._block.update(u)

    def reset(self) -> None:
        self._block.reset()


class MimoProxyAllocator:
    """Proxy-based allocator of Fig. 4.1 (feedback only, as §4.4)."""

    kind = 'pb'

    def __init__(self, beta: Block, h_fb: Block, null_map: Block, dt: float):
        self._beta, self._hfb, self._null = (_dss(b, dt) for b in (beta, h_fb, null_map))
        self.proxy = np.zeros(beta.C.shape[0])

    def output(self) -> np.ndarray:
        return self._null.C @ self._null.x

    def update(self, u) -> None:
        ud = self._beta.step(u)
        v = self._hfb.step(ud)
        self._null.update(v)
        self.proxy = ud

    def reset(self) -> None:
        for b in (self._beta, self._hfb, self._null):
            b.reset()
        self.proxy = np.zeros_like(self.proxy)


def make_allocator(system: MimoSystem, kind: str):
    """The per-sample allocator ``kind`` ('none', 'smb', 'pb') of a designed system."""
    dt = system.scenario.dt
    if kind == AllocatorKind.NONE:
        return MimoNoAllocator(system.scenario.plant.n_u)
    if kind == AllocatorKind.SMB:
        return MimoSmbAllocator(system.smb, dt)
    if kind == AllocatorKind.PB:
        return MimoProxyAllocator(system.beta, system.h_fb, system.null_map, dt)
    raise ValueError(f"allocator must be 'none', 'smb' or 'pb', got {kind!r}")
