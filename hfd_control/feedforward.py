"""Thesis Table 2.2 and Fig. 2.7-2.10: ``python -m hfd_control.feedforward
[--trajectory table_2_2|fig_2_10] [--scenario FILE] [--json] [--plot DIR]``.

Rigid-body FF (eq. 2.46) and NEO FF (eq. 2.26) at K_ff = 30.3 and 1000 on the continuous two-mass
model, integrated exactly (core.feedforward.evaluate): heat per motor to t = ∞ [J], the heat inside
the plotted window (the move + 0.1 s) and the largest |z2 − y_d| [nm]; then the K_ff scan of
Fig. 2.9 (Table 2.2 reference) or Fig. 2.10 (less aggressive reference). The plant and motors come
from the scenario (default: Table 2.1).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hfd_control.core.errors import HfdError
from hfd_control.core.feedforward import (FeedforwardConfig, FeedforwardDesign, evaluate,
                                          fig_2_10_limits, min_damping, neo_zeros,
                                          table_2_2_limits)
from hfd_control.core.ratio import kff_min
from hfd_control.core.scenario import load_scenario

#: thesis Table 2.2: E_SD, E_LMD, E_total [J], max error [nm]
THESIS_TABLE_2_2 = {'rb': (3.967, 7.398, 11.365, 0.0), 'neo_30.3': (27.918, 24.358, 52.276, 0.0),
                    'neo_1000': (3.242, 0.001, 3.243, 0.0)}
TRAJECTORIES = {'table_2_2': table_2_2_limits, 'fig_2_10': fig_2_10_limits}
DT = 1e-4           # [s] grid of the signals and of the error check (the thesis' 10 kHz)
WINDOW = 0.1        # [s] after the move: the plotted window


def ff_row(sc, kind: str, k_ff: float, limits) -> dict:
    design = FeedforwardDesign(sc.plant, sc.motors, FeedforwardConfig(kind, k_ff))
    run = evaluate(design, limits, DT, WINDOW)
    win = run.e_cum[-1]
    row = {'kind': kind, 'k_ff': k_ff if kind == 'neo' else None, 'E1_J': run.E1_J,
           'E2_J': run.E2_J, 'E_J': run.E_J, 'max_err_nm': run.max_err_nm,
           'E_window_J': float(win.sum()), 'window_s': float(run.t[-1]),
           'min_damping': min_damping(design.poles),
           'poles': [[float(p.real), float(p.imag)] for p in design.poles]}
    return row, run


def feedforward_figures(sc, trajectory: str = 'table_2_2', n_scan: int = 40):
    limits = TRAJECTORIES[trajectory]()
    out, runs = {}, {}
    rows = (('rb', 'rb', 0.0), ('neo_30.3', 'neo', 30.3), ('neo_1000', 'neo', 1000.0))
    for key, kind, k in rows:
        out[key], runs[key] = ff_row(sc, kind, k, limits)
    kmin = kff_min(sc.plant, sc.motors)
    ks = np.geomspace(max(30.3, kmin * 1.0001), 1000.0, n_scan)
    scan, damp = [], []
    for k in ks:
        design = FeedforwardDesign(sc.plant, sc.motors, FeedforwardConfig('neo', float(k)))
        run = evaluate(design, limits, DT, WINDOW)
        scan.append([float(k), run.E_J])
        damp.append(min_damping(design.poles))
    # the best-damped K_ff of the scan: the thesis' "high enough to avoid poorly damped poles"
    k_wd = float(ks[int(np.argmax(damp))])
    out['neo_well_damped'], runs['neo_well_damped'] = ff_row(sc, 'neo', k_wd, limits)
    out['scan'] = scan
    out['scan_min_damping'] = [float(x) for x in damp]
    out['k_ff_min'] = kmin
    out['trajectory'] = trajectory
    return out, runs


def _plots(out, runs, sc, directory: Path) -> list:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    directory.mkdir(parents=True, exist_ok=True)
    files = []
    # Fig. 2.7: root locus of the poles of G_ff-neo⁻¹
    fig, ax = plt.subplots(figsize=(6, 5))
    ks = np.concatenate([np.linspace(0, 30.3, 60), np.geomspace(30.3, 1e4, 200)])
    zs = np.array([np.sort_complex(neo_zeros(sc.plant, sc.motors, k)) for k in ks])
    ax.plot(zs.real, zs.imag, '.', ms=2)
    for k, mk in ((30.3, 'o'), (1000.0, 's')):
        z = neo_zeros(sc.plant, sc.motors, k)
        ax.plot(z.real, z.imag, mk, mfc='none', label=f'K_ff = {k:g}')
    ax.axvline(0, color='k', lw=0.5)
    ax.set_xlim(-1500, 400)
    ax.set_xlabel('Re [rad/s]')
    ax.set_ylabel('Im [rad/s]')
    ax.set_title('Fig. 2.7: poles of G_ff-neo⁻¹, K_ff from 0 to 1e4')
    ax.legend()
    files.append(directory / 'fig_2_7_root_locus.png')
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    # Fig. 2.8: forces and heat power
    fig, axs = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for key, run in runs.items():
        p = (run.u / np.array([sc.motors.Km1, sc.motors.Km2])) ** 2
        axs[0].plot(run.t, (run.z[:, 1] - run.y_d) * 1e9, label=key)
        axs[1].plot(run.t, p[:, 0], label=key)
        axs[2].plot(run.t, p[:, 1], label=key)
    axs[0].set_ylabel('e_z2 [nm]')
    axs[1].set_ylabel('SD heat power [W]')
    axs[2].set_ylabel('LMD heat power [W]')
    axs[2].set_xlabel('t [s]')
    axs[0].legend(fontsize=7)
    axs[0].set_title('Fig. 2.8 (b)-(d): tracking error and heat power of the FF controllers')
    files.append(directory / 'fig_2_8_ff_signals.png')
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    # Fig. 2.9 / 2.10: heat vs K_ff
    fig, ax = plt.subplots(figsize=(6, 4))
    scan = np.array(out['scan'])
    ax.semilogx(scan[:, 0], scan[:, 1], '.-')
    ax.axhline(out['rb']['E_J'], color='k', ls='--', label='RB FF')
    ax.set_xlabel('K_ff')
    ax.set_ylabel('total heat to t = ∞ [J]')
    name = 'fig_2_9' if out['trajectory'] == 'table_2_2' else 'fig_2_10'
    ax.set_title(f'{name.replace("_", " ").title().replace(" 2 ", " 2.")}: NEO FF heat vs K_ff')
    ax.legend()
    files.append(directory / f'{name}_kff_scan.png')
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m hfd_control.feedforward',
                                 description=__doc__.split('\n')[0])
    ap.add_argument('--trajectory', choices=sorted(TRAJECTORIES), default='table_2_2')
    ap.add_argument('--scenario',
                    help='scenario YAML for the plant and motors (default Table 2.1)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--plot', metavar='DIR', help='write Fig. 2.7-2.10 as PNG into DIR')
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
        out, runs = feedforward_figures(sc, args.trajectory)
    except HfdError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    files = _plots(out, runs, sc, Path(args.plot)) if args.plot else []
    if args.json:
        print(json.dumps(out))
        return 0
    print(f'Thesis Table 2.2 ({args.trajectory} reference), exact continuous evaluation; heat to '
          f't = ∞ (in brackets: inside the window, move + {WINDOW:g} s)')
    print(f'{"":18s} {"E_SD [J]":>10s} {"E_LMD [J]":>10s} {"E [J]":>10s} {"E window":>9s} '
          f'{"max err":>9s} {"ζ_min":>6s}   thesis E_SD / E_LMD / E')
    for key in ('rb', 'neo_30.3', 'neo_1000', 'neo_well_damped'):
        r = out[key]
        label = key if key != 'neo_well_damped' else f'neo_{r["k_ff"]:.1f} (ζ max)'
        ref = THESIS_TABLE_2_2.get(key) if args.trajectory == 'table_2_2' else None
        print(f'{label:18s} {r["E1_J"]:10.3f} {r["E2_J"]:10.3f} {r["E_J"]:10.3f} '
              f'{r["E_window_J"]:9.3f} {r["max_err_nm"]:7.4f}nm {r["min_damping"]:6.3f}   '
              + (f'{ref[0]:.3f} / {ref[1]:.3f} / {ref[2]:.3f}' if ref else '-'))
    print(f'K_ff,min = {out["k_ff_min"]:.3f} (thesis 30.3)')
    print('K_ff scan [K_ff: E_J]: ' + ', '.join(f'{k:.1f}: {e:.3f}' for k, e in out['scan']))
    for f in files:
        print(f'wrote {f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
