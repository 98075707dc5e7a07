"""Nominal controller for an LTI plant: discrete LQG with integral action (thesis §4.4 uses
the LQG of Zaccarian [68] without printing it; this one is designed here).

Plant ``x[k+1] = A x + B u``, ``y = C x + D u`` (ZOH of the continuous model at ``dt``).
The LQR acts on ``[x; x_i]``, ``x_i[k+1] = x_i + dt y`` (integral of the output, so a constant
disturbance leaves no offset), with ``J = Σ q_y |y|² + q_i |x_i|² + u_cᵀ R_c u_c`` over the
inputs the nominal controller uses (``inputs``); a Kalman predictor estimates ``x`` from ``y``
with process noise entering through the disturbance input and on every state. The controller
feeds its own command ``u0`` to the predictor (the allocator's null-space moves do not reach
``y``), and is strictly proper: ``u0[k] = −K_x x̂[k] − K_i x_i[k]``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from ..errors import ConfigError


@dataclass(frozen=True)
class LqgDesign:
    """LQG weights (our choice; see the scenario files)."""

    inputs: tuple = (0, 1)          # indices of the inputs the nominal controller drives
    q_y: float = 1.0                # weight on |y|²
    q_i: float = 1.0                # weight on |∫y|² [1/s²]
    r: tuple = (1.0, 1.0)           # weights on the driven inputs
    process_noise: float = 1.0      # variance of the disturbance-channel noise
    state_noise: float = 1e-3       # variance on every state
    measurement_noise: float = 1e-2  # variance of the output noise

    def __post_init__(self):
        if len(self.r) != len(self.inputs):
            raise ConfigError(f'nominal.r must have one weight per nominal input '
                              f'({len(self.inputs)}), got {list(self.r)}')
        for name in ('q_y', 'q_i', 'process_noise', 'state_noise', 'measurement_noise'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f'nominal.{name} must be a finite number > 0, got {value!r}')
        if any(not (np.isfinite(x) and x > 0) for x in self.r):
            raise ConfigError(f'nominal.r must be finite numbers > 0, got {list(self.r)}')


def lqg_controller(Ad, Bd, Cd, Dd, bdist, dt: float, cfg: LqgDesign):
    """Discrete controller ``(Ac, Bc, Cc, Dc)``: input ``y`` (n_y), output ``u0`` (n_u,
    zero on the inputs it does not drive), states ``[x̂; x_i]``."""
    nx, nu = Bd.shape
    ny = Cd.shape[0]
    idx = list(cfg.inputs)
    if any(i < 0 or i >= nu for i in idx) or len(set(idx)) != len(idx):
        raise ConfigError(f'nominal.inputs must be distinct input numbers in 1..{nu}, got '
                          f'{[i + 1 for i in idx]}')
    Bc_u = Bd[:, idx]
    Dc_u = Dd[:, idx]
    # augmented plant [x; x_i]
    Aa = np.block([[Ad, np.zeros((nx, ny))], [dt * Cd, np.eye(ny)]])
    Ba = np.vstack([Bc_u, dt * Dc_u])
    Ca = np.hstack([Cd, np.zeros((ny, ny))])
    Q = cfg.q_y * Ca.T @ Ca
    Q[nx:, nx:] += cfg.q_i * np.eye(ny)
    Rl = np.diag(cfg.r)
    P = solve_discrete_are(Aa, Ba, Q, Rl)
    K = np.linalg.solve(Rl + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
    Kx, Ki = K[:, :nx], K[:, nx:]
    W = cfg.process_noise * np.outer(bdist, bdist) + cfg.state_noise * np.eye(nx)
    V = cfg.measurement_noise * np.eye(ny)
    S = solve_discrete_are(Ad.T, Cd.T, W, V)
    L = Ad @ S @ Cd.T @ np.linalg.inv(Cd @ S @ Cd.T + V)     # predictor gain
    # u0_c = −Kx x̂ − Ki x_i ; x̂+ = Ad x̂ + Bc_u u0_c + L (y − Cd x̂ − Dc_u u0_c)
    E = np.zeros((nu, len(idx)))
    E[idx, range(len(idx))] = 1.0
    Cc = -E @ K
    A_hat = Ad - L @ Cd
    B_u = Bc_u - L @ Dc_u
    Ac = np.block([[A_hat - B_u @ Kx, -B_u @ Ki], [np.zeros((ny, nx)), np.eye(ny)]])
    Bc = np.vstack([L, dt * np.eye(ny)])
    # x_i integrates the measured y (it holds D u only through y)
    return Ac, Bc, Cc, np.zeros((nu, ny))
