"""The nominal closed loop (plant + nominal controller) as an exogenous system, the model the
optimal allocator's LQ preview and the causal limit forecast u0 with (docs/optimal_allocator.md).

Its own module so that :mod:`.controller_id` (which builds one from an identified controller)
and :mod:`.optimal` (which forecasts with it) import it, not each other.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Optional, Tuple

import numpy as np

from .lti import DiscreteStateSpace


class ControllerStateSpace(NamedTuple):
    """A linear nominal controller as ``q⁺ = A q + B_z z + B_r r``, ``u0 = C q + D_z z + D_r r``
    with ``z = (z1, z2, ż1, ż2)`` [m, m/s] the (nominal) plant state it reads and
    ``r = (y_d, v_d, a_d)`` [m, m/s, m/s²] the reference of the same sample; ``u0`` [N]."""

    A: np.ndarray      # (n_q, n_q)
    B_z: np.ndarray    # (n_q, 4)
    B_r: np.ndarray    # (n_q, 3)
    C: np.ndarray      # (2, n_q)
    D_z: np.ndarray    # (2, 4)
    D_r: np.ndarray    # (2, 3)

    def replay(self, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``u0`` [N] (n×2) of this controller from rest, driven by the logged state ``z``
        (n×4, the state it saw) and reference ``r`` (n×3): the controller alone, its own
        output never fed back — the check that it is the controller that made a log."""
        n = len(z)
        q = np.zeros(self.A.shape[0])
        out = np.empty((n, 2))
        B = np.hstack([self.B_z, self.B_r])
        Dy = np.hstack([self.D_z, self.D_r])
        A, C = self.A, self.C
        inp = np.column_stack([z, r])
        for k in range(n):
            out[k] = C @ q + Dy @ inp[k]
            q = A @ q + B @ inp[k]
        return out


def pid_on_z2(pid: DiscreteStateSpace, A_f: np.ndarray, B_f: np.ndarray, C_f: np.ndarray,
              D_f: np.ndarray) -> ControllerStateSpace:
    """A feedforward ``s⁺ = A_f s + B_f r``, ``u_ff = C_f s + D_f r`` (2 outputs) plus the
    discrete PID ``pid`` on ``e = y_d − z2`` acting on ``u2`` (eq. 3.38)."""
    Ac, Bc, Cc, Dc = pid.A, pid.B[:, 0], pid.C[0], float(pid.D[0, 0])
    ns, nc = A_f.shape[0], Ac.shape[0]
    e2 = np.array([0.0, 1.0, 0.0, 0.0])              # z2 in z
    y1 = np.array([1.0, 0.0, 0.0])                   # y_d in r
    to2 = np.array([[0.0], [1.0]])
    A = np.zeros((ns + nc, ns + nc))
    A[:ns, :ns], A[ns:, ns:] = A_f, Ac
    B_z = np.vstack([np.zeros((ns, 4)), -np.outer(Bc, e2)])
    B_r = np.vstack([B_f, np.outer(Bc, y1)])
    C = np.hstack([C_f, to2 @ Cc[None, :]])
    D_z = -Dc * to2 @ e2[None, :]
    D_r = D_f + Dc * to2 @ y1[None, :]
    return ControllerStateSpace(A, B_z, B_r, C, D_z, D_r)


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

    @classmethod
    def close(cls, plant_model: DiscreteStateSpace, ctrl: ControllerStateSpace) -> 'NominalLoop':
        """``ctrl`` closed with the plant model ``x⁺ = A_p x + B_u u0 + b_d d``, ``z = C_p x``
        (``ξ = [x_plant, q]``): ``A = [[A_p + B_u D_z C_p, B_u C], [B_z C_p, A_q]]``."""
        A_p, B, C_p = plant_model.A, plant_model.B, plant_model.C
        if C_p.shape[0] != 4 or np.any(plant_model.D[:, :2]):
            raise ValueError(f'NominalLoop.close needs a plant model with the 4 outputs z and no '
                             f'feedthrough, got C {C_p.shape}')
        B_u, b_d = B[:, :2], B[:, 2]
        npl, nq = A_p.shape[0], ctrl.A.shape[0]
        A = np.zeros((npl + nq, npl + nq))
        A[:npl, :npl] = A_p + B_u @ ctrl.D_z @ C_p
        A[:npl, npl:] = B_u @ ctrl.C
        A[npl:, :npl] = ctrl.B_z @ C_p
        A[npl:, npl:] = ctrl.A
        B_r = np.vstack([B_u @ ctrl.D_r, ctrl.B_r])
        B_d = np.concatenate([b_d, np.zeros(nq)])
        C = np.hstack([ctrl.D_z @ C_p, ctrl.C])
        return cls(A, B_r, B_d, C, np.array(ctrl.D_r, dtype=float), A_p, B_u, b_d)

    def simulate(self, r: np.ndarray, d: np.ndarray,
                 excitation: Optional[np.ndarray] = None) -> np.ndarray:
        """``u0`` [N] (n×2) of the loop from rest driven by the reference ``r`` (n×3) and the
        cut force ``d`` [N] (n); ``excitation`` (n×2, optional) is a known signal added to
        ``u0`` (:mod:`.excitation`): it drives the plant with it."""
        n = len(d)
        npl = self.A_p.shape[0]
        B_x = np.vstack([self.B_u, np.zeros((self.n - npl, 2))])
        x = np.zeros(self.n)
        out = np.empty((n, 2))
        A, B = self.A, np.hstack([self.B_r, self.B_d[:, None], B_x])
        exc = np.zeros((n, 2)) if excitation is None else np.asarray(excitation, dtype=float)
        inp = np.column_stack([r, d, exc])
        Cy = self.C
        D = self.D_r
        for k in range(n):
            out[k] = Cy @ x + D @ inp[k, :3] + inp[k, 4:]
            x = A @ x + B @ inp[k]
        return out

    @property
    def n(self) -> int:
        return self.A.shape[0]
