"""Benchmark: what the agnostic allocator's fit delay D costs (docs/optimal_allocator_agnostic.md).

A controller fit started at sample k takes effect at k + D, D = round(controller_fit_delay_s /
dt) (at least 1; 1 = the behaviour before the delay). For each rate preset and delay it prints
the reference cut's P_total (offline, seed 0, raw limit on), its ratio to P_opt (the 1 kHz and
2 kHz presets: <= 3x, issue 19), the tracking error and the controller switches. Figures, not
assertions.

Run: ``.venv/bin/python test/bench/bench_fit_delay.py [--rates 10000 2000 1000]
[--delays 0 0.002 0.005 0.01 0.02 0.05] [--controller pid|full|ee_direct|ee_indirect]``
(delay 0 = one sample; a Ch. 2 controller takes a state-feedback design, ~30 s).
"""
import argparse
import dataclasses

from hfd_control.core.metrics import compute_metrics
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import offline_loop, run_loop
from hfd_sim.run import preset_scenario


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rates', type=float, nargs='+', default=[10000.0, 2000.0, 1000.0])
    ap.add_argument('--delays', type=float, nargs='+',
                    default=[0.0, 0.002, 0.005, 0.01, 0.02, 0.05])
    ap.add_argument('--controller', default='pid',
                    choices=['pid', 'full', 'ee_direct', 'ee_indirect'])
    a = ap.parse_args()
    for rate in a.rates:
        sc0 = load_scenario(preset_scenario(rate), allocator='optimal')
        if a.controller != 'pid':
            from hfd_control.core.nominal_ch2 import with_controller
            sc0 = with_controller(sc0, a.controller)
        for delay in a.delays:
            sc = sc0.replace(optimal=dataclasses.replace(
                sc0.optimal, controller_fit_delay_s=max(delay, 1e-12)))
            loop = offline_loop(sc)
            log = run_loop(loop)
            m = compute_metrics(sc, log.t, log.y_d, log.z[:, 1], log.u, plant=loop.plant)
            al = loop.allocator
            print(f'{a.controller} {rate:6g} Hz  delay {delay * 1e3:5.1f} ms  '
                  f'D {al.fit_delay:4d}  P_total {m["P_total_W"]:.4f} W  '
                  f'x P_opt {m["P_total_W"] / m["P_opt_W"]:.3f}  '
                  f'max err {m["max_err_um"]:.4f} um  raw u1 {m["max_raw_force_N"][0]:.1f} N  '
                  f'switches {al.controller_switches}', flush=True)


if __name__ == '__main__':
    main()
