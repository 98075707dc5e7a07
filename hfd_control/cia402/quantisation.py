"""How far drive-unit quantisation can move the tracking error and the power (a-priori bounds).

Through the CiA 402 driver the loop differs from ``plant_sim`` only by quantisation
(:meth:`~hfd_control.cia402.units.AxisUnits.quantise_force`, ``quantise_position``):

* the table position is floored to encoder counts: ``n = z2_meas − z2 ∈ (−q_z, 0]``;
* each force is rounded to per mille of rated torque: ``ε_i ∈ [−q_i/2, q_i/2]``.

With the nominal loop ``L = C G2`` (PID on ``u2``; the no-allocator case, where ``u1`` is the
feedforward) the changes of the table error and of the applied linear-motor force are

.. math::  Δe = T n − G_2 S ε_2 − G_1 S ε_1, \\qquad Δu_2 = −C S n + S ε_2 − C G_1 S ε_1,

``S = 1/(1+L)``, ``T = L/(1+L)``, all sampled (ZOH plant, Tustin PID). Since the quantisation
errors are bounded, ``|Δe[k]| ≤ B_e = ‖T‖₁ q_z + ‖G2 S‖₁ q_2/2 + ‖G1 S‖₁ q_1/2`` for every
sample (``‖·‖₁`` the ℓ1 norm of the impulse response): a hard bound on the change of the max
and RMS errors. For the power no useful hard bound exists (``‖C S‖₁`` holds the derivative gain),
so the estimate treats the errors as white and uniform except ``ε_1``, which follows the slowly
varying feedforward and passes at DC (``|C G1 S(1)| = 1``: the PID cancels the screw drive's
force error with the linear motor): ``σ_Δu2² = σ_n² ‖CS‖₂² + σ_2² ‖S‖₂² + q_1²/12`` and
``|ΔP2| ≤ (2 rms(u2) σ_Δu2 + σ_Δu2²) / Km2²`` (Cauchy-Schwarz), likewise for ``u1`` with
``σ_Δu1 = q_1/√12``.
"""
from __future__ import annotations

from typing import NamedTuple

import control as ct
import numpy as np

from hfd_control.core.plant import PlantParams

from .units import Cia402Config


class QuantisationBounds(NamedTuple):
    error_bound_m: float         # B_e [m]: hard bound on |Δe[k]|
    error_sigma_m: float         # [m] white-noise estimate of rms(Δe)
    du1_sigma_N: float           # [N] σ of the applied screw-drive force change
    du2_sigma_N: float           # [N] σ of the applied linear-motor force change

    def power_tolerance_W(self, rms_u_N, km) -> tuple:
        """``(ΔP1, ΔP2)`` [W] tolerances for runs whose applied forces have ``rms_u_N``."""
        return tuple((2 * r * s + s * s) / k ** 2 for r, s, k in
                     zip(rms_u_N, (self.du1_sigma_N, self.du2_sigma_N), km))


def _norms(sys, dt: float, n: int):
    _, y = ct.impulse_response(sys, T=np.arange(n) * dt)
    h = np.ravel(y) * dt            # python-control scales a discrete impulse by 1/dt
    return float(np.sum(np.abs(h))), float(np.sqrt(np.sum(h * h)))


def quantisation_bounds(gains, rate_hz: float, config: Cia402Config,
                        plant: PlantParams = PlantParams(), horizon_s: float = 20.0
                        ) -> QuantisationBounds:
    """:class:`QuantisationBounds` of the PID ``gains`` at ``rate_hz`` with ``config``'s units."""
    dt = 1.0 / rate_hz
    n = int(horizon_s * rate_hz)
    A, B, C, _ = plant.state_space()
    g = ct.c2d(ct.ss(A, B[:, :2], C[1:2, :], np.zeros((1, 2))), dt, 'zoh')
    g1, g2 = g[0, 0], g[0, 1]
    kp, ki, kd, tf = gains
    c = ct.ss(ct.c2d(ct.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]), dt, 'tustin'))
    loop = ct.series(c, g2)
    s = ct.feedback(ct.ss([], [], [], [[1.0]], dt), loop)
    t = ct.feedback(loop, 1)
    g2s = ct.feedback(g2, c)
    g1s = ct.series(g1, s)
    cs = ct.feedback(c, g2)
    qz = config.linear_motor.metres_per_count
    q1, q2 = config.screw_drive.force_per_count, config.linear_motor.force_per_count
    (t1, t2), (a1, a2), (b1, b2) = (_norms(x, dt, n) for x in (t, g2s, g1s))
    (cs1, cs2), (s1, s2) = (_norms(x, dt, n) for x in (cs, s))
    sig_n, sig_1, sig_2 = qz / np.sqrt(12), q1 / np.sqrt(12), q2 / np.sqrt(12)
    bound = t1 * qz + a1 * q2 / 2 + b1 * q1 / 2
    e_sigma = float(np.sqrt((t2 * sig_n) ** 2 + (a2 * sig_2) ** 2 + (b2 * sig_1) ** 2))
    du2 = float(np.sqrt((cs2 * sig_n) ** 2 + (s2 * sig_2) ** 2 + sig_1 ** 2))
    return QuantisationBounds(float(bound), e_sigma, float(sig_1), du2)


if __name__ == '__main__':
    from .pid_design import PRESETS
    from .units import load_config
    cfg = load_config()
    for rate in (1000.0, 2000.0):
        b = quantisation_bounds(PRESETS[rate], rate, cfg)
        print(f'{rate:g} Hz: |d e| <= {b.error_bound_m * 1e6:.3f} um (white estimate '
              f'{b.error_sigma_m * 1e6:.3f} um rms), sigma du1 {b.du1_sigma_N:.2f} N, '
              f'sigma du2 {b.du2_sigma_N:.2f} N')
