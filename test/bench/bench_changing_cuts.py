"""Benchmark: cuts whose structure changes while cutting (issue 19), held out from the design.

The controller-agnostic optimal allocator (``allocator.optimal.forecast: agnostic``) against SMB,
PB and no allocator on the reference scenario (10 kHz, raw limit 444 N / 1000 N, seed 0) with
the cut force replaced by one of

* ``speed_step``: the spindle speed steps mid-cut, 10 Hz → 16 Hz at 2.5 s (phase continuous);
* ``speed_ramp``: it ramps 10 Hz → 25 Hz from 1.5 s to 4.0 s (a chirp, phase continuous);
* ``leave_reenter``: the tool leaves the part at 2.2 s and re-enters at 3.0 s;
* ``step_harmonics``: 60/120 Hz tooth-pass harmonics that step to 80/160 Hz at 2.5 s;

each with the reference DC (−100 N) and the reference noise (σ 100 N through H_d, 30 Hz) inside
the cut. Nothing here was used to design or tune the allocator. Prints per cut and allocator
P_total, P_opt (the non-causal floor of the run's u0), × P_opt, the floor's raw |u1| (whether
the floor fits the 444 N raw limit) and raw |u1|; the issue's targets: beat SMB on every cut,
and <= 3× the floor where the floor's forces fit the raw limits.

Run: ``.venv/bin/python test/bench/bench_changing_cuts.py [cut ...]`` (~15 s per cut);
``ALLOCATORS=optimal,optimal_model`` compares with the model-based forecast (Table 3.1 PID).
"""
import dataclasses
import os
import sys

import numpy as np

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics, offline_loop, run_loop

T_ON, T_OFF, DC = 1.0, 4.5, -100.0


def _phase(f_of_t: np.ndarray, dt: float) -> np.ndarray:
    return 2 * np.pi * np.cumsum(f_of_t) * dt


def cut_force(name: str, reference: np.ndarray, dt: float) -> np.ndarray:
    """The cut force [N] of ``name``: the reference force's noise (its ``reference`` minus
    the 10 Hz harmonic and the DC) plus the changing structure."""
    n = len(reference)
    t = np.arange(n) * dt
    inside = (t >= T_ON - 1e-12) & (t <= T_OFF + 1e-12)
    noise = np.where(inside, reference - DC - 100.0 * np.cos(2 * np.pi * 10.0 * t), 0.0)
    if name == 'speed_step':
        d = DC + 100.0 * np.cos(_phase(np.where(t < 2.5, 10.0, 16.0), dt))
    elif name == 'speed_ramp':
        f = np.interp(t, [1.5, 4.0], [10.0, 25.0])
        d = DC + 100.0 * np.cos(_phase(f, dt))
    elif name == 'leave_reenter':
        d = DC + 100.0 * np.cos(2 * np.pi * 10.0 * t)
        inside = inside & ~((t > 2.2) & (t < 3.0))
    elif name == 'step_harmonics':
        f = np.where(t < 2.5, 60.0, 80.0)
        ph = _phase(f, dt)
        d = DC + 80.0 * np.cos(ph) + 40.0 * np.cos(2 * ph + 0.3)
    else:
        raise ValueError(f'unknown cut {name!r}; allowed: {", ".join(CUTS)}')
    return np.where(inside, d + noise, 0.0)


CUTS = ('speed_step', 'speed_ramp', 'leave_reenter', 'step_harmonics')


def run(name: str, allocator: str):
    forecast = None
    if allocator == 'optimal_model':
        allocator, forecast = 'optimal', 'model'
    sc = load_scenario(allocator=allocator)
    if forecast:
        sc = sc.replace(optimal=dataclasses.replace(sc.optimal, forecast=forecast))
    loop = offline_loop(sc)
    loop.disturbance = cut_force(name, loop.disturbance, sc.dt)
    log = run_loop(loop)
    return loop_metrics(loop, log, None)


def main(argv):
    cuts = argv or CUTS
    print(f'{"cut":15s} {"allocator":9s} {"P_total":>8s} {"P_opt":>7s} {"xP_opt":>7s} '
          f'{"floor u1":>8s} {"raw u1":>7s} {"max err":>8s} {"clamp":>5s}')
    for name in cuts:
        rows = {}
        for allocator in os.environ.get('ALLOCATORS', 'optimal,smb,pb,none').split(','):
            m = run(name, allocator)
            rows[allocator] = m
            print(f'{name:15s} {allocator:9s} {m["P_total_W"]:8.3f} {m["P_opt_W"]:7.3f} '
                  f'{m["P_total_W"] / m["P_opt_W"]:7.3f} {m["P_opt_max_raw_force_N"][0]:8.1f} '
                  f'{m["max_raw_force_N"][0]:7.1f} {m["max_err_um"]:8.3f} '
                  f'{m["raw_clamped_samples"]:5d}', flush=True)
        if 'optimal' not in rows or 'smb' not in rows:
            continue
        o, s = rows['optimal'], rows['smb']
        fits = o['P_opt_max_raw_force_N'][0] <= 444.0
        print(f'{name:15s} optimal/SMB {o["P_total_W"] / s["P_total_W"]:.3f} (< 1: beats SMB); '
              f'x P_opt {o["P_total_W"] / o["P_opt_W"]:.2f} '
              + ('(floor fits 444 N: target <= 3)' if fits else '(floor needs > 444 N)'))


if __name__ == '__main__':
    main(sys.argv[1:])
