"""Identification of the two-mass model from a closed-loop record (thesis §2.3.2, Fig. 2.3).

**FRF estimate: the joint input-output (indirect) method, with the known excitation as the
instrument.** In closed loop the plant input ``u`` is correlated with the noise (the cut force
``d`` moves the table, the PID answers on ``u2``), so ``S_zu S_uu⁻¹`` is biased towards the
inverse of the controller. The excitation ``r`` (:mod:`.excitation`, regenerated from the run
description) is independent of ``d``, so with Welch cross-spectra

.. math:: \\hat G(\\omega) = S_{zr}(\\omega)\\, S_{ur}(\\omega)^{-1}

(``z = [z1, z2]``, ``u = [u1, u2]`` the applied forces, ``r`` the two excitations; a 2×2
solve per frequency) converges to the plant whatever the controller and the noise are
(docs/design_basis.md §7; Ljung, *System Identification*, §13.5). ``r`` must excite both
motors independently (two independent PRBS), else ``S_ur`` is singular. Below ~5 Hz the PID
cancels the excitation's total force and the estimate falls apart (:data:`FIT_BAND_HZ`).

**Parameters.** Above 1 Hz the viscous terms are < 0.1 % of the dynamic stiffness
(``b1/(m1 ω)`` = 1.2e-2 at 1 Hz), so no FRF can give ``b1, b2`` to 25 %; they carry force at the
move's speed instead. :func:`force_balance` solves the two rows of eq. (2.9) in the time domain:
the rotary row holds no cut force and gives ``m1, b1, c, k`` (and the Coulomb friction) by least
squares; the table row holds the unknown cut and gives ``b2`` by instrumental variables with the
planned move. The FRF fit (:func:`fit_two_mass`, nonlinear least squares on ``ln Ĝ`` against
the exact ZOH-sampled model over 5-100 Hz) gives ``m2``: its mass line is what the FRF sees
best, the table balance's IV estimate of it is 8 % off here.

**Fit quality.** Per FRF the RMS of ``|ln(Ĝ / G_fit)|`` in the fit band and above it (100 Hz
to ``check_hz``): a residual above 100 Hz larger than :data:`UNMODELLED_RESIDUAL` says the
machine has dynamics the two-mass model leaves out (a further resonance, a current loop).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple, cast

import numpy as np
from scipy import optimize, signal

from .errors import ConfigError
from .lti import DiscreteStateSpace
from .plant import PlantParams

#: RMS of |ln(Ĝ/G_fit)| above the fit band beyond which the fit reports unmodelled dynamics
#: (0.2 ≈ 1.7 dB or 11°; a two-mass machine with the cut noise measures < 0.05 here)
UNMODELLED_RESIDUAL = 0.2
#: FRF names in the order of ``G[:, i, j]``: z_i / u_j
FRF_NAMES = ('G11', 'G12', 'G21', 'G22')
#: the parameters fitted, in the order of the vector the optimiser moves (log scale)
PARAMS = ('m1', 'm2', 'b1', 'b2', 'c', 'k')
#: [Hz] the FRF fit band: to 100 Hz, where the two-mass model is meant to hold (thesis Fig.
#: 2.3); from 5 Hz, since below it the nominal loop's PID cancels the excitation's total force
#: (S_ur near singular: the closed-loop FRF estimate falls apart, measured here below ~4 Hz)
FIT_BAND_HZ = (5.0, 100.0)
#: what the FRF fit of :func:`identify_log` moves (the rest: the force balances)
FRF_FREE = ('m2',)


class IdentificationError(ConfigError):
    """The record cannot be identified from (too short, no excitation, singular)."""


@dataclass(frozen=True)
class FrfEstimate:
    f: np.ndarray          # [Hz] (nf,)
    G: np.ndarray          # [m/N] (nf, 2, 2) complex: z_i / u_j
    segments: int          # Welch segments averaged
    dt: float              # [s]


@dataclass(frozen=True)
class Identification:
    plant: PlantParams
    frf: FrfEstimate
    band_hz: Tuple[float, float]
    check_hz: float
    fit: Dict[str, object]

    def fitted_response(self, f: Optional[np.ndarray] = None) -> np.ndarray:
        return zoh_response(self.plant, self.frf.f if f is None else f, self.frf.dt)


def estimate_frf(u: np.ndarray, z: np.ndarray, r: np.ndarray, dt: float,
                 nperseg: int = 1 << 14) -> FrfEstimate:
    """``Ĝ = S_zr S_ur⁻¹`` (module docstring) from ``u`` (n×2) [N], ``z`` (n×2) [m] and
    ``r`` (n×2) [N] sampled at ``dt`` [s]; Welch with Hann windows of ``nperseg`` samples,
    half overlap, linear detrend."""
    u, z, r = (np.asarray(a, dtype=float) for a in (u, z, r))
    n = len(u)
    if not (u.shape == z.shape == r.shape == (n, 2)):
        raise IdentificationError(f'identification needs u, z, r of shape (n, 2), got '
                                  f'{u.shape}, {z.shape}, {r.shape}')
    if n < 4 * nperseg:
        raise IdentificationError(
            f'the excited record is too short: {n} samples ({n * dt:.2f} s), need at least '
            f'{4 * nperseg} ({4 * nperseg * dt:.2f} s: four Welch segments of {nperseg})')
    if not np.all(np.std(r, axis=0) > 0):
        raise IdentificationError('the record has no excitation on '
                                  + ' and '.join(f'u{i + 1}' for i in range(2)
                                                 if not np.std(r[:, i]) > 0)
                                  + ' (scenario key excitation.amplitude_N)')
    kw = dict(fs=1.0 / dt, nperseg=nperseg, noverlap=nperseg // 2, detrend='linear')
    f = np.fft.rfftfreq(nperseg, dt)            # the frequencies csd returns [Hz]
    Szr = np.empty((nperseg // 2 + 1, 2, 2), complex)
    Sur = np.empty_like(Szr)
    for j in range(2):
        for i in range(2):
            Szr[:, i, j] = signal.csd(r[:, j], z[:, i], **kw)[1]     # E[Z conj(R)]
            Sur[:, i, j] = signal.csd(r[:, j], u[:, i], **kw)[1]
    keep = f > 0
    G = np.linalg.solve(np.swapaxes(Sur[keep], 1, 2), np.swapaxes(Szr[keep], 1, 2))
    segments = 1 + (n - nperseg) // (nperseg - nperseg // 2)
    return FrfEstimate(f=f[keep], G=np.swapaxes(G, 1, 2), segments=segments, dt=dt)


def zoh_response(p: PlantParams, f: np.ndarray, dt: float) -> np.ndarray:
    """The ZOH-sampled two-mass ``z/u`` at ``f`` [Hz]: (nf, 2, 2) complex."""
    A, B = p.state_space()[:2]
    d = DiscreteStateSpace.from_continuous(A, B[:, :2], np.eye(4)[:2], np.zeros((2, 2)), dt)
    z = np.exp(2j * np.pi * np.asarray(f) * dt)
    w, V = np.linalg.eig(d.A)
    CV = d.C @ V
    ViB = np.linalg.solve(V, d.B)
    return np.einsum('ik,fk,kj->fij', CV, 1.0 / (z[:, None] - w[None, :]), ViB)


def _linear_start(f: np.ndarray, G: np.ndarray, dt: float) -> np.ndarray:
    """Linear least squares on ``Ĥ = Ĝ⁻¹`` (module docstring), half-sample delay removed."""
    w = 2 * np.pi * f
    H = np.linalg.inv(G * np.exp(1j * w * dt / 2)[:, None, None])
    rows, rhs = [], []
    zero = np.zeros_like(w)
    one = np.ones_like(w)
    # H11 + H12 = -m1 w² + j w b1 ;  H22 + H21 = -m2 w² + j w b2 ;  -H12 = k + j w c
    for value, coef in ((H[:, 0, 0] + H[:, 0, 1], (-w ** 2, zero, 1j * w, zero, zero, zero)),
                        (H[:, 1, 1] + H[:, 1, 0], (zero, -w ** 2, zero, 1j * w, zero, zero)),
                        (-H[:, 0, 1], (zero, zero, zero, zero, 1j * w, one)),
                        (-H[:, 1, 0], (zero, zero, zero, zero, 1j * w, one))):
        scale = 1.0 / np.maximum(np.abs(value), 1e-300)
        a = np.column_stack(coef) * scale[:, None]
        rows += [a.real, a.imag]
        rhs += [(value * scale).real, (value * scale).imag]
    X = np.vstack(rows)
    norm = np.max(np.abs(X), axis=0)
    theta = np.linalg.lstsq(X / norm, np.concatenate(rhs), rcond=None)[0] / norm
    return theta


def _residual(G: np.ndarray, Gm: np.ndarray) -> np.ndarray:
    """Complex log ratio ln(Ĝ/G_model) of every FRF, (nf, 4)."""
    return np.log(G.reshape(-1, 4) / Gm.reshape(-1, 4))


def fit_two_mass(frf: FrfEstimate, band_hz: Tuple[float, float] = FIT_BAND_HZ,
                 check_hz: float = 1000.0, start: Optional[PlantParams] = None,
                 free: Tuple[str, ...] = PARAMS) -> Identification:
    """Fit the parameters ``free`` (of :data:`PARAMS`; the others stay at ``start``) to
    ``frf`` over ``band_hz`` (module docstring); the residual is also reported from
    ``band_hz[1]`` to ``check_hz``. Without ``start`` the linear fit of ``Ĝ⁻¹`` starts it."""
    f, G, dt = frf.f, frf.G, frf.dt
    lo, hi = band_hz
    sel = (f >= lo) & (f <= hi)
    if np.count_nonzero(sel) < 8:
        raise IdentificationError(f'the FRF has {np.count_nonzero(sel)} frequencies in the fit '
                                  f'band {lo:g}-{hi:g} Hz, need >= 8 (a longer record or '
                                  'segment)')
    fb, Gb = f[sel], G[sel]
    if start is None:
        theta0 = _linear_start(fb, Gb, dt)
        bad = [n for n, x in zip(PARAMS, theta0) if not x > 0]
        if bad:
            raise IdentificationError(
                'the linear fit of the FRF gives ' + ', '.join(
                    f'{n} = {theta0[PARAMS.index(n)]:.4g}' for n in bad)
                + ' (<= 0): the FRF cannot start the fit; pass start= (e.g. the force '
                'balances, identify_log) instead of defaulting to a model')
    else:
        theta0 = np.array([getattr(start, n) for n in PARAMS])
    idx = [PARAMS.index(n) for n in free]

    def params(x):
        th = theta0.copy()
        th[idx] = np.exp(x)
        return PlantParams(**dict(zip(PARAMS, th)))

    def res(x):
        e = _residual(Gb, zoh_response(params(x), fb, dt))
        return np.concatenate([e.real.ravel(), e.imag.ravel()])

    sol = optimize.least_squares(res, np.log(theta0[idx]), method='lm', xtol=1e-12,
                                 ftol=1e-12)
    plant = params(sol.x)
    # standard errors of the moved parameters: s² (JᵀJ)⁻¹ of the log-parameters (relative
    # errors), treating the FRF points as independent (Welch's Hann overlap correlates
    # neighbours: an underestimate by up to ~sqrt(2))
    J = sol.jac
    dof = max(1, len(sol.fun) - len(idx))
    s2 = float(sol.fun @ sol.fun) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    se = {n: float(np.sqrt(cov[i, i]) * getattr(plant, n)) for i, n in enumerate(free)}
    fit: Dict[str, object] = {'band_hz': [lo, hi], 'check_hz': check_hz,
                              'segments': frf.segments, 'frf_fitted': list(free),
                              'frf_standard_error': se,
                              'resolution_hz': float(f[1] - f[0]) if len(f) > 1 else None}
    fit.update(fit_quality(frf, plant, band_hz, check_hz))
    fit['mode_hz'] = plant.mode_hz()
    return Identification(plant=plant, frf=frf, band_hz=(lo, hi), check_hz=check_hz, fit=fit)


def fit_quality(frf: FrfEstimate, plant: PlantParams, band_hz: Tuple[float, float],
                check_hz: float) -> Dict[str, object]:
    """Per FRF the RMS of ``|ln(Ĝ/G_fit)|`` in the band and above it (to ``check_hz``), and
    whether the residual above the band says the machine has unmodelled dynamics."""
    f, G, dt = frf.f, frf.G, frf.dt
    lo, hi = band_hz
    sel = (f >= lo) & (f <= hi)
    above = (f > hi) & (f <= check_hz)
    e_band = _residual(G[sel], zoh_response(plant, f[sel], dt))
    e_above = _residual(G[above], zoh_response(plant, f[above], dt)) if above.any() else None
    per: Dict[str, object] = {}
    worst = 0.0
    for i, name in enumerate(FRF_NAMES):
        rms_above = None if e_above is None else \
            float(np.sqrt(np.mean(np.abs(e_above[:, i]) ** 2)))
        if i in (0, 3):             # the direct FRFs: the cross ones are tiny above the band
            worst = max(worst, rms_above or 0.0)
        per[name] = {'rms_log_error_band': float(np.sqrt(np.mean(np.abs(e_band[:, i]) ** 2))),
                     'rms_log_error_above': rms_above}
    return {'frf': per,
            'max_rms_log_error_above': worst if e_above is not None else None,
            'unmodelled_dynamics_above_band': bool(worst > UNMODELLED_RESIDUAL)}


def _lowpass(x: np.ndarray, cutoff_hz: float, dt: float) -> np.ndarray:
    sos = signal.butter(4, cutoff_hz, fs=1.0 / dt, output='sos')
    return signal.sosfiltfilt(sos, x, axis=0)


#: [s] block length of the force balances' standard errors (:func:`_sandwich_se`): 10x the
#: correlation time of the cut's noise (5.3 ms at 30 Hz, eq. 3.35) and of the 100 Hz low-pass
SE_BLOCK_S = 0.05


def force_balance(z: np.ndarray, u: np.ndarray, reference: np.ndarray, dt: float,
                  cutoff_hz: float = 100.0, block_s: float = SE_BLOCK_S) -> Dict[str, Any]:
    """Time-domain estimates from the two force balances of eq. (2.9), sample interval by
    sample interval (trapezoid positions and velocities, velocity differences for the
    accelerations). Each regressor is formed from the raw samples and then low-passed (4th-order
    Butterworth, zero phase) to ``cutoff_hz``, the target too: the balance is linear in the
    parameters, so filtering it is exact, and dynamics above the model's band (a current loop,
    further modes) barely enter.

    * rotary side, free of the cut force: ``u1 = m1 z̈1 + b1 ż1 + c (ż1 − ż2) + k (z1 − z2)
      + F_c sign(ż1) + τ u̇1`` by least squares (``F_c``: Coulomb friction; ``τ``: a first-order
      current loop applies ``u1 − τ u̇1``; both reported, ``current_loop_hz = 1/(2π τ)`` when
      ``τ`` exceeds 3 standard errors);
    * table side, ``u2 + d = m2 z̈2 + b2 ż2 + c (ż2 − ż1) + k (z2 − z1)`` with ``c, k`` from the
      rotary side and the unknown cut ``d`` = constant + zero-mean rest: instrumental variables
      with the planned move (``a_d, v_d``, known before the run, independent of the cut's noise)
      and a constant as instruments. This is where ``b1, b2`` are seen at all: they are < 0.1 %
      of the dynamic stiffness above 1 Hz, but carry the force at the move's speed.

    ``z`` (n×4: z1, z2, ż1, ż2) [m, m/s], ``u`` (n×2) [N], ``reference`` (n×3: y_d, v_d, a_d).
    ``standard_error``: of every estimate (:func:`_sandwich_se`). ``b2``'s is set by the cut's
    noise against the move's ``∫v_d²``: σ_d √(2τ) / √(∫v_d² dt) ≈ 9.7 N · 0.10 √s / 0.14 m/√s
    ≈ 7 kg/s on identify_excitation.yaml whatever ``b2`` is (a variance, not a bias: without
    the cut's noise the estimate is exact to 0.02 %); it falls as 1/√(number of moves).
    """
    v1 = (z[1:, 2] + z[:-1, 2]) / 2
    v2 = (z[1:, 3] + z[:-1, 3]) / 2
    a1 = np.diff(z[:, 2]) / dt
    a2 = np.diff(z[:, 3]) / dt
    dx = (z[1:, 0] + z[:-1, 0] - z[1:, 1] - z[:-1, 1]) / 2
    lp = lambda x: _lowpass(x, cutoff_hz, dt)  # noqa: E731
    du1 = np.diff(u[:, 0], prepend=u[0, 0])[:-1] / dt      # backward difference of u1
    X = lp(np.column_stack([a1, v1, v1 - v2, dx, np.sign(v1), du1]))
    scale = np.std(X, axis=0)
    scale[scale == 0] = 1.0
    y1 = lp(u[:-1, 0])
    theta1 = np.linalg.lstsq(X / scale, y1, rcond=None)[0] / scale
    m1, b1, c, k, fc, tau = theta1
    se1 = _sandwich_se(X, X, y1 - X @ theta1, int(round(block_s / dt)))
    y = lp(u[:-1, 1] - c * (v2 - v1) + k * dx)
    one = np.ones_like(y)
    X2 = np.column_stack([lp(np.column_stack([a2, v2])), one])
    ref = lp(reference[:-1])
    Z2 = np.column_stack([ref[:, 2], ref[:, 1], one])
    theta2 = np.linalg.solve(Z2.T @ X2, Z2.T @ y)
    m2, b2, dc = theta2
    se2 = _sandwich_se(Z2, X2, y - X2 @ theta2, int(round(block_s / dt)))
    se = dict(zip(('m1', 'b1', 'c', 'k', 'coulomb_N', 'current_loop_tau_s'), se1))
    se.update(zip(('m2', 'b2', 'table_force_dc_N'), se2))
    return {'m1': float(m1), 'm2': float(m2), 'b1': float(b1), 'b2': float(b2), 'c': float(c),
            'k': float(k), 'coulomb_N': float(fc), 'table_force_dc_N': float(-dc),
            'current_loop_tau_s': float(tau),
            # a lag seen (τ > 3 standard errors and > 0): its bandwidth, else None
            'current_loop_hz': float(1.0 / (2 * np.pi * tau))
            if tau > 3 * se['current_loop_tau_s'] and tau > 0 else None,
            'standard_error': {n: float(v) for n, v in se.items()}}


def _sandwich_se(Z: np.ndarray, X: np.ndarray, e: np.ndarray, block: int) -> np.ndarray:
    """Standard errors of the instrumental-variable estimate ``(ZᵀX)⁻¹ Zᵀy`` (least squares:
    ``Z = X``) with residual ``e``: ``(ZᵀX)⁻¹ S (XᵀZ)⁻¹``, ``S`` the sum over consecutive blocks
    of ``block`` samples of ``(Z_bᵀe_b)(Z_bᵀe_b)ᵀ`` (batch means: robust to the residual's
    colour, the cut's noise and the low-pass, when the block is much longer than its
    correlation time; heteroscedasticity- and autocorrelation-consistent)."""
    n = len(e) - len(e) % block
    g = (Z[:n] * e[:n, None]).reshape(-1, block, Z.shape[1]).sum(axis=1)
    S = g.T @ g
    A = np.linalg.inv(Z.T @ X)
    return np.sqrt(np.maximum(np.diag(A @ S @ A.T), 0.0))


def excited_window(r: np.ndarray) -> slice:
    """The samples from the first to the last excited one."""
    on = np.flatnonzero(np.any(r != 0, axis=1))
    if on.size == 0:
        raise IdentificationError('the record has no excitation (all r = 0: scenario key '
                                  'excitation with amplitude_N > 0)')
    return slice(int(on[0]), int(on[-1]) + 1)


#: the recorded u0 must carry the regenerated excitation: normalised correlation of their sample
#: differences at lag 0 at least this (measured ~1.0: the PID's own steps are ~1e-3 of a bit's)
ALIGNMENT_MIN = 0.5


def check_alignment(r: np.ndarray, u0: np.ndarray) -> None:
    """Refuse unless the recorded nominal forces ``u0`` (n×2; the excitation is added to them,
    :class:`~.excitation.ExcitedController`) carry ``r`` (n×2) from sample 0: per motor the
    normalised correlation of the sample differences ``Δu0`` and ``Δr`` must peak at lag 0 and
    reach :data:`ALIGNMENT_MIN` there. A bag whose excitation: does not match its forces (another
    seed, rate, start, a dropped or shifted sample) would give a biased FRF without this."""
    du, dr = np.diff(u0, axis=0), np.diff(r, axis=0)
    for i in range(2):
        energy = float(dr[:, i] @ dr[:, i])
        if energy == 0:
            continue
        c = signal.correlate(du[:, i], dr[:, i], mode='full', method='fft') / energy
        lags = signal.correlation_lags(len(du), len(dr), mode='full')
        best = int(lags[int(np.argmax(np.abs(c)))])
        c0 = float(c[lags == 0][0])
        if best != 0 or c0 < ALIGNMENT_MIN:
            raise IdentificationError(
                f'the recorded u0 does not carry the excitation on u{i + 1} regenerated from the '
                f'run description at sample 0 (correlation {c0:.2f} at lag 0, need >= '
                f'{ALIGNMENT_MIN}; best match at a shift of {best} samples): the bag\'s '
                'excitation: (seed, clock_samples, t_on_s, rate) does not match its forces, or '
                'samples are missing')


def identify_log(sc, log, nperseg: int = 1 << 14, band_hz: Tuple[float, float] = FIT_BAND_HZ,
                 check_hz: float = 1000.0) -> Identification:
    """Identify the two-mass model from a run ``log`` (:class:`~.simulation.SampleLog`) of
    scenario ``sc``: its excitation is regenerated from ``sc.excitation``.

    The force balances (:func:`force_balance`, whole record) give every parameter; the FRF
    fit (excited part, joint input-output estimate) then refines ``m1, m2, c, k`` over
    ``band_hz`` from there, with ``b1, b2`` kept from the force balances (the FRF above 1 Hz
    cannot resolve them). ``fit`` reports both stages and the FRF residuals."""
    from .excitation import excitation_sequence
    from .factory import planned_reference
    if getattr(sc, 'excitation', None) is None:
        raise IdentificationError('the run has no excitation: record a scenario with the key '
                                  'excitation (config/scenarios/identify_excitation.yaml)')
    n = len(log.t)
    r = excitation_sequence(sc.excitation, sc.dt, n)
    win = excited_window(r)
    if not (np.all(np.isfinite(log.u)) and np.all(np.isfinite(log.z))):
        raise IdentificationError('the record has missing or non-finite forces or positions')
    check_alignment(r, np.asarray(log.u0))
    raw = getattr(sc.saturation, 'raw_limit', None)
    if raw is not None:
        applied = np.abs(log.u[win])
        hit = applied >= np.asarray(raw) * (1 - 1e-9)
        if hit.any():
            i = int(np.argmax(hit.sum(axis=0)))
            raise IdentificationError(
                f'the excited window hit the raw limit on u{i + 1} in {int(hit[:, i].sum())} '
                f'samples (|u{i + 1}| up to {applied[:, i].max():.4g} N of {raw[i]:g} N): the '
                'applied force is clamped, not the excited one; lower excitation.amplitude_N or '
                'start it (t_on_s) after the move')
    u = log.u[win]
    z = log.z[win, :2] - np.asarray(log.y_d)[win, None]   # the planned move: known, r-free
    frf = estimate_frf(u, z, r[win], sc.dt, nperseg)
    balance = force_balance(log.z, log.u, planned_reference(sc)[:n], sc.dt, band_hz[1])
    bad = [p for p in PARAMS if not balance[p] > 0]
    if bad:
        se = balance['standard_error']
        raise IdentificationError(
            'the force balances give ' + ', '.join(
                f'{p} = {balance[p]:.4g} ± {se[p]:.2g}' for p in bad)
            + ' (<= 0, not physical): the record does not determine '
            + ('it' if len(bad) == 1 else 'them')
            + ' (a longer or faster move in the scenario\'s trajectory:, more excitation)')
    start = PlantParams(**{p: balance[p] for p in PARAMS})
    ident = fit_two_mass(frf, band_hz, check_hz, start=start, free=FRF_FREE)
    se = {p: balance['standard_error'][p] for p in PARAMS}
    se.update(cast(Dict[str, float], ident.fit['frf_standard_error']))
    ident.fit['standard_error'] = se
    ident.fit['method'] = ('m1, b1, c, k: rotary force balance (least squares, free of the cut); '
                           'b2: table force balance (instrumental variables: the planned move); '
                           'm2: FRF fit (joint input-output S_zr S_ur^-1, the excitation as '
                           'instrument, nonlinear least squares on ln G, 5-100 Hz)')
    ident.fit['force_balance'] = balance
    return ident


def plant_yaml(plant: PlantParams, comment: str = '') -> str:
    """A scenario file holding the identified ``plant:`` (``--scenario`` takes it)."""
    lines = [f'# {line}' for line in comment.splitlines()] + [
        'plant:',
        f'  m1_kg: {plant.m1:.6g}',
        f'  m2_kg: {plant.m2:.6g}',
        f'  b1_kg_per_s: {plant.b1:.6g}',
        f'  b2_kg_per_s: {plant.b2:.6g}',
        f'  c_kg_per_s: {plant.c:.6g}',
        f'  k_N_per_um: {plant.k / 1e6:.6g}',
    ]
    return '\n'.join(lines) + '\n'


def plant_keys(plant: PlantParams) -> Dict[str, float]:
    """The scenario file's ``plant:`` keys of ``plant``."""
    return {'m1_kg': plant.m1, 'm2_kg': plant.m2, 'b1_kg_per_s': plant.b1,
            'b2_kg_per_s': plant.b2, 'c_kg_per_s': plant.c, 'k_N_per_um': plant.k / 1e6}
