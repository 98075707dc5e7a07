"""Maps from the allocation signal ``v`` [N] to the force re-assignment ``u − u0`` [N].

* :func:`dynamic_null_space` — the PB allocator's ``[−G2; G1] H_v`` (eq. 3.15, 3.39) with
  ``H_v = D_ol/D_d``. In discrete time it is built on the *sampled* plant: with the ZOH plant
  ``z2 = (N1(z) u1 + N2(z) u2)/D(z)``, the map ``[−N2(z); N1(z)] / (z D_d(z))`` is an exact null
  space of the simulated plant (``N1·(−N2) + N2·N1 = 0``), so the table does not move
  differently whatever ``v`` is. ``D_d`` is the Butterworth of eq. (3.39) mapped to z by its poles
  (``z = e^{p dt}``); the extra ``z`` makes the map strictly proper (no algebraic loop); the gain
  is set so ``[−G2; G1] H_v → [−1; 1]`` at DC, i.e. ``v`` is in newtons.
* :func:`static_null_space` — the SMB allocator's ``B⊥`` (eq. 1.14), the null space of the DC gain.
* :func:`zero_map` — no allocation.
"""
from __future__ import annotations

import numpy as np

from .lti import DiscreteStateSpace
from .plant import TwoMassPlant


def butterworth_poles(order: int, cutoff_hz: float) -> np.ndarray:
    """Poles [rad/s] of an analog Butterworth low-pass."""
    wc = 2 * np.pi * cutoff_hz
    k = np.arange(order)
    return wc * np.exp(1j * np.pi * (2 * k + order + 1) / (2 * order))


def butterworth_poly(order: int, cutoff_hz: float, dc_gain_of_inverse: float = 1.0) -> np.ndarray:
    """Denominator polynomial ``D(s)`` of a Butterworth with ``D(0) = dc_gain_of_inverse``."""
    den = np.real(np.poly(butterworth_poles(order, cutoff_hz)))
    return den / den[-1] * dc_gain_of_inverse


def dynamic_null_space(plant: TwoMassPlant, order: int = 3, cutoff_hz: float = 16.0
                       ) -> DiscreteStateSpace:
    """Discrete ``[−H_v G2; H_v G1]``: one input ``v`` [N], outputs ``[Δu1, Δu2]`` [N]."""
    n1, n2, _ = plant.discrete_numerators()
    poles_z = np.exp(butterworth_poles(order, cutoff_hz) * plant.dt)
    # z · D_d(z); a plant of higher order than the two-mass model (a simulated machine,
    # core.machine) gets further poles at z = 0 (pure delays) so that the map stays proper
    delays = max(1, len(n1) - 1 - order)
    den = np.real(np.poly(np.concatenate([poles_z, np.zeros(delays)])))
    gain = np.polyval(den, 1.0) / np.polyval(n1, 1.0)             # H_v G1 -> 1 at DC
    n = len(den) - 1
    A = np.zeros((n, n))                                          # controllable companion form
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = gain * np.vstack([-n2[-n:], n1[-n:]])
    T = np.diag(1.0 / np.abs(np.polyval(den, 1.0)) ** (np.arange(n) / n))
    Ti = np.linalg.inv(T)
    return DiscreteStateSpace(Ti @ A @ T, Ti @ B, C @ T, np.zeros((2, 1)), plant.dt)


def static_null_space(dt: float) -> DiscreteStateSpace:
    """``B⊥ = [1, −1]ᵀ/√2``: orthonormal null space of the DC gain ``[k, k]`` of ``[G1n, G2n]``."""
    b = np.array([[1.0], [-1.0]]) / np.sqrt(2.0)
    return DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((2, 0)), b, dt)


def zero_map(dt: float) -> DiscreteStateSpace:
    """No re-assignment: ``u = u0``."""
    return DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((2, 0)),
                              np.zeros((2, 1)), dt)
