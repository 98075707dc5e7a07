"""``python -m hfd_control.mimo --scenario FILE [--json] [--plot DIR]``: thesis Ch. 4 for any
over-actuated LTI plant (``plant.kind: lti``) — Ψ, β_p, β_r and Table 4.1's columns for the
runs without allocation, with Zaccarian's SMB allocator and with the PB allocator.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .core.errors import HfdError
from .core.mimo.scenario import load_scenario
from .core.mimo.simulation import ALLOCATORS, build_system, metrics, simulate
from .core.mimo.spectral import cancel

# thesis Table 4.1 (max |Δy|, P̄_total, P1, P2, P3, P_total), for the side-by-side print
THESIS_TABLE_4_1 = {
    'thesis_4_4_step': {'none': (0, 263, 309, 21, 0, 331),
                        'smb': (1.00, 5.2, 0.04, 0.08, 1.92, 2.04),
                        'pb': (3e-5, 8.88, 0.07, 0.05, 1.94, 2.06)},
    'thesis_4_4_sine': {'none': (0, 14.87, 9.90, 0.11, 0, 10.02),
                        'smb': (0.46, 8.52, 7.68, 0.20, 0.08, 7.97),
                        'pb': (1e-5, 3.56, 0.01, 0.06, 0.01, 0.08)},
}


def _poly(p, tol=1e-12):
    p = np.trim_zeros(np.where(np.abs(p) > tol * max(1.0, np.max(np.abs(p))), p, 0.0), 'f')
    return [float(x) for x in p] if p.size else [0.0]


def _polymat(P):
    return [[_poly(P[i, j]) for j in range(P.shape[1])] for i in range(P.shape[0])]


def _rational(num, den):
    rows = []
    for i in range(num.shape[0]):
        row = []
        for j in range(num.shape[1]):
            n, d = cancel(num[i, j], den)
            row.append({'num': _poly(n), 'den': _poly(d)})
        rows.append(row)
    return rows


def design_json(system):
    """The design's JSON keys: ``N``, ``D``, ``pi``, ``psi`` (polynomial matrices), ``beta_p``,
    ``beta_r`` (rational, num/den) and ``hinf_gamma``."""
    return {'N': _polymat(system.fraction.N), 'D': _polymat(system.fraction.D),
            'pi': _polymat(system.proxy.pi), 'psi': _polymat(system.proxy.psi),
            'beta_p': _rational(system.proxy.beta_p_num, system.proxy.den),
            'beta_r': _rational(system.proxy.beta_r_num, system.proxy.den),
            'hinf_gamma': system.allocator.gamma}


def run(path, plot_dir=None):
    """Design, run the three allocators and return the JSON-ready result."""
    sc = load_scenario(path)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')          # scipy's BadCoefficients on W_d's tf2ss
        system = build_system(sc)
    runs = {k: simulate(system, k) for k in ALLOCATORS}
    R = sc.plant.R
    out = {'scenario': sc.name, 'dt_s': sc.dt, 'duration_s': sc.duration,
           'steady_window_s': sc.steady_window, **design_json(system)}
    for k in ALLOCATORS:
        out[k] = metrics(runs[k], runs['none']['y'], R, sc.steady_window, sc.dt)
    out['wall_s'] = time.perf_counter() - t0
    if plot_dir is not None:
        out['plots'] = plot(system, runs, Path(plot_dir))
    return out


def table(out) -> str:
    """Table 4.1 layout, ours beside the thesis' where the scenario is §4.4's."""
    ref = THESIS_TABLE_4_1.get(out['scenario'], {})
    rows = [k for k in ALLOCATORS if k in out]
    n_u = len(out[rows[0]]['P_W'])
    head = ['allocator', 'max|Δy|', 'P̄_total'] + [f'P{i + 1}' for i in range(n_u)] + ['P_total']
    lines = [f"{out['scenario']}: Ψ = {out['psi']}", ' | '.join(head)]
    for k in rows:
        m = out[k]
        cells = [k, f"{m['max_dy']:.2e}", f"{m['P_bar_total_W']:.3f}"] + \
            [f'{p:.3f}' for p in m['P_W']] + [f"{m['P_total_W']:.3f}"]
        lines.append(' | '.join(cells))
        if k in ref:
            r = ref[k]
            lines.append(' | '.join([f'  thesis {k}', f'{r[0]:g}', f'{r[1]:g}'] +
                                    [f'{x:g}' for x in r[2:-1]] + [f'{r[-1]:g}']))
    return '\n'.join(lines)


def plot(system, runs, out_dir: Path):
    """Fig. 4.3 (L_d open and closed loop) and Fig. 4.4/4.5 (output and inputs) as PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out_dir.mkdir(parents=True, exist_ok=True)
    name = system.scenario.name
    al = system.allocator
    nr = al.h_v.D.shape[0]
    w = np.logspace(-3, 4, 400)
    wd_num, wd_den = al.w_d
    wv_num, wv_den = al.w_v
    ol, cl_u, cl_v = [], [], []
    for wi in w:
        s = 1j * wi
        Wd = np.polyval(wd_num, s) / np.polyval(wd_den, s)
        Wv = np.polyval(wv_num, s) / np.polyval(wv_den, s)
        K = al.h_fb.response(s)
        S = np.linalg.inv(np.eye(nr) - al.h_v.response(s) @ K)
        ol.append(np.abs(Wd))
        cl_u.append(np.linalg.svd(S * Wd, compute_uv=False).max())
        cl_v.append(np.linalg.svd(Wv * K @ S * Wd, compute_uv=False).max())
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.loglog(w / (2 * np.pi), ol, label='OL: u_D0 → u_D (W_d)')
    ax.loglog(w / (2 * np.pi), cl_u, label='CL: u_D0 → u_D (σ_max)')
    ax.loglog(w / (2 * np.pi), cl_v, label='CL: u_D0 → v_w (σ_max)')
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('gain')
    ax.set_title(f'L_d of the H∞ synthesis (thesis Fig. 4.3), γ = {al.gamma:.3g}')
    ax.legend()
    ax.grid(True, which='both', alpha=0.3)
    files = [out_dir / f'{name}_fig_4_3_Ld.png']
    fig.tight_layout()
    fig.savefig(files[0], dpi=110)
    plt.close(fig)
    n_u = runs['none']['u'].shape[1]
    fig, axes = plt.subplots(n_u + 1, 1, figsize=(8, 2.0 * (n_u + 1)), sharex=True)
    for k in ALLOCATORS:
        r = runs[k]
        step = max(1, len(r['t']) // 4000)
        axes[0].plot(r['t'][::step], r['y'][::step, 0], label=k)
        for i in range(n_u):
            axes[i + 1].plot(r['t'][::step], r['u'][::step, i], label=k)
    axes[0].set_ylabel('y')
    for i in range(n_u):
        axes[i + 1].set_ylabel(f'u{i + 1}')
    axes[-1].set_xlabel('t [s]')
    axes[0].legend(ncol=3)
    axes[0].set_title(f'{name}: output and inputs (thesis Fig. 4.4 / 4.5)')
    fig.tight_layout()
    files.append(out_dir / f'{name}_fig_4_4_5_runs.png')
    fig.savefig(files[1], dpi=110)
    plt.close(fig)
    return [str(f) for f in files]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m hfd_control.mimo', description=__doc__)
    ap.add_argument('--scenario', required=True, help='scenario YAML with plant.kind: lti')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--plot', metavar='DIR', help='write Fig. 4.3-4.5 as PNG into DIR')
    args = ap.parse_args(argv)
    try:
        out = run(args.scenario, args.plot)
    except HfdError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(json.dumps(out) if args.json else table(out))
    return 0


if __name__ == '__main__':
    sys.exit(main())
