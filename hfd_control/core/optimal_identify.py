"""Online identification of the optimal allocator (:class:`~.optimal.OptimalAllocator`): the
estimators, kept apart from the LQ-preview controller that uses what they find.

* the disturbance: a Kalman predictor whose structure (DC, harmonics, AR(1) residual) is
  identified from a sliding window of the measured ``d`` (:func:`identify_disturbance`,
  :func:`disturbance_model`), re-identified every ``reidentify_s``;
* the nominal controller (``forecast: agnostic``): ARX fits of the measured ``u0``
  (:mod:`.controller_id`) every ``controller_reidentify_s`` and at a cut's onset;
* where they compute (:class:`FitMode`: inline, or a worker thread joined lock-step or
  free-running at ``k + D``) and what they count (identifications, redesigns, fits, switches,
  late results, cut exits): :class:`OnlineIdentifier`.

The identifier holds the windows, the estimator and the jobs in flight; the designs that follow
from a new model (the per-sample maps, the Stein sum and the reference preview) are the
allocator's (pure, so a worker may compute them), and the allocator installs them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg as sla

from .controller_id import ROW, ArxEstimator, ArxLayout, arx_loop, hold_theta, stable
from .errors import ConfigError, DesignError
from .nominal_loop import NominalLoop


#: [s] the longest a lock-step sample waits for a controller fit's worker
FIT_WAIT_S = 30.0
#: What :meth:`FitWorker.joined` returns for a free-running job not done yet (a job's
#: own result may be None).
NOT_READY = object()


class FitMode:
    """Where the agnostic allocator's controller fits compute
    (:meth:`OnlineIdentifier.set_fit_mode`)."""

    INLINE, LOCKSTEP, FREE = 'inline', 'lockstep', 'free'
    ALL = (INLINE, LOCKSTEP, FREE)

    @classmethod
    def check(cls, value, where: str) -> str:
        if value not in cls.ALL:
            raise ConfigError(f'{where} must be one of {", ".join(cls.ALL)}, got {value!r}')
        return value


class _Fit(NamedTuple):
    """A controller fit's outcome: how many least-squares fits it made and, if it switches,
    the new design (``E`` the per-sample exogenous rows with the new preview; ``plan: hold``:
    the new preview map ``P`` of :func:`hold_preview`)."""

    fits: int
    theta: Optional[np.ndarray] = None
    loop: Optional['NominalLoop'] = None
    S_cl: Optional[np.ndarray] = None
    E: Optional[np.ndarray] = None
    dmodel: object = None
    maps: Optional[tuple] = None


class _Done:
    """A fit computed at once, with the interface of a finished future."""

    def __init__(self, value):
        self._value = value

    def done(self) -> bool:
        return True

    def result(self, timeout=None):
        return self._value


#: samples of vanished measured force (|d| < min_force_N) after which the agnostic allocator
#: takes the cut as ended (the tool left the part) and forgets its cut model
CUT_EXIT_SAMPLES = 3


# ---------------------------------------------------------------------------------------------
# disturbance model, identified from the measured d
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DisturbanceModel:
    """``d = C x``, ``x⁺ = A x + w``: DC level, harmonics at ``frequencies``, AR(1) residual."""

    frequencies: Tuple[float, ...]   # [Hz]
    pole: float                      # AR(1) pole of the residual (per sample)
    A: np.ndarray
    C: np.ndarray
    L: np.ndarray                    # steady-state Kalman gain (filter form)

    @property
    def n(self) -> int:
        return self.A.shape[0]


def disturbance_model(frequencies: Sequence[float], pole: float, residual_var: float,
                      amplitudes: Sequence[float], dt: float, design: Any
                      ) -> DisturbanceModel:
    """The Kalman predictor for ``d`` with the given structure (all variances per sample)."""
    nh = len(frequencies)
    n = 2 + 2 * nh
    A = np.zeros((n, n))
    C = np.zeros(n)
    A[0, 0] = 1.0                 # DC random walk
    C[0] = 1.0
    # variances relative to the residual's (the Kalman gain depends only on their ratios)
    Q = np.zeros(n)
    Q[0] = design.dc_drift
    for i, (f, a) in enumerate(zip(frequencies, amplitudes)):
        w = 2 * np.pi * f * dt
        c, s = np.cos(w), np.sin(w)
        j = 1 + 2 * i
        A[j:j + 2, j:j + 2] = [[c, -s], [s, c]]
        C[j] = 1.0
        Q[j:j + 2] = a ** 2 / max(residual_var, 1e-300) * 2 * np.pi * design.harmonic_drift_hz * dt
    A[-1, -1] = pole
    C[-1] = 1.0
    Q[-1] = max(1.0 - pole ** 2, 1e-9)        # AR(1) innovation of a unit-variance residual
    r_meas = 1e-6
    P = dare_doubling(A.T, C[:, None], np.diag(np.maximum(Q, 1e-15)), np.array([[r_meas]]))
    L = P @ C / (C @ P @ C + r_meas)
    return DisturbanceModel(tuple(float(f) for f in frequencies), float(pole), A, C, L)


def dare_doubling(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  tol: float = 1e-12, max_iter: int = 60) -> np.ndarray:
    """Stabilising solution ``X`` of ``X = AᵀXA − AᵀXB (R + BᵀXB)⁻¹ BᵀXA + Q`` by the
    structure-preserving doubling algorithm (Chu, Fan, Lin 2005): ``A_{j+1} = A_j W⁻¹ A_j``,
    ``G_{j+1} = G_j + A_j W⁻¹ G_j A_jᵀ``, ``H_{j+1} = H_j + A_jᵀ H_j W⁻¹ A_j``,
    ``W = I + G_j H_j``, from ``G_0 = B R⁻¹ Bᵀ``, ``H_0 = Q``; ``H_j → X`` quadratically.
    A few small products instead of scipy's ordered Schur form (~8 ms here), so the allocator
    can re-design its Kalman predictor while it runs. Checked against
    :func:`scipy.linalg.solve_discrete_are` in the tests."""
    n = A.shape[0]
    Ak, G, H = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        W = eye + G @ H
        WiA = np.linalg.solve(W, Ak)
        WiG = np.linalg.solve(W, G)
        H_new = H + Ak.T @ H @ WiA
        G = G + Ak @ WiG @ Ak.T
        Ak = Ak @ WiA
        if np.max(np.abs(H_new - H)) <= tol * np.max(np.abs(H_new)):
            return H_new
        H = H_new
    return sla.solve_discrete_are(A, B, Q, R)     # slow but robust (ordered Schur form)


class Identified(NamedTuple):
    """What :func:`identify_disturbance` finds in a window of the measured ``d``."""

    frequencies: Tuple[float, ...]   # [Hz] harmonics, ascending
    amplitudes: Tuple[float, ...]    # [N]
    pole: float                      # AR(1) pole of the residual (per sample)
    variance: float                  # [N²] of the residual
    #: model state at the window's last sample (DC, harmonics, residual), in the layout of
    #: :func:`disturbance_model`
    state: np.ndarray


def identify_disturbance(d: np.ndarray, dt: float, design: Any) -> Identified:
    """Harmonics, residual AR(1) pole and variance of a window ``d`` [N] of the measured
    disturbance, and the model state at its end.

    A harmonic is a local maximum of the Hann-windowed periodogram that stands ``peak_ratio``
    above the median of its neighbourhood (±8 % in frequency, at least ±12 bins), refined by
    parabolic interpolation of the log spectrum; the DC level and the harmonics are then fitted
    by least squares, and the residual's lag-1 autocorrelation is its AR(1) pole.
    """
    n = len(d)
    t = np.arange(n) * dt
    x = d - d.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(n))) ** 2
    freqs = np.fft.rfftfreq(n, dt)
    df = freqs[1]
    f_max = min(design.max_frequency_hz, 0.4 / dt)
    peaks = []
    if design.max_harmonics > 0 and spec.size > 8:
        logs = np.log(spec + 1e-300)
        top = min(len(spec) - 1, int(f_max / df) + 1)
        for i in range(2, top):
            if not (spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]):
                continue
            half = max(12, int(0.08 * freqs[i] / df))
            floor = np.median(spec[max(1, i - half):min(len(spec), i + half + 1)])
            if spec[i] < design.peak_ratio * floor:
                continue
            a, b, c = logs[i - 1], logs[i], logs[i + 1]
            den = a - 2 * b + c
            off = 0.5 * (a - c) / den if den < 0 else 0.0
            peaks.append((spec[i], (i + off) * df))
    peaks.sort(reverse=True)
    freqs_h = tuple(sorted(float(f) for _, f in peaks[:design.max_harmonics]))
    cols = [np.ones(n)]
    for f in freqs_h:
        cols += [np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)]
    M = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(M, d, rcond=None)
    res = d - M @ coef
    state = np.zeros(2 + 2 * len(freqs_h))
    state[0] = coef[0]
    amps = []
    for i, f in enumerate(freqs_h):
        ph = complex(coef[1 + 2 * i], -coef[2 + 2 * i]) * np.exp(2j * np.pi * f * t[-1])
        state[1 + 2 * i:3 + 2 * i] = ph.real, ph.imag
        amps.append(float(abs(ph)))
    state[-1] = res[-1]
    # a residual below 1e-6 of the signal's power (or below 1 mN) is numerically nothing
    var = max(float(np.mean(res ** 2)), 1e-6 * float(np.mean(d ** 2)), design.min_force_N ** 2)
    den = float(res[:-1] @ res[:-1])
    pole = float(np.clip(res[1:] @ res[:-1] / den, 0.0, 0.9999)) if den > 0 else 0.0
    return Identified(freqs_h, tuple(amps), pole, var, state)


class FitWorker:
    """Where the identifier's jobs compute (:class:`FitMode`): at once (``inline``) or on one
    worker thread (``lockstep``: waited for when due, ``free``: not)."""

    def __init__(self) -> None:
        self.mode = FitMode.INLINE
        self._pool: Any = None

    def set_mode(self, mode: str) -> None:
        self.mode = FitMode.check(mode, 'optimal allocator fit mode')
        if mode != FitMode.INLINE and self._pool is None:
            # the worker started here, not by the first fit on the sample path
            from concurrent.futures import ThreadPoolExecutor
            self._pool = ThreadPoolExecutor(max_workers=1,
                                            thread_name_prefix='hfd-allocator-fit')
            self._pool.submit(int).result()

    def submit(self, fn, *args):
        """``fn(*args)`` computed at once (inline: a finished job) or on the worker."""
        if self.mode == FitMode.INLINE:
            return _Done(fn(*args))
        return self._pool.submit(fn, *args)

    def joined(self, job, what: str):
        """The result of a job whose sample has come, or :data:`NOT_READY`: free-running, a
        job not done yet (the caller counts it late, keeps its current model and tries the
        next sample); lock-step and inline wait for it, bounded by :data:`FIT_WAIT_S`."""
        if self.mode == FitMode.FREE and not job.done():
            return NOT_READY
        try:
            return job.result(timeout=FIT_WAIT_S)
        except TimeoutError:
            raise DesignError(f'optimal allocator: {what} did not finish within '
                              f'{FIT_WAIT_S:g} s') from None


# ---------------------------------------------------------------------------------------------
# the identifier: windows, estimator, jobs in flight, counters
# ---------------------------------------------------------------------------------------------
class OnlineIdentifier:
    """What the allocator ``host`` (:class:`~.optimal.OptimalAllocator`) identifies while it
    runs: the disturbance model from the measured ``d`` (:meth:`measured`, each output) and,
    with ``forecast: agnostic`` (``loop.register`` set), the nominal controller from the
    measured ``u0`` (:meth:`updated`, each update). Each identification starts at sample ``k``
    and takes effect at ``k + D`` (:meth:`join_due`); the host's pure design helpers
    (``host.lq``) make the new per-sample maps and preview, and the host installs them."""

    def __init__(self, host: Any, design: Any, dt: float, R: np.ndarray, loop: NominalLoop,
                 default_pole: Optional[float] = None):
        self._a = host
        self.design, self.dt = design, dt
        self._default_pole = (float(np.exp(-2 * np.pi * 16.0 * dt)) if default_pole is None
                              else default_pole)
        self._win = max(16, int(round(design.window_s / dt)))
        self._reid = max(1, int(round(design.reidentify_s / dt)))
        #: samples from an identification's start to the sample it takes effect (0: the same)
        self.identify_delay = int(round(design.reidentify_delay_s / dt))
        #: the identified controller (forecast agnostic): its ARX layout, else None
        self.layout: Optional[ArxLayout] = None
        if loop.register is not None:
            self.layout = ArxLayout(design.controller_order)
            self._creid = max(1, int(round(design.controller_reidentify_s / dt)))
            self._cwin = self._creid + self.layout.n        # a batch and its lags
            self._forget_per_sample = float(np.exp(-dt / design.controller_memory_s))
            self._est = ArxEstimator(self.layout, 1.0)
            #: samples from a fit's start to the sample it takes effect (>= 1; 1 = the next)
            self.fit_delay = max(1, int(round(design.controller_fit_delay_s / dt)))
            su_, se_, sr_ = self.layout.slices()
            #: register positions of u0[k], e[k], r[k] after the update of sample k
            self._row_idx = host.lq.An.shape[0] + 4 + np.r_[
                su_.start:su_.start + 2, se_.start:se_.start + 4, sr_.start:sr_.start + 3]
            r = np.asarray(R, dtype=float)
            self._rw = np.sqrt(np.array([r[0, 0], r[1, 1]]))      # heat weight [1/√W ...]
        self.worker = FitWorker()
        self._pending: Optional[tuple] = None
        self._id_pending: Optional[tuple] = None

    @property
    def fit_mode(self) -> str:
        """Where the jobs compute (:meth:`set_fit_mode`)."""
        return self.worker.mode

    def empty_model(self) -> DisturbanceModel:
        """The model before a cut (no harmonic, the default residual pole)."""
        return disturbance_model((), self._default_pole, 1.0, (), self.dt, self.design)

    def reset(self) -> None:
        """Empty windows, the hold controller, no job in flight, the counters 0."""
        self._cancel_fit()
        self._dbuf = np.zeros(self._win)
        self._pos = 0
        self._count = 0
        self._var = 1.0
        self.identifications = 0
        self.redesigns = 0
        self._held: dict = {}                    # harmonics [Hz] -> samples they were used
        self._freq_key: Tuple[float, ...] = ()
        self._since = 0
        self.controller_fits = 0
        self.controller_switches = 0
        self.late_fits = 0
        self.late_identifications = 0
        self.cut_exits = 0
        self._quiet = 0
        if self.layout is not None:
            self._cbuf = np.zeros((self._cwin, ROW))
            self._c_pos = 0
            self._c_count = 0
            self._c_new = 0
            self._c_miss = 0
            self._c_armed = True
            self._theta = hold_theta(self.layout)
            self._est.reset()

    # -- per-sample hooks of the host ----------------------------------------------------
    def join_due(self, k: int) -> None:
        """At the output of sample ``k``: apply the fit and the identification due by now."""
        if self._pending is not None and k >= self._pending[0]:
            self._join_fit()
        if self._id_pending is not None and k >= self._id_pending[0]:
            self._join_identification()

    def measured(self, d_meas: float) -> None:
        """``d[k−1]``, measured by the output of sample ``k`` (k > 0)."""
        self._dbuf[self._pos] = d_meas
        self._pos = (self._pos + 1) % self._win
        self._count += 1
        if self.layout is not None:          # agnostic: the cut may stop and start again
            lo = self.design.min_force_N
            self._quiet = self._quiet + 1 if -lo < d_meas < lo else 0
            if self._quiet == CUT_EXIT_SAMPLES and self._a.dmodel.frequencies:
                self._cut_exit()
        if self._count % self._reid == 0:
            self._identify()

    def updated(self, X: np.ndarray, miss: bool) -> None:
        """After the update of sample ``k`` (agnostic): the new register row of the state
        ``X``; ``miss``: ``u0`` left the model's prediction."""
        self._cbuf[self._c_pos] = X[self._row_idx]
        self._c_pos = (self._c_pos + 1) % self._cwin
        self._c_count += 1
        self._c_new += 1
        # every controller_reidentify_s, and at once when u0 leaves the model's
        # prediction for 3 samples in a row (a cut's onset excites new directions)
        self._c_miss = self._c_miss + 1 if miss else 0
        if self._pending is not None:
            pass                                 # one fit in flight at a time
        elif self._c_new >= self._creid:
            self._identify_controller()
        elif self._c_miss >= 3 and self._c_new >= 3 and self._c_armed:
            # armed until an early batch finds nothing better: a model that misses by a
            # few mN does not re-identify every 3 samples
            if not self._identify_controller(early=True):
                self._c_armed = False

    @property
    def last_frequencies(self) -> Tuple[float, ...]:
        """The harmonics [Hz] of the disturbance model used for the most samples so far (the
        empty model only if no harmonic was ever found)."""
        held = dict(self._held)
        held[self._freq_key] = held.get(self._freq_key, 0) + self._a._k - self._since
        found = {f: n for f, n in held.items() if f}
        return max(found, key=lambda f: found[f]) if found else ()

    def _cut_exit(self) -> None:
        """The measured force has vanished (the tool left the part): forecast zero force and
        identify the next cut afresh, as at the first onset."""
        self._dbuf[:] = 0.0
        self._pos = 0
        self._count = 0
        self._var = 1.0
        self._id_pending = None                     # its window ended with the cut
        self._a._set_model(self.empty_model())
        self.cut_exits += 1

    # -- the disturbance ------------------------------------------------------------------
    def _identify(self) -> None:
        """Identify the disturbance on the window measured up to ``d[k−1]`` (``output`` of
        sample k): at once (``identify_delay`` 0, not free-running: the new model is in place
        for this sample's update), else started here and applied at the output of sample
        ``k + identify_delay`` (:meth:`_join_identification`), computed at once (inline) or on
        the worker thread (lockstep, free), the same run either way."""
        a = self._a
        d = np.roll(self._dbuf, -self._pos) if self._count >= self._win else \
            self._dbuf[:self._count]
        args = (d, a.dmodel, self._var, a.loop)
        delay = self.identify_delay
        if self.fit_mode == FitMode.FREE:
            delay = max(1, delay)
        elif delay == 0:
            self._apply_identification(self._identification(*args), 0, a.loop)
            return
        if self._id_pending is not None:
            return                                  # one identification in flight at a time
        if self._count < self._win:                 # a view of the buffer: the worker's own
            args = (d.copy(),) + args[1:]
        job = self.worker.submit(self._identification, *args)
        self._id_pending = (a._k + delay, a._k, job, a.loop)

    def _identification(self, d: np.ndarray, old: Optional[DisturbanceModel], var: float,
                        loop: NominalLoop):
        """What the window ``d`` [N] says (pure: a worker thread may run it): None if nothing
        was measured yet, ``(found, None, None)`` if its structure is ``old``'s (variance
        ``var``), else ``(found, model, maps)`` with the per-sample maps of ``loop``."""
        active = np.flatnonzero(np.abs(d) >= self.design.min_force_N)
        if active.size == 0 or len(d) - active[0] < 32:
            return None                             # nothing measured yet (before the cut)
        d = d[active[0]:]                           # from where the signal starts
        found = identify_disturbance(d, self.dt, self.design)
        if old is not None and len(found.frequencies) == len(old.frequencies) and \
                all(abs(x - y) < self.design.harmonic_drift_hz for x, y in
                    zip(found.frequencies, old.frequencies)) and \
                abs(found.pole - old.pole) < 0.02 * (1 - old.pole) + 1e-3 and \
                abs(found.variance / var - 1) < 0.5:
            return found, None, None                # same structure: keep the design
        model = disturbance_model(found.frequencies, found.pole, found.variance,
                                  found.amplitudes, self.dt, self.design)
        return found, model, self._a.lq.maps(loop, model)

    def _apply_identification(self, result, lag: int, loop: NominalLoop) -> None:
        """Put an identification's ``result`` (:meth:`_identification`) in place ``lag``
        samples after the output that started it (0: that output), its maps made for ``loop``.
        The model's state is the window's fit one sample on, the prior ``x̂_d[k|k−1]``, run
        through the new model's predictor with the ``lag − 1`` forces measured since."""
        if result is None:
            return
        found, model, maps = result
        self.identifications += 1
        if model is None:
            return
        a = self._a
        self._var = found.variance
        if loop is not a.loop:                      # a controller fit switched meanwhile
            maps = a.lq.maps(a.loop, model)
        xd = model.A @ found.state
        if lag > 1:
            gain = model.A @ model.L
            A_f = model.A - np.outer(gain, model.C)
            buf, win = self._dbuf, self._win
            for j in range(self._pos - lag + 1, self._pos):
                xd = A_f @ xd + gain * buf[j % win]
        a._install(maps, model, xd)
        self.redesigns += 1
        self._held[self._freq_key] = self._held.get(self._freq_key, 0) + a._k - self._since
        self._freq_key, self._since = tuple(round(f, 1) for f in found.frequencies), a._k

    def _join_identification(self) -> None:
        """The pending identification's sample has come: apply it (lockstep: wait for the
        worker, bounded; free: if it is not ready, count it late and try the next sample)."""
        assert self._id_pending is not None
        due, k0, job, loop = self._id_pending
        result = self.worker.joined(job, f'the identification started at sample {k0}')
        if result is NOT_READY:
            self.late_identifications += 1
            return
        self._id_pending = None
        self._apply_identification(result, self._a._k - k0, loop)

    # -- the controller (forecast agnostic) ---------------------------------------------
    def _identify_controller(self, early: bool = False) -> bool:
        """Start a controller fit on the newest batch (:meth:`_fit`); it takes effect at the
        sample ``fit_delay`` on (:meth:`_join_fit`), computed at once (``fit_mode`` inline,
        offline) or on a worker thread (lockstep, free). False if there was nothing to fit."""
        new = self._c_new
        if self._c_count < self._cwin or new == 0:
            return False
        assert self.layout is not None
        a = self._a
        self._c_new = 0
        rows = np.roll(self._cbuf, -self._c_pos, axis=0)[-(new + self.layout.n):]
        due = a._k + self.fit_delay - 1              # update(k) ran: _k is k + 1
        args = (rows, self._forget_per_sample ** new, self._theta, min(due, a._n_ref - 1),
                a.loop, a.dmodel)
        job = self.worker.submit(self._fit, *args)
        self._pending = (due, job, early)
        return True

    def _fit(self, rows, forget, theta_cur, k0, loop_cur, dmodel) -> _Fit:
        """Add the batch ``rows`` to the controller's least squares and, if the current fit
        misses u0 (heat-weighted, over the data so far) by more than ``u0_tolerance_N`` and
        the new one at least halves that error and its loop is stable, the whole new design:
        the loop, its Stein sum, the reference preview from ``k0`` and the per-sample maps
        (with ``dmodel``). Touches only the estimator (one fit in flight at a time), so it
        may run on a worker thread."""
        assert self.layout is not None
        est = self._est
        est.forget = forget
        est.add(rows)
        if est.weight < 4 * self.layout.n_regressors:
            return _Fit(0)
        rw = self._rw
        cur = float(np.linalg.norm(rw * est.rms(theta_cur)))
        if cur <= self.design.u0_tolerance_N * float(np.linalg.norm(rw)):
            return _Fit(0)
        theta = est.fit()
        if float(np.linalg.norm(rw * est.rms(theta))) > 0.5 * cur:
            return _Fit(1)
        loop = arx_loop(loop_cur.A_p, loop_cur.B_u, loop_cur.b_d, theta, self.layout)
        if not stable(loop):
            return _Fit(1)
        S_cl, E = self._a._redesign(loop, k0, copy=True)   # plan hold: E is the new P
        return _Fit(1, theta, loop, S_cl, E, dmodel, self._a.lq.maps(loop, dmodel))

    def _join_fit(self) -> None:
        """The pending fit's sample has come: apply it (lockstep: wait for the worker, bounded;
        free: if it is not ready keep the current model, count a late fit, try next sample)."""
        assert self._pending is not None
        due, job, early = self._pending
        fit = self.worker.joined(job, f'the controller fit started at sample '
                                      f'{due - self.fit_delay + 1}')
        if fit is NOT_READY:
            self.late_fits += 1
            return
        self._pending = None
        self.controller_fits += fit.fits
        if fit.loop is None:
            if early:
                self._c_armed = False
            return
        self._theta = fit.theta
        self._a._switch(fit)
        self.controller_switches += 1
        self._c_armed = True

    # -- where they compute ---------------------------------------------------------------
    def set_fit_mode(self, mode: str) -> None:
        """Where controller fits and disturbance identifications compute: ``inline`` (at
        once; offline), ``lockstep`` (a worker thread, joined ``fit_delay`` /
        ``identify_delay`` samples later, waiting for it; an identification with
        ``identify_delay`` 0 stays inline) or ``free`` (a worker; one not ready by then is
        counted in ``late_fits`` / ``late_identifications`` and applied at the first sample it
        is). Inline and lockstep give the same run bit for bit."""
        self._cancel_fit()
        self.worker.set_mode(mode)

    def _cancel_fit(self) -> None:
        if self._pending is not None:
            self._pending[1].result()               # let the worker finish; discard it
        self._pending = None
        if self._id_pending is not None:
            self._id_pending[2].result()
        self._id_pending = None
