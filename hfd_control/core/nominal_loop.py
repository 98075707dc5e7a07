"""The nominal closed loop (plant + nominal controller) as an exogenous system, the model the
optimal allocator's LQ preview and the causal limit forecast u0 with (docs/optimal_allocator.md).

Its own module so that :mod:`.controller_id` (which builds one from an identified controller)
and :mod:`.optimal` (which forecasts with it) import it, not each other.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .lti import DiscreteStateSpace


@dataclass(frozen=True)
class NominalLoop:
    """The nominal loop (plant + nominal controller) as ``ξ⁺ = A ξ + B_r r + B_d d``,
    ``u0 = C ξ + D_r r`` with ``ξ = [x_plant (4), x_pid]`` and ``r = (y_d, v_d, a_d)``.

    Rigid-body feedforward ``[m1 a + b1 v; m2 a + b2 v]`` (eq. 3.37) and the PID on ``u2``
    (eq. 3.38) — the blocks of :class:`~hfd_control.core.nominal.NominalController`.
    """

    A: np.ndarray
    B_r: np.ndarray
    B_d: np.ndarray
    C: np.ndarray
    D_r: np.ndarray
    A_p: np.ndarray        # plant: x⁺ = A_p x + B_u u + b_d d
    B_u: np.ndarray
    b_d: np.ndarray
    #: how the allocator advances its copy of the controller state: None = by the model
    #: (``A[4:], B_r[4:]``), or ``(A_x, B_x, E_u)`` with
    #: ``x_c⁺ = A_x ξ + B_x r + E_u u0`` from the *measured* u0 (an identified register)
    register: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]] = None

    @classmethod
    def build(cls, plant_model: DiscreteStateSpace, controller) -> 'NominalLoop':
        A_p, B = plant_model.A, plant_model.B
        B_u, b_d = B[:, :2], B[:, 2]
        pid = controller.pid
        p = controller.plant
        nc = pid.n_states
        Ac, Bc, Cc, Dc = pid.A, pid.B[:, 0], pid.C[0], float(pid.D[0, 0])
        npl = A_p.shape[0]           # 4; more for a simulated machine (core.machine), z2 second
        n = npl + nc
        C = np.zeros((2, n))
        C[1, 1] = -Dc
        C[1, npl:] = Cc
        D_r = np.array([[0.0, p.b1, p.m1], [Dc, p.b2, p.m2]])
        A = np.zeros((n, n))
        A[:npl, :npl] = A_p
        A[:npl, :] += B_u @ C
        A[npl:, npl:] = Ac
        A[npl:, 1] = -Bc
        B_r = np.zeros((n, 3))
        B_r[:npl] = B_u @ D_r
        B_r[npl:, 0] = Bc
        B_d = np.zeros(n)
        B_d[:npl] = b_d
        return cls(A, B_r, B_d, C, D_r, A_p, B_u, b_d)

    @property
    def n(self) -> int:
        return self.A.shape[0]
