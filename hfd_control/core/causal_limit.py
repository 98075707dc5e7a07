"""The causal limit ``P_causal``: the least Joule heat any causal allocator can reach
(docs/design_basis.md §6).

Computed **after** a run from its logged ``u0`` [N] (n×2) and table disturbance ``d`` [N] (n).
Through the exact null space ``u = u0 + N(z) v``
(:func:`~hfd_control.core.nullspace.dynamic_null_space`) the table moves as with ``u = u0``
whatever ``v`` is, so ``u0`` does not depend on the allocation and the limit is a function of
the logged ``u0`` and ``d`` only.

**Definition.** ``P_causal`` is the least heat ``dt Σ_{k<n} uᵀRu / T`` (eq. 3.31,
``R = diag(Km1⁻², Km2⁻²)``) of ``u = u0 + N(z) v`` over the policies whose ``v[k+1]`` is chosen
at sample ``k`` knowing

* the plant state up to ``k``, hence the disturbance up to ``k − 1`` (the loop's own delay: the
  allocator sends ``v[k+1]`` once ``u[k]`` and ``z[k]`` are in, and ``d[k−1]`` is what
  ``z[k]`` reveals — the convention of :class:`~hfd_control.core.optimal.OptimalAllocator`);
* the whole planned reference (previewed), hence ``u0``'s response to it;
* the deterministic part of the disturbance ``d_det`` (DC and harmonics, with their on/off
  window from the scenario's ``DisturbanceConfig``), previewed like the reference;

but not the future noise ``d_noise = d − d_det``. That is predicted by its own known model, the
ZOH first-order ``H_d``: ``η[k+1] = p η[k] + (1 − p) n[k]``, ``p = exp(−ω_d dt)``,
``d_noise = w η`` with ``w`` the cut's window, so ``E[d_noise[i] | d up to j] =
w[i] p^{i−j} d_noise[j]`` (zero before the cut: the onset value is not predictable).

**Realisation** (the LQ-preview machinery of :mod:`~hfd_control.core.optimal`, reused). With
``K, A_c, g`` of :func:`~hfd_control.core.optimal.null_space_lq` the optimum for a known future
is ``v[m] = −K x_n[m] − gᵀ b[m+1]``, ``b[m] = C_nᵀR u0[m] + A_cᵀ b[m+1]`` (``u0 = 0`` after the
run). The disturbance enters only through ``u0``'s response to it (the nominal loop
:class:`~hfd_control.core.nominal_loop.NominalLoop`, ``ξ⁺ = Aξ + B_r r + B_d d``), so with
``S = C_nᵀRC + A_cᵀ S A`` (Stein) and ``W_d = A_cᵀ S B_d`` the part of ``b[m+1]`` due to
``d[i]`` is ``S A^{m−i} B_d d[i]`` for ``i ≤ m`` and ``c_d[m+1]``,
``c_d[q] = A_cᵀ c_d[q+1] + W_d d[q]``, for ``i > m``. By certainty equivalence (LQ, Gaussian
noise, information not affected by ``v``) the causal optimum uses
``b̂[m+1] = b[m+1] − Δ[m]``, where ``Δ[m]`` is the future-noise part of ``b[m+1]`` minus its
prediction from ``d_noise[j]``, ``j = m − L`` (``L = info_lag = 2`` for the loop's delay:
``v[m]`` is chosen at sample ``m − 1`` knowing ``d`` up to ``m − 2``)::

    Δ[m] = Σ_{i=j+1..m} S A^{m−i} B_d (d_n[i] − w[i] p^{i−j} d_n[j])
           + c_dn[m+1] − p^{m+1−j} d_n[j] ψ[m+1],       ψ[q] = W_d w[q] + p A_cᵀ ψ[q+1]

(``c_dn`` the ``c_d`` of ``d_noise``). Of the loop only ``A``, ``B_d`` and ``C`` enter (``u0``'s
response to ``d``; the reference part is in the logged ``u0``), and it must be **the run's own
loop**: with another controller's, ``b̂`` keeps part of the true future noise (or removes
more than it) and is not a causal policy's. :func:`run_nominal_loop` finds it (below).
``Δ = 0`` is the oracle (the true future of ``d``), which
reaches the non-causal floor :func:`~hfd_control.core.metrics.energy_floor` (test: within 1 %).
Everything is a handful of backward/forward first-order recursions (``scipy.signal.lfilter`` on
the modes of ``A_c``): ~0.35 s for 56,200 samples here, floor and set-up included
(``test/bench/bench_causal_limit.py``).

**The run's loop** (:func:`run_nominal_loop`): a controller with a state-space form
(``state_space()`` / ``nominal_loop(plant_model)``: the Table 3.1 PID, every Ch. 2 design) is
the run's if replaying it alone on the logged state and reference (the state it fed back: the
measured one, less the null-space motion where it tracks the allocation) gives the logged
``u0`` to ``REPLAY_RTOL`` of its peak; then its loop is used (for the Table 3.1 PID
:meth:`.NominalLoop.build`, as before, bit for bit). A controller the package has no model of
(``examples/foreign_controller.SplitLoop``, a drive's own loop) or one whose model does not
replay the log is **identified from the log**: the ARX map of :mod:`.controller_id` (``u0``
from its own lags and the lags of the state error and the reference) fitted by least squares
over the whole run, the lowest order in ``ARX_ORDERS`` whose closed loop is stable and whose
replay meets the same tolerance. ``u0`` is computed, not measured, so an LTI controller of
that order is found exactly (no noise on the regression's output); a controller that no order
replays (non-linear, time-varying, of higher order) has no limit: ``P_causal`` is not
computable and the run says why.

Two approximations, both far below the figures reported: the model's response of ``u0`` to the
noise is taken over an infinite horizon while the logged ``u0`` stops at the end of the run
(matters only for noise in the last few ms of a run; the cut ends before the move does), and
the ``ε v²`` penalty of the LQ design (``OptimalDesign.epsilon``).
"""
from __future__ import annotations

import dataclasses
from typing import Dict, NamedTuple, Optional

import numpy as np
from scipy import signal

from .controller_id import REF_STATE, ArxLayout, arx_state_space, fit_arx, stable
from .disturbance import disturbance_sequence
from .errors import ConfigError
from .excitation import excitation_sequence
from .factory import build_controller, planned_reference
from .machine import scenario_machine_plant
from .metrics import energy_floor
from .nominal_ch2 import build_nominal
from .nullspace import dynamic_null_space
from .nominal_loop import NominalLoop
from .optimal import OptimalDesign, backward_preview, null_space_lq, stein
from .plant import TwoMassPlant


#: the LQ penalty of the limit (relative to r1 + r2): negligible, and not the allocator's design
#: (with the true future it reproduces the floor to 1e-6)
LIMIT_EPSILON = 1e-6


def _forward(Ac: np.ndarray, b: np.ndarray, f: np.ndarray) -> np.ndarray:
    """States ``x[m]`` (n×n_x) of ``x[m+1] = A_c x[m] + b f[m]``, ``x[0] = 0``, on the modes."""
    lam, V = np.linalg.eig(Ac)
    bm = np.linalg.solve(V, b.astype(complex))
    y = np.empty((len(lam), len(f)), dtype=complex)
    for i, li in enumerate(lam):
        y[i] = signal.lfilter([0.0, bm[i]], [1.0, -li], f.astype(complex))
    return np.real(V @ y).T


def _check(name: str, a, shape) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape != shape:
        raise ConfigError(f'causal_limit: {name} must have shape {shape}, got {a.shape}')
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).any(axis=1))[0])
        raise ConfigError(f'causal_limit: {name} must be finite, got {a[bad].tolist()!r} '
                          f'at sample {bad}')
    return a


def causal_limit(scenario, u0, d, plant: Optional[TwoMassPlant] = None,
                 design: Optional[OptimalDesign] = None, info_lag: int = 2,
                 oracle: bool = False, loop: Optional[NominalLoop] = None) -> Dict[str, float]:
    """Causal limit of a run (see the module docstring) from its logged signals.

    ``u0`` [N] (n×2) and ``d`` [N] (n) as logged (``SampleLog.u0``, ``SampleLog.d``) for
    ``scenario`` (its rate, motors, controller gains and ``disturbance``); ``plant`` the run's
    :class:`TwoMassPlant` (built from ``scenario`` if omitted); ``design`` gives ``epsilon``;
    ``info_lag`` the samples between the last known ``d`` and the ``v`` it informs (2: the loop's
    own delay; 1 is one sample better informed than any loop can be); ``oracle`` uses the true
    future of ``d`` (non-causal: reproduces the floor); ``loop`` the run's nominal loop on
    ``plant``'s model (:func:`run_nominal_loop`; default: the scenario's own controller,
    :func:`~.nominal_ch2.build_nominal`, which is the run's unless a block was swapped).

    Returns ``P_causal_W`` (or the oracle's heat with ``oracle=True``), ``P_floor_W`` (the
    non-causal floor of ``u0``), ``P_noise_share_W`` = ``P_causal_W − P_floor_W`` (the price of
    not knowing the noise), ``P1_causal_W``, ``P2_causal_W`` (per motor), ``noise_pole``
    (``p``), ``info_lag``.
    """
    sc = scenario
    dt = sc.dt
    d = np.asarray(d, dtype=float)
    if d.ndim != 1:
        raise ConfigError(f'causal_limit: d must be one value per sample (n,), got {d.shape}')
    n = len(d)
    if n < 2:
        raise ConfigError(f'causal_limit: the run needs at least 2 samples, got {n}')
    d = _check('d', d, (n,))
    u0 = _check('u0', u0, (n, 2))
    if not (isinstance(info_lag, (int, np.integer)) and 0 <= info_lag <= 1000):
        raise ConfigError(f'causal_limit: info_lag must be an integer in 0..1000 samples, '
                          f'got {info_lag!r}')
    design = design or OptimalDesign(epsilon=LIMIT_EPSILON)
    if plant is None:                  # the machine the run was made on (core.machine)
        plant = scenario_machine_plant(sc)
    R = sc.motors.R
    null = dynamic_null_space(plant)
    K, Ac, g = null_space_lq(null, R, design.epsilon)
    CtR = null.C.T @ R                                          # (n_n, 2)
    Bn = null.B[:, 0]
    cfg = sc.disturbance
    p = float(np.exp(-2 * np.pi * cfg.noise_cutoff * dt))
    if oracle:
        # b[m] for m = 0..n (u0 = 0 after the run): b̂[m] = b[m+1]
        bhat = backward_preview(Ac, np.vstack([u0, np.zeros((1, 2))]), CtR)[1:n + 1]
    else:
        quiet = dataclasses.replace(cfg, noise_sigma=0.0)
        d_det = disturbance_sequence(quiet, dt, n, sc.seed)
        w = disturbance_sequence(dataclasses.replace(quiet, dc=1.0, harmonics=()), dt, n, 0)
        dn = d - d_det
        if loop is None:
            loop = build_nominal(sc).nominal_loop(plant.model)
        S = stein(Ac, loop.A, CtR @ loop.C)                     # (n_n, n_loop)
        Wd = (Ac.T @ S @ loop.B_d)[:, None]                     # (n_n, 1)
        # b − c_dn in one backward pass (inputs [u0, d_noise], weights [C_nᵀR, −W_d])
        b_c = backward_preview(Ac, np.vstack([np.column_stack([u0, dn]), np.zeros((1, 3))]),
                               np.hstack([CtR, -Wd]))[1:n + 1]
        psi = backward_preview(p * Ac, np.append(w, 0.0)[:, None], Wd)[1:n + 1]
        m = np.arange(n)
        j = m - info_lag
        pad = info_lag + 1                                      # index i of d lives at i + pad
        dn_p = np.concatenate([np.zeros(pad), dn, np.zeros(pad)])
        w_p = np.concatenate([np.zeros(pad), w, np.zeros(pad)])
        dn_j = dn_p[j + pad]                                    # the last known noise value
        bhat = b_c + (p ** (info_lag + 1) * dn_j)[:, None] * psi    # b̂[m] = b[m+1] − Δ[m]
        s_l = S @ loop.B_d                                      # S A^l B_d, l = 0
        for lag in range(info_lag):                             # i = m − lag, j < i ≤ m
            i = m - lag
            e = dn_p[i + pad] - w_p[i + pad] * p ** (info_lag - lag) * dn_j
            bhat -= e[:, None] * s_l
            s_l = S @ (np.linalg.matrix_power(loop.A, lag + 1) @ loop.B_d)
    # v[m] = −K x_n[m] − gᵀ b̂[m];  x_n[m+1] = A_c x_n[m] − B_n gᵀ b̂[m]
    x = _forward(Ac, Bn, -(bhat @ g))
    u = u0 + x @ null.C.T
    duration = n * dt
    e1 = dt * float(np.sum((u[:, 0] / sc.motors.Km1) ** 2))
    e2 = dt * float(np.sum((u[:, 1] / sc.motors.Km2) ** 2))
    floor = energy_floor(u0, plant, sc.motors) / duration
    total = (e1 + e2) / duration
    return {'P_causal_W': total, 'P_floor_W': floor, 'P_noise_share_W': total - floor,
            'P1_causal_W': e1 / duration, 'P2_causal_W': e2 / duration,
            'noise_pole': p, 'info_lag': int(info_lag)}


#: a controller model is the run's when its replay meets the logged ``u0`` to this fraction of
#: the peak |u0| (measured on the reference runs: 3e-11 for the Table 3.1 PID, 2e-11 to 4e-11
#: for the Ch. 2 designs, 9e-8 for SplitLoop's identified ARX; the Table 3.1 loop replaying a
#: Ch. 2 run is refused, test_causal_loop.py)
REPLAY_RTOL = 1e-6
#: the ARX orders tried, lowest first, for a controller identified from the log
ARX_ORDERS = (1, 2, 3, 4, 5, 6)


class RunLoop(NamedTuple):
    """The nominal loop of a run (:func:`run_nominal_loop`): ``loop`` (None: not computable),
    ``source`` ('model': the controller's own state-space form; 'identified': ARX fitted on
    the log), ``order`` (the ARX order; 0 for a model), ``replay_error_N`` (largest
    |replayed − logged u0| [N] of the controller alone) and ``note`` (why, when None)."""

    loop: Optional[NominalLoop]
    source: str
    order: int
    replay_error_N: float
    note: str = ''

    @property
    def label(self) -> str:
        """One line for the run's JSON (``P_causal_loop``)."""
        if self.loop is None:
            return f'not computable: {self.note}'
        if self.source == 'model':
            return 'model'
        return f'identified (ARX order {self.order}, replay error {self.replay_error_N:.2g} N)'


def _seen_state(sc, z: np.ndarray, du: np.ndarray) -> np.ndarray:
    """``z`` less the plant model's response to ``du = u − u0`` (the motion the allocation,
    and any clamp, added): the state a controller that tracks the allocation feeds back
    (:class:`~.nominal_ch2.Ch2Controller` ``null_motion``; the agnostic allocator's ``z_n``)."""
    m = TwoMassPlant(sc.plant, sc.dt).model
    _, dz, _ = signal.dlsim((m.A, m.B[:, :2], m.C, np.zeros((4, 2)), sc.dt), du)
    return z - dz


def run_nominal_loop(sc, u0, u, z, plant: Optional[TwoMassPlant] = None,
                     controller=None) -> RunLoop:
    """The nominal loop that made a run (module docstring, "The run's loop") from its logged
    ``u0``, ``u`` [N] (n×2) and plant state ``z`` (n×4); ``controller`` the block that ran
    (default: the scenario's, :func:`~.factory.build_controller`; with an ``excitation:`` its
    known signal is taken out of ``u0`` before the replay); ``plant`` as in
    :func:`causal_limit`."""
    n = len(u0)
    u0 = _check('u0', u0, (n, 2))
    u = _check('u', u, (n, 2))
    z = _check('z', z, (n, 4))
    if plant is None:
        plant = scenario_machine_plant(sc)
    if controller is None:
        controller = build_controller(sc, check=False)
    reference = planned_reference(sc, extra=max(0, n - sc.n_steps))[:n]
    exc = getattr(sc, 'excitation', None)
    u0c = u0 if exc is None else u0 - excitation_sequence(exc, sc.dt, n)
    tol = REPLAY_RTOL * max(1.0, float(np.max(np.abs(u0c))))
    tracks = getattr(controller, 'null_motion', None) is not None
    tracked = _seen_state(sc, z, u - u0) if tracks else None
    err = float('inf')
    if hasattr(controller, 'state_space') and hasattr(controller, 'nominal_loop'):
        seen = tracked if tracked is not None else z
        err = float(np.max(np.abs(controller.state_space().replay(seen, reference) - u0c)))
        if err <= tol:
            return RunLoop(controller.nominal_loop(plant.model), 'model', 0, err)
    if tracked is None:
        tracked = _seen_state(sc, z, u - u0)
    best = err
    # the state it fed back: less the allocation's motion (a controller that tracks it), or
    # as measured (one that does not; the same unless a clamp or the allocation moved z)
    seen_states = [tracked] if np.array_equal(tracked, z) else [tracked, z]
    for order in ARX_ORDERS:
        layout = ArxLayout(order)
        if n < 4 * layout.n_regressors + order:
            break
        for seen in seen_states:
            rows = np.column_stack([u0c, seen - reference @ REF_STATE.T, reference])
            css = arx_state_space(fit_arx(rows, layout).theta, layout)
            loop = NominalLoop.close(plant.model, css)
            if not stable(loop):
                continue
            with np.errstate(over='ignore', invalid='ignore'):   # an unstable fit: inf/nan
                e = float(np.max(np.abs(css.replay(seen, reference) - u0c)))
            e = e if np.isfinite(e) else float('inf')
            if e <= tol:
                return RunLoop(loop, 'identified', order, e)
            best = min(best, e)
    return RunLoop(None, 'none', 0, best,
                   f'no linear controller of order <= {ARX_ORDERS[-1]} replays the logged u0 '
                   f'(best replay error {best:.3g} N, allowed {tol:.3g} N)')
