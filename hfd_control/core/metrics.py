"""Run metrics: tracking error, Joule-heat power per motor, and the energy floor
(docs/design_basis.md §3).

* ``max_err_um``, ``rms_err_um`` — of ``e = y_d − z2`` over the run [µm].
* ``P1_W``, ``P2_W``, ``P_total_W`` — ``dt Σ (u_i/K_mi)² / duration`` [W] (eq. 3.31).
* ``P_opt_W`` — the non-causal optimum for the same table motion: each frequency of the applied
  ``u`` is projected onto the optimal control subspace,
  ``u_opt = (I − n (nᴴRn)⁻¹ nᴴR) u``, ``n = [−N2(z); N1(z)]`` the exact null space of the sampled
  plant, over a horizon zero-padded to at least twice the run (the projection is circular).
* ``P_opt_max_raw_force_N`` — ``[max |u1|, max |u2|]`` of those floor forces: where it exceeds
  the raw limits, the floor is not reachable on the machine.
* ``max_lowpass_force_N`` — the largest ``|u1|`` or ``|u2|`` after the 16 Hz Butterworth low-pass,
  the quantity the constraint handler bounds.
* ``max_raw_force_N`` — ``[max |u1|, max |u2|]`` of the applied forces, the quantity the raw
  limits bound (the Roh'lix nut carries 444 N, thesis §2.3.1).
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np

from .filters import lowpass_apply
from .machine import scenario_machine_plant
from .plant import MotorParams, TwoMassPlant


def floor_forces(u: np.ndarray, plant: TwoMassPlant, motors: MotorParams) -> np.ndarray:
    """The forces [N] (L×2, L ≥ 2n + 1 with the zero padding) of the energy floor: ``u`` (N×2)
    projected frequency by frequency onto the optimal control subspace (same table motion)."""
    n = len(u)
    L = 1 << int(np.ceil(np.log2(2 * n + 1)))
    U = np.fft.fft(u, n=L, axis=0)
    n1, n2, _ = plant.discrete_numerators()
    z = np.exp(2j * np.pi * np.arange(L) / L)
    nv = np.stack([-np.polyval(n2, z), np.polyval(n1, z)], axis=1)
    r = np.diag(motors.R)
    num = np.sum(np.conj(nv) * r * U, axis=1)
    den = np.sum(np.abs(nv) ** 2 * r, axis=1)
    return np.real(np.fft.ifft(U - nv * (num / den)[:, None], axis=0))


def energy_floor(u: np.ndarray, plant: TwoMassPlant, motors: MotorParams) -> float:
    """Lowest Joule heat [J] of any force pair that moves the table as ``u`` [N] (N×2) does."""
    u_opt = floor_forces(u, plant, motors)
    return float(plant.dt * np.sum(u_opt ** 2 * np.diag(motors.R)))


def compute_metrics(scenario, t: np.ndarray, y_d: np.ndarray, z2: np.ndarray, u: np.ndarray,
                    proxy: Optional[np.ndarray] = None,
                    plant: Optional[TwoMassPlant] = None) -> Dict[str, float]:
    """Metrics of one run from its sampled signals (SI units; ``u`` is N×2 [N])."""
    dt = scenario.dt
    duration = len(t) * dt
    e = np.asarray(y_d) - np.asarray(z2)
    u = np.asarray(u, dtype=float)
    m = scenario.motors
    e1 = dt * float(np.sum((u[:, 0] / m.Km1) ** 2))
    e2 = dt * float(np.sum((u[:, 1] / m.Km2) ** 2))
    if plant is None:                  # the machine the run was made on (core.machine)
        plant = scenario_machine_plant(scenario)
    u_opt = floor_forces(u, plant, m)
    lp = lowpass_apply(u, scenario.saturation.lowpass_hz, dt)
    out = {
        'duration_s': duration,
        'max_err_um': float(np.max(np.abs(e))) * 1e6,
        'rms_err_um': float(np.sqrt(np.mean(e ** 2))) * 1e6,
        'P1_W': e1 / duration,
        'P2_W': e2 / duration,
        'P_total_W': (e1 + e2) / duration,
        'P_opt_W': float(plant.dt * np.sum(u_opt ** 2 * np.diag(m.R))) / duration,
        'P_opt_max_raw_force_N': [float(x) for x in np.max(np.abs(u_opt), axis=0)],
        'max_lowpass_force_N': float(np.max(np.abs(lp))),
        'max_raw_force_N': [float(np.max(np.abs(u[:, 0]))), float(np.max(np.abs(u[:, 1])))],
    }
    if proxy is not None:
        out['proxy_energy_J'] = dt * float(np.sum(np.asarray(proxy) ** 2))
    return out
