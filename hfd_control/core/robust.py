"""When the machine is not the model: the null-space leak, its counter, and stability margins.

The allocators move force along the null space of the *model* (``[−N2; N1] H_v``, core.nullspace):
on the model the table does not move differently whatever ``v`` is (thesis eq. 3.15); on a
machine that differs it does, and the nominal loop sees that leak as a disturbance (thesis
§3.4.3.2: PB's RMS error 1.20 vs 1.04 µm in the experiments; §6.2.1).

**Measured leak** (:func:`null_space_leak`). The rotating mass carries no cut force, so its force
balance closes exactly on the model whatever the cut does (eq. 2.9, first row):
``f1 = m1 z̈1 + b1 ż1 + c (ż1 − ż2) + k (z1 − z2) − u1`` computed from the measured ``z1, z2,
ż1, ż2`` and the applied ``u1`` with the *model's* parameters is zero on the model (to the
sampling: < 3e-3 N here, 1.7e-3 N measured on the optimal reference run) and on a machine is
the force by which its rotary side departs from the model — Coulomb friction, a lagging current
loop, wrong ``m1, b1, c, k``. The leak is that force's table motion through the model's
nominal loop (plant + PID, ``f1`` on ``m1``): ``ẑ2 = T_f1→z2 f1``. An allocator moves hundreds of
newtons onto the screw drive, so ``f1`` and the leak grow with what it moves (without an allocator
``u1`` is the feed-forward alone). What it cannot see: table-side errors (``m2, b2``, modes on the
table: the table's balance holds the unknown cut). :func:`leak_tolerance` (3 % of the run's RMS
error): samples whose leak exceeds it are counted
(``null_space_leak_samples``), and ``accuracy_promise_kept`` is false when the leak's RMS exceeds
:data:`LEAK_SHARE` of the run's RMS error (the 3 % the allocators promise to keep).

**Stability margin** (:func:`stability_margin`): per plant parameter, the smallest relative
change of the machine's parameter (model kept) that destabilises the closed loop of an allocator,
found by bisection on runs of the loop. Divergence is judged by fixed thresholds, not by a growth
rate: a non-finite value, a tracking error above :data:`DIVERGED_M` or a force above
:data:`DIVERGED_N` within the run (:func:`diverges`); a loop that grows too slowly to cross them
within the run counts as stable. The reported margin is the stable end of the bisection.
"""
from __future__ import annotations

import dataclasses
from typing import Dict, Optional, Sequence

import numpy as np
from scipy import signal

from .nominal import NominalController
from .nominal_loop import NominalLoop
from .plant import TwoMassPlant

#: the allocators keep RMS and max error within 3 % of the nominal loop: a leak whose RMS exceeds
#: this share of the run's RMS error breaks that promise
LEAK_SHARE = 0.03
#: a sample whose estimated leak exceeds this share of the run's RMS tracking error is counted:
#: the same 3 % (a sample whose leak alone would use the whole budget the promise allows the
#: RMS); on the reference run (8.896 µm RMS) 0.267 µm, what the earlier absolute 0.25 µm was
#: fitted to, and on a 1 kHz or a cut run it scales with that run's own error
LEAK_TOL_SHARE = 0.03
#: [m] the tolerance's floor (an error-free run would count round-off)
LEAK_TOL_FLOOR_M = 1e-9
#: fewer samples than this: no fit of the rotary error (6 regressors) and no figures (None)
LEAK_MIN_SAMPLES = 16


def leak_tolerance(rms_error_m: float) -> float:
    """[m] the per-sample leak tolerance of a run with RMS tracking error ``rms_error_m``."""
    return max(LEAK_TOL_SHARE * float(rms_error_m), LEAK_TOL_FLOOR_M)


def rotary_residual(sc, z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``f1`` [N] (n values; the last repeats) of the module docstring, from the logged
    ``z`` (n×4) [m, m/s] and applied ``u`` (n×2) [N], with the model's parameters."""
    p = sc.plant
    dt = sc.dt
    v1 = (z[1:, 2] + z[:-1, 2]) / 2
    v2 = (z[1:, 3] + z[:-1, 3]) / 2
    a1 = np.diff(z[:, 2]) / dt
    dx = (z[1:, 0] + z[:-1, 0] - z[1:, 1] - z[:-1, 1]) / 2
    f1 = p.m1 * a1 + p.b1 * v1 + p.c * (v1 - v2) + p.k * dx - u[:-1, 0]
    return np.append(f1, f1[-1:]) if len(f1) else np.zeros(len(z))


def rotary_error_fit(sc, z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The machine's rotary-side departure from the model, fitted to ``f1``
    (:func:`rotary_residual`) by least squares: ``θ = (Δm1, Δb1, Δc, Δk, F_c, τ)`` (model minus
    machine [kg, kg/s, kg/s, N/m], Coulomb friction [N], current-loop lag [s]) with
    ``f1 ≈ Δm1 z̈1 + Δb1 ż1 + Δc (ż1 − ż2) + Δk (z1 − z2) + F_c sign(ż1) + τ u̇1``: a first-order
    current loop applies ``u1 − τ u̇1`` (``u̇1`` the backward difference of the command)."""
    dt = sc.dt
    v1 = (z[1:, 2] + z[:-1, 2]) / 2
    v2 = (z[1:, 3] + z[:-1, 3]) / 2
    a1 = np.diff(z[:, 2]) / dt
    dx = (z[1:, 0] + z[:-1, 0] - z[1:, 1] - z[:-1, 1]) / 2
    du1 = np.diff(np.asarray(u, dtype=float)[:, 0], prepend=u[0, 0])[:-1] / dt
    X = np.column_stack([a1, v1, v1 - v2, dx, np.sign(v1), du1])
    scale = np.std(X, axis=0)
    scale[scale == 0] = 1.0
    return np.linalg.lstsq(X / scale, rotary_residual(sc, z, u)[:-1], rcond=None)[0] / scale


def null_space_leak(sc, z: np.ndarray, u: np.ndarray, u0: np.ndarray
                    ) -> Optional[np.ndarray]:
    """The estimated leak ``ẑ2`` [m] of every sample (module docstring): the allocation
    ``Δu = u − u0`` moves the model's rotating mass by ``z1a`` (and its table not at all); on the
    machine that motion meets the rotary-side error :func:`rotary_error_fit` finds, i.e. the
    forces ``F1 = Δm1 z̈1a + (Δb1 + Δc) ż1a + Δk z1a`` on ``m1`` and ``F2 = −Δc ż1a − Δk z1a``
    on the table, whose table motion through the model's nominal loop is the leak (first order
    in the error). Table-side errors (``m2, b2``, table modes) do not enter at first order:
    the allocation does not move the model's table. Nor does a current loop: it lags both
    motors' forces alike, ``L(s) (u0 + N v)``, and ``G L N v = L G N v = 0`` keeps the lagged
    allocation in the null space; its term ``τ u̇1`` is fitted (so it is not taken for a wrong
    ``m1``) and left out of the leak. None below :data:`LEAK_MIN_SAMPLES` samples."""
    z = np.asarray(z, dtype=float)
    u = np.asarray(u, dtype=float)
    if len(z) < LEAK_MIN_SAMPLES:
        return None
    dm1, db1, dc, dk = rotary_error_fit(sc, z, u)[:4]
    model = TwoMassPlant(sc.plant, sc.dt)
    du = u - np.asarray(u0, dtype=float)
    m = model.model
    _, za, _ = signal.dlsim((m.A, m.B[:, :2], np.eye(4), np.zeros((4, 2)), sc.dt), du)
    a1 = np.gradient(za[:, 2], sc.dt)
    forces = np.column_stack([dm1 * a1 + (db1 + dc) * za[:, 2] + dk * za[:, 0],
                              -dc * za[:, 2] - dk * za[:, 0]])
    loop = NominalLoop.build(m, NominalController(sc.plant, sc.controller, sc.dt))
    b = np.zeros((loop.n, 2))
    b[:4, 0] = loop.B_u[:, 0]                    # a force on m1
    b[:4, 1] = loop.b_d                          # a force on the table
    c = np.zeros((1, loop.n))
    c[0, 1] = 1.0                                # z2
    _, y, _ = signal.dlsim((loop.A, b, c, np.zeros((1, 2)), sc.dt), forces)
    return y[:, 0]


def leak_metrics(sc, z: np.ndarray, u: np.ndarray, u0: np.ndarray, y_d: np.ndarray
                 ) -> Dict[str, object]:
    """The run's leak figures (JSON keys): RMS and max of the estimated leak [µm], the samples
    above :func:`leak_tolerance` of the run's RMS error, and whether the leak's RMS stays within
    :data:`LEAK_SHARE` of the RMS error; all None (undefined) on fewer than
    :data:`LEAK_MIN_SAMPLES` samples or a non-finite leak."""
    leak = null_space_leak(sc, z, u, u0)
    if leak is None or not np.all(np.isfinite(leak)):
        return {'null_space_leak_rms_um': None, 'null_space_leak_max_um': None,
                'null_space_leak_samples': None, 'accuracy_promise_kept': None}
    e = np.asarray(y_d) - np.asarray(z)[:, 1]
    rms_e = float(np.sqrt(np.mean(e ** 2)))
    rms = float(np.sqrt(np.mean(leak ** 2)))
    return {'null_space_leak_rms_um': rms * 1e6,
            'null_space_leak_max_um': float(np.max(np.abs(leak))) * 1e6,
            'null_space_leak_samples': int(np.count_nonzero(np.abs(leak)
                                                            > leak_tolerance(rms_e))),
            'accuracy_promise_kept': bool(rms <= LEAK_SHARE * rms_e)}


# ---------------------------------------------------------------------------------------------
# stability margin
#: the parameters whose margin is reported (PlantParams fields)
MARGIN_PARAMS = ('m1', 'm2', 'b1', 'b2', 'c', 'k')


def _machine_with(sc, name: str, scale: float):
    from .machine import machine_of
    m = machine_of(sc)
    plant = dataclasses.replace(m.plant, **{name: getattr(m.plant, name) * scale})
    return sc.replace(machine=dataclasses.replace(m, plant=plant))


#: [m] a run whose tracking error exceeds this diverged (10x the reference run's 23 µm)
DIVERGED_M = 0.25e-3
#: [N] a run whose force exceeds this diverged (the raw limits are lifted for the check)
DIVERGED_N = 1e5


def diverges(sc) -> bool:
    """The closed loop of ``sc`` diverges: a non-finite tracking error, one above
    :data:`DIVERGED_M` or a force above :data:`DIVERGED_N` within the run. The raw limits
    are lifted for the check: a clamped unstable loop settles into a bounded limit cycle
    (measured: m2 -95 % rings at 1000 N with < 1 µm of error) that no error bound sees."""
    from .factory import build_loop
    from .sample_order import run_loop
    with np.errstate(all='ignore'):
        try:
            log = run_loop(build_loop(sc.with_raw_limit(None), check_design=False))
        except (FloatingPointError, OverflowError, ValueError, np.linalg.LinAlgError):
            return True
        e = log.y_d - log.z[:, 1]
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(log.u))):
            return True
        return bool(np.max(np.abs(e)) > DIVERGED_M or np.max(np.abs(log.u)) > DIVERGED_N)


def stability_margin(sc, names: Sequence[str] = MARGIN_PARAMS, lo: float = 0.02,
                     hi: float = 50.0, steps: int = 7) -> Dict[str, Dict[str, Optional[float]]]:
    """Per parameter and side (``decrease``, ``increase``): the largest relative change of the
    machine's parameter seen stable, by bisection on the log of the scale between 1 and ``lo``
    (``hi``) for the change that makes the loop of ``sc`` diverge (:func:`diverges`); the
    bisection's unstable end under ``decrease_diverges`` / ``increase_diverges`` (the true
    margin lies between the two). None where the bound itself is stable (the margin is larger
    than the range, reported as ``'> x'`` by callers; no ``*_diverges`` key then)."""
    out: Dict[str, Dict[str, Optional[float]]] = {}
    for name in names:
        res: Dict[str, Optional[float]] = {}
        for side, bound in (('decrease', lo), ('increase', hi)):
            if not diverges(_machine_with(sc, name, bound)):
                res[side] = None
                continue
            a, b = 0.0, float(np.log(bound))          # stable at a, unstable at b
            for _ in range(steps):
                mid = (a + b) / 2
                if diverges(_machine_with(sc, name, float(np.exp(mid)))):
                    b = mid
                else:
                    a = mid
            # the margin is what was seen stable; the divergence lies within one step beyond
            res[side] = float(abs(np.exp(a) - 1.0))
            res[side + '_diverges'] = float(abs(np.exp(b) - 1.0))
        out[name] = res
    return out
