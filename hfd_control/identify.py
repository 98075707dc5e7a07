"""Identify the two-mass model of a machine from a bag of an excitation run.

``python -m hfd_control.identify BAG [--json] [--write FILE.yaml] [--plot DIR]``

The bag is one recorded by ``python -m hfd_sim.run --scenario
config/scenarios/identify_excitation.yaml --backend ros --record DIR`` (or written by
``python -m hfd_control.runs.offline``): forces ``/hfd/force_cmd``, positions and velocities
``/hfd/joint_states``, the planned move ``/hfd/reference``, and the run description with the
scenario's ``excitation:``, which is regenerated as the estimator's instrument. The math is in
:mod:`hfd_control.core.identification` (docs/machine_and_identification.md).

Prints the identified parameters, and per FRF (z_i/u_j) the RMS log error of the fit in the
fit band (5-100 Hz) and above it (to 1 kHz); ``--json`` one object ``{plant, fit}`` (``plant``:
the scenario file's keys ``m1_kg, m2_kg, b1_kg_per_s, b2_kg_per_s, c_kg_per_s, k_N_per_um``);
``--write`` a scenario file holding the ``plant:`` section (``--scenario`` accepts it);
``--plot`` ``fig_2_3_frf_fit.png``: measured FRFs against the fitted model (cf. thesis
Fig. 2.3). A bag that cannot be identified from gets one line naming what is missing; exit 1.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hfd_control.bag.errors import BagError
from hfd_control.core.errors import ConfigError


def plot_fit(ident: Any, outdir: str | Path) -> Path:
    """Measured FRFs (magnitude and phase) against the fitted two-mass model."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from hfd_control.core.identification import FRF_NAMES

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    frf = ident.frf
    show = frf.f <= ident.check_hz
    f = frf.f[show]
    G = frf.G[show]
    Gf = ident.fitted_response(f)
    fig, axes = plt.subplots(2, 4, sharex=True, figsize=(13, 6))
    for i, name in enumerate(FRF_NAMES):
        a, b = divmod(i, 2)
        axes[0, i].loglog(f, np.abs(G[:, a, b]), lw=0.6, label='measured')
        axes[0, i].loglog(f, np.abs(Gf[:, a, b]), lw=1.0, label='two-mass fit')
        axes[1, i].semilogx(f, np.degrees(np.angle(G[:, a, b])), lw=0.6)
        axes[1, i].semilogx(f, np.degrees(np.angle(Gf[:, a, b])), lw=1.0)
        axes[0, i].set_title(f'{name}: z{a + 1}/u{b + 1}')
        for ax in axes[:, i]:
            ax.axvspan(*ident.band_hz, color='0.92', zorder=0)
            ax.grid(True, which='both', lw=0.3)
        axes[1, i].set_xlabel('frequency f [Hz]')
    axes[0, 0].set_ylabel('|G| [m/N]')
    axes[1, 0].set_ylabel('phase [deg]')
    axes[0, 0].legend(fontsize='small')
    fig.suptitle('Measured FRFs vs the identified two-mass model (cf. thesis Fig. 2.3; grey: '
                 'fit band)')
    fig.tight_layout()
    path = outdir / 'fig_2_3_frf_fit.png'
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def main(argv: list[str] | None = None) -> int:
    """Command line (see module doc)."""
    from hfd_control.runs.feed_drive import load_run
    from hfd_control.core.identification import identify_log, plant_keys, plant_yaml

    parser = argparse.ArgumentParser(prog='python -m hfd_control.identify',
                                     description='Identify the two-mass model from a bag of an '
                                     'excitation run.')
    parser.add_argument('bag', help='bag directory (or .mcap file)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--write', metavar='FILE.yaml',
                        help='write a scenario file with the identified plant: section')
    parser.add_argument('--plot', metavar='DIR', help='write fig_2_3_frf_fit.png into DIR')
    args = parser.parse_args(argv)
    try:
        run = load_run(args.bag, progress=False)
        ident = identify_log(run.scenario, run.log)
    except (BagError, ConfigError, OSError) as exc:
        print(f'{args.bag}: cannot identify: {exc}', file=sys.stderr)
        return 1
    keys = plant_keys(ident.plant)
    if args.json:
        print(json.dumps(_jsonable({'plant': keys, 'fit': ident.fit})))
    else:
        print(f'{args.bag}: two-mass model identified ({ident.fit["segments"]} Welch segments, '
              f'fit band {ident.band_hz[0]:g}-{ident.band_hz[1]:g} Hz)')
        print('  ' + ', '.join(f'{k} {v:.5g}' for k, v in keys.items()))
        se = ident.fit['standard_error']
        print('  standard errors: ' + ', '.join(
            f'{n} ±{se[n] / (1e6 if n == "k" else 1):.2g}' + (' N/um' if n == 'k' else '')
            for n in se))
        fb = ident.fit['force_balance']
        print(f'  two-mass mode {ident.fit["mode_hz"]:.2f} Hz; rotary-side Coulomb friction '
              f'{fb["coulomb_N"]:.3g} N; mean table force (cut) {fb["table_force_dc_N"]:.4g} N')
        for name, q in ident.fit['frf'].items():
            above = q['rms_log_error_above']
            print(f'  {name}: RMS |ln(G_meas/G_fit)| {q["rms_log_error_band"]:.3f} in the band, '
                  + ('-' if above is None else f'{above:.3f}') + f' above (to '
                  f'{ident.check_hz:g} Hz)')
        if ident.fit['unmodelled_dynamics_above_band']:
            print(f'  the machine has dynamics above {ident.band_hz[1]:g} Hz that the two-mass '
                  f'model leaves out (residual {ident.fit["max_rms_log_error_above"]:.2f} > '
                  '0.2): further modes or a current loop')
    if args.write:
        Path(args.write).write_text(plant_yaml(
            ident.plant, f'identified from {args.bag} by python -m hfd_control.identify\n'
            'run with: python -m hfd_sim.run --scenario THIS_FILE'))
        print(f'wrote {args.write}', file=sys.stderr)
    if args.plot:
        print(f'wrote {plot_fit(ident, args.plot)}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
