"""Static-model-based dynamic allocation for ``n`` inputs (Zaccarian [68]; thesis eq. 1.14-1.15).

``u = u0 + B⊥ w``, ``ẇ = −K_z B⊥ᵀ R u`` with ``B⊥`` an orthonormal basis of the null space of the
DC gain ``G(0)`` (eq. 1.14); forward Euler at ``dt``: ``w[k+1] = w[k] − dt K_z B⊥ᵀ R u[k]``. At
rest ``B⊥ᵀ R u = 0``: the static optimum of ``uᵀ R u`` among the inputs with the same DC output.
(The sign makes ``w`` descend the gradient of ``uᵀ R u``; eq. 1.15 as printed omits it.)
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import null_space

from ..errors import ConfigError


def static_null_space(G0) -> np.ndarray:
    """Orthonormal ``B⊥`` with ``G(0) B⊥ = 0`` (eq. 1.14), ``(n_u, n_u − rank G(0))``."""
    B = null_space(np.atleast_2d(np.asarray(G0, dtype=float)))
    if B.shape[1] == 0:
        raise ConfigError('the DC gain G(0) has no null space: SMB allocation needs more '
                          'inputs than independent DC output directions')
    return B


def smb_allocator(G0, R, kz: float, dt: float):
    """Discrete SMB block ``(A, B, C, D)``: input ``u`` (n_u), output ``Δu = B⊥ w``."""
    if not (np.isfinite(kz) and kz > 0):
        raise ConfigError(f'allocator.smb.kz must be a finite number > 0, got {kz!r}')
    Bp = static_null_space(G0)
    nr = Bp.shape[1]
    A = np.eye(nr)
    B = -dt * kz * Bp.T @ np.asarray(R, dtype=float)
    return A, B, Bp, np.zeros((Bp.shape[0], Bp.shape[0]))
