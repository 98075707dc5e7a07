"""Design figures of the HFD's proxy-based allocator: ``python -m hfd_control.design
[--scenario FILE] [--json]``.

Prints β(0), β(j120π) [dB] (eq. 2.15), the zeros of G_ff (eq. 2.21), K_ff,min (eq. 2.28), the roots
of ψ (eq. 3.33), the two-mass mode [Hz], the worst R_β (eq. 2.19) and its frequency, the chosen
K_AL with the critical gain, and the roots of θ(s) (eq. 3.20).
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from hfd_control.core.allocator_design import design_pb
from hfd_control.core.errors import HfdError
from hfd_control.core.factory import check_design
from hfd_control.core.ratio import (beta_causal, efficiency_ratio, feedforward_zeros, kff_min,
                                    proxy_factors)
from hfd_control.core.scenario import load_scenario


def design_figures(sc) -> dict:
    p, m = sc.plant, sc.motors
    beta = beta_causal(p, m, np.array([0.0, 120 * np.pi]))
    w = 2 * np.pi * np.logspace(-1, 3, 40001)
    rb = efficiency_ratio(p, m, w)
    i = int(np.argmin(rb))
    d = design_pb(p, m, sc.pb)

    def cplx(zs):
        return [[float(z.real), float(z.imag)] for z in sorted(zs, key=lambda z: (z.real, z.imag))]

    return {
        'beta_dc_db': float(20 * np.log10(abs(beta[0]))),
        'beta_60hz_db': float(20 * np.log10(abs(beta[1]))),
        'gff_zeros': cplx(feedforward_zeros(p, m)),
        'kff_min': kff_min(p, m),
        'psi_roots': cplx(proxy_factors(p, m).psi_roots),
        'mode_hz': p.mode_hz(),
        'rbeta_min': float(rb[i]),
        'rbeta_min_hz': float(w[i] / (2 * np.pi)),
        'K_AL': d.k_al,
        'K_AL_critical': d.k_crit,
        'theta_roots': cplx(d.theta_roots),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m hfd_control.design', description=__doc__)
    ap.add_argument('--scenario', help='scenario YAML (default: thesis Table 3.2 scenario)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
        check_design(sc)
        fig = design_figures(sc)
    except HfdError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(fig))
        return 0
    thesis = {'beta_dc_db': '50.3', 'beta_60hz_db': '23.5', 'gff_zeros': '196 ± 314j (NMP)',
              'kff_min': '30.3', 'psi_roots': '-226 ± 204j', 'mode_hz': '41 (measured)',
              'rbeta_min': '0.85', 'rbeta_min_hz': '89', 'K_AL': '270 (unstable here)'}
    for key, value in fig.items():
        if isinstance(value, list):
            value = ', '.join(f'{re:.2f}{im:+.2f}j' for re, im in value)
        elif isinstance(value, float):
            value = f'{value:.4g}'
        print(f'{key:14s} {value:60s} thesis: {thesis.get(key, "-")}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
