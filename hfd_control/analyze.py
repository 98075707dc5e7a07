"""Metrics and figures of recorded runs, from their bags alone.

``python -m hfd_control.analyze BAG [BAG...] [--json] [--plot DIR]``

Each bag recorded by ``python -m hfd_sim.run --record DIR`` carries its run description
(:mod:`hfd_control.runs.run_data`), which names its plant kind; the kind's read-back
(:mod:`hfd_control.runs.feed_drive`, :mod:`hfd_control.runs.lti`, both on the one sampled-bag
reader :func:`hfd_control.runs.samples.read_samples`) gives the run's JSON metrics, computed by
the same function as the run's own JSON, so they agree to rounding.

``--plot DIR`` writes ``fig_3_7_error_forces.png`` (tracking error, u1, u2 over time, one line per
bag; like thesis Fig. 3.7) and ``fig_3_8_force_spectra.png`` (amplitude spectra of u1 and u2;
like Fig. 3.8).

Topics, channels and codecs come from :mod:`hfd_control.contract`: reading a bag needs no rclpy
(a message the contract's codec does not take as is is decoded by
:func:`hfd_control.bag.reader.deserialize`).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hfd_control.bag.errors import BagError
from hfd_control.core.choices import PlantModel
from hfd_control.plant_kinds import of_bag
from hfd_control.runs.feed_drive import BagRun


def plot_runs(runs: list[BagRun], outdir: str | Path) -> list[Path]:
    """Write the Fig. 3.7- and Fig. 3.8-like PNGs of ``runs`` into ``outdir``; their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for run in runs:
        log = run.log
        axes[0].plot(log.t, (log.y_d - log.z[:, 1]) * 1e6, lw=0.6, label=run.label)
        axes[1].plot(log.t, log.u[:, 0], lw=0.6, label=run.label)
        axes[2].plot(log.t, log.u[:, 1], lw=0.6, label=run.label)
    for ax, ylabel in zip(axes, ('tracking error e [µm]', 'SD force u1 [N]',
                                 'LMD force u2 [N]')):
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('time t [s]')
    fig.suptitle('Tracking error and drive forces (cf. thesis Fig. 3.7)')
    fig.tight_layout()
    fig37 = outdir / 'fig_3_7_error_forces.png'
    fig.savefig(fig37, dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for run in runs:
        dt = run.scenario.dt
        n = len(run.log.t)
        freq = np.fft.rfftfreq(n, dt)[1:]
        for ax, col in zip(axes, (0, 1)):
            amp = 2.0 / n * np.abs(np.fft.rfft(run.log.u[:, col]))[1:]
            ax.loglog(freq, amp, lw=0.6, label=run.label)
    for ax, ylabel in zip(axes, ('|U1(f)| [N]', '|U2(f)| [N]')):
        ax.set_ylabel(ylabel)
        ax.grid(True, which='both', lw=0.3)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('frequency f [Hz]')
    fig.suptitle('Amplitude spectra of the drive forces (cf. thesis Fig. 3.8)')
    fig.tight_layout()
    fig38 = outdir / 'fig_3_8_force_spectra.png'
    fig.savefig(fig38, dpi=120)
    plt.close(fig)
    return [fig37, fig38]


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def main(argv: list[str] | None = None) -> int:
    """Command line (see module doc); exit 1 on an unreadable bag."""
    parser = argparse.ArgumentParser(prog='python -m hfd_control.analyze',
                                     description='Metrics and figures of runs from their bags.')
    parser.add_argument('bags', nargs='+', help='bag directories (or .mcap files)')
    parser.add_argument('--json', action='store_true',
                        help='print the metrics as JSON (an object for one bag, else a list)')
    parser.add_argument('--plot', metavar='DIR', help='write the PNG figures into DIR')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    runs, results, lti = [], [], []
    for bag in args.bags:
        try:
            kind = of_bag(bag)             # the plant kind named by the bag's run description
            run, res = kind.read_back(bag, not args.no_progress)
        except (BagError, OSError) as exc:
            print(f'{bag}: {exc}', file=sys.stderr)
            return 1
        if kind.kind == PlantModel.LTI:    # a generic LTI plant (thesis §4.4): Table 4.1
            results.append(res)
            lti.append((bag, res))
            continue
        runs.append(run)
        results.append({k: _json_value(v) for k, v in res.items()})
    if args.json:
        print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
    else:
        for bag, res in lti:
            print(f'{bag}: {res["scenario"]} (lti), {res["allocator"]}, {res["steps"]} samples '
                  f'at {1 / res["dt_s"]:g} Hz, {sum(res["messages"].values())} messages')
            print(f'  max|Δy| {res["max_dy"]:.3g} (vs the offline run without allocation), '
                  f'P̄_total {res["P_bar_total_W"]:.4g} W, '
                  + ', '.join(f'P{i + 1} {p:.4g} W' for i, p in enumerate(res['P_W']))
                  + f', P_total {res["P_total_W"]:.4g} W (steady state)')
        for run, res in zip(runs, results):
            print(f'{run.path}: {run.label}, {res["steps"]} samples at {res["rate_hz"]:g} Hz, '
                  f'seed {res["seed"]}')
            print(f'  max err {res["max_err_um"]:.4g} um, RMS err {res["rms_err_um"]:.4g} um, '
                  f'P1 {res["P1_W"]:.4g} W, P2 {res["P2_W"]:.4g} W, '
                  f'P_total {res["P_total_W"]:.4g} W, P_opt {res["P_opt_W"]:.4g} W')
    if args.plot and lti:
        print('--plot: the figures are of the feed drive; lti bags are not plotted '
              '(python -m hfd_control.mimo --plot draws Fig. 4.3-4.5)', file=sys.stderr)
    if args.plot and runs:
        for path in plot_runs(runs, args.plot):
            print(f'wrote {path}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
