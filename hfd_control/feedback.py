"""Thesis Tables 2.3-2.4 and Fig. 2.11-2.12: ``python -m hfd_control.feedback [--scenario FILE]
[--json] [--plot DIR]``.

Designs the full-state H∞ benchmark and the EE direct / EE indirect state feedback gains of
§2.4.2 for the scenario's plant and motors (core.feedback; ~30 s) and prints the gains, the
closed-loop poles (model loop; stability also with the 1 kHz Butterworth and sampled at 10 kHz),
loop-at-a-time margins, the largest deviation of S_d from Ŝ_d (0.1 Hz-1 kHz) and the powers of
eq. (2.50) next to Table 2.4.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hfd_control.core.errors import HfdError
from hfd_control.core.feedback import W60, design_all, relative_power_db
from hfd_control.core.ratio import beta_causal
from hfd_control.core.scenario import load_scenario

#: thesis Table 2.4 (simulation): P_SD, P_LMD, P_total [W] of eq. (2.50)
THESIS_TABLE_2_4 = {'full_state': (1.36, 381.80, 383.16), 'ee_direct': (125.80, 26.31, 152.11),
                    'ee_indirect': (0.51, 254.44, 254.95)}
#: thesis Table 2.3 (simulation), rows K1, K2
THESIS_TABLE_2_3 = {
    'full_state': [[-8.2e5, -3.1e6, -3.1e8, -5.8e3, -9.3e5],
                   [-2.4e10, 4.2e7, 5.2e7, 9.5e4, 1.6e5]],
    'ee_direct': [[9.2e5, -3.1e6, 3.8e9, -5.8e3, 8.5e6], [-5.2e7, -7.6e4, 1.1e8, -8.9e1, 1.6e5]],
    'ee_indirect': [[-4.5e5, -3.1e6, -1.8e8, -5.8e3, -6.2e5],
                    [-2.3e10, 7.0e7, 6.8e7, 1.3e5, 1.6e5]]}


def _plots(d, motors, directory: Path) -> list:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    directory.mkdir(parents=True, exist_ok=True)
    m = d.model
    w = 2 * np.pi * np.geomspace(0.1, 1000, 1500)
    f = w / (2 * np.pi)
    files = []
    fig, axs = plt.subplots(2, 2, figsize=(10, 7))
    for key, K in d.gains.items():
        sd, su = m.responses(K, w)
        d2 = m.spec.d2_max
        axs[0, 0].loglog(f, np.abs(sd) / d2, label=key)
        axs[1, 0].loglog(f, np.abs(su[0]) / d2, label=key)
        axs[1, 1].loglog(f, np.abs(su[1]) / d2, label=key)
    axs[0, 1].semilogx(f, 20 * np.log10(np.abs(beta_causal(m.plant, motors, w))))
    axs[0, 1].axvline(W60 / (2 * np.pi), color='k', lw=0.5)
    axs[0, 0].set_title('(a) |S_d(1,2)|/d2,max [m/N]')
    axs[0, 1].set_title('(b) |β| [dB]')
    axs[1, 0].set_title('(c) |S_u(1,2)|/d2,max')
    axs[1, 1].set_title('(d) |S_u(2,2)|/d2,max')
    for a in axs.flat:
        a.set_xlabel('f [Hz]')
    axs[0, 0].legend()
    fig.suptitle('Fig. 2.11: positioning and control effort of the three state feedbacks')
    fig.tight_layout()
    files.append(directory / 'fig_2_11_feedback.png')
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    for key in ('ee_direct', 'ee_indirect'):
        ax.semilogx(f, relative_power_db(m, motors, d.gains[key], d.gains['full_state'], w),
                    label=key)
    ax.axhline(0, color='k', lw=0.5)
    ax.set_xlabel('f [Hz]')
    ax.set_ylabel('power relative to full state [dB]')
    ax.set_title('Fig. 2.12: heat power for d2 = sin(2πft), relative to the full-state design')
    ax.legend()
    files.append(directory / 'fig_2_12_relative_power.png')
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m hfd_control.feedback',
                                 description=__doc__.split('\n')[0])
    ap.add_argument('--scenario',
                    help='scenario YAML for the plant and motors (default Table 2.1)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--plot', metavar='DIR', help='write Fig. 2.11-2.12 as PNG into DIR')
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
        d = design_all(sc.plant, sc.motors, dt=sc.dt)
    except HfdError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    files = _plots(d, sc.motors, Path(args.plot)) if args.plot else []
    if args.json:
        print(json.dumps(d.figures))
        return 0
    full = d.figures['full_state']
    print(f'full-state H∞: ‖W_e S_d‖∞ = {full["hinf_norm"]:.4g} m on the grid, '
          f'{full["hinf_norm_exact"] or float("nan"):.4g} m exact (python-control/slycot)')
    for key, fg in d.figures.items():
        K = np.array(fg['K'])
        note = (' (all three β equations solved exactly; not stable with the Butterworth, so '
                'not the EE direct design)') if key == 'ee_direct_exact' else ''
        print(f'\n{key}{note}')
        for i in range(2):
            ref = THESIS_TABLE_2_3.get(key)
            print(f'  K{i + 1}  ' + ' '.join(f'{x:+10.3e}' for x in K[i])
                  + ('   thesis ' + ' '.join(f'{x:+.1e}' for x in ref[i]) if ref else ''))
        print('  poles ' + ', '.join(f'{re:.1f}{im:+.1f}j' for re, im in fg['poles'])
              + f'  stable {fg["stable"]}; with 1 kHz Butterworth {fg["stable_lowpass"]} '
              f'(max Re {fg["max_pole_re_lowpass"]:.3g}); sampled {sc.rate_hz:g} Hz '
              f'{fg["stable_sampled"]} (max |z| {fg["max_abs_pole_sampled"]:.5f}); σ̄(S) above '
              f'100 Hz with the Butterworth {fg["sigma_s_max_lowpass"]:.3g}')
        mg = fg['margins']
        print(f'  margins (loop at a time): u1 PM {mg["pm1_deg"]:.1f}° GM {mg["gm1_db"]:.1f} dB '
              f'at {mg["wc1_hz"]:.0f} Hz; u2 PM {mg["pm2_deg"]:.1f}° GM {mg["gm2_db"]:.1f} dB at '
              f'{mg["wc2_hz"]:.0f} Hz; max σ̄(S) above 100 Hz {mg["sigma_S_max_above_100hz"]:.2f}')
        print(f'  S_d vs Ŝ_d: max rel. dev {fg["sd_max_rel_dev"]:.2e} (model), '
              f'{fg["sd_max_rel_dev_lowpass"]:.2e} (with the Butterworth); |u1/u2| '
              f'{fg["ratio_db_0"]:.1f} dB at 0, {fg["ratio_db_60hz"]:.1f} dB at 60 Hz '
              '(β: 50.3 / 23.5 dB)')
        ref = THESIS_TABLE_2_4.get(key)
        print(f'  eq. 2.50: P_SD {fg["P1_W"]:.2f} W, P_LMD {fg["P2_W"]:.2f} W, total '
              f'{fg["P_W"]:.2f} W ({100 * (fg["P_W"] / full["P_W"] - 1):+.0f} % vs full)   '
              + (f'thesis {ref[0]:.2f} / {ref[1]:.2f} / {ref[2]:.2f} W '
                 f'({100 * (ref[2] / THESIS_TABLE_2_4["full_state"][2] - 1):+.0f} %)'
                 if ref else ''))
    for f in files:
        print(f'wrote {f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
