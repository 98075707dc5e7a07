"""Benchmark: the causal limit on each run's own nominal loop (hfd_control/core/causal_limit.py,
docs/optimal_allocator_agnostic.md "Figures").

Reference cut, 10 kHz, raw limit 444 N / 1000 N, seed 0. For each controller (the Table 3.1
PID, the Ch. 2 state feedbacks ``full``, ``ee_direct``, ``ee_indirect`` — a design each,
~30 s —, the held-out PID ``pid2``, the example foreign law ``split``,
``hfd_control.nodes.examples.foreign_controller.SplitLoop``, and on request ``neo_full``, the
NEO feedforward of eq. 2.26 with ``full``) it runs ``optimal`` (agnostic),
PB, SMB and none, and prints P_total of each; of the optimal run: P_causal on the run's loop
(what ``hfd_sim.run`` reports now, and which loop: model / identified), P_causal on the
Table 3.1 loop (what it reported before), P_causal on the loop identified from the log (a
cross-check for the controllers with a model), P_opt, the ratio P_total / P_causal (issue 19:
<= 2), the max tracking error relative to none's (<= 1e-3) and raw |u1| (<= 444 N).
Figures, not assertions.

Run: ``.venv/bin/python test/bench/bench_causal_loop.py [pid full ee_direct ee_indirect pid2
split neo_full]``
"""
import sys

from hfd_control.core.causal_limit import causal_limit, run_nominal_loop
from hfd_control.core.nominal import NominalController
from hfd_control.core.nominal_loop import NominalLoop
from hfd_control.core.simulation import LOOP_INFO_LAG, loop_metrics, run_loop

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from bench_agnostic import CONTROLLERS, build_loop  # noqa: E402


class _NoModel:
    """A controller block with no state-space form: forces the identification."""


def run(controller: str, allocator: str):
    sc, loop = build_loop(controller, allocator)
    log = run_loop(loop)
    return sc, loop, log, loop_metrics(loop, log, None)


def main(argv):
    print(f'{"controller":11s} {"optimal":>8s} {"PB":>7s} {"SMB":>7s} {"none":>7s} '
          f'{"P_caus":>7s} {"old":>7s} {"ident.":>7s} {"P_opt":>7s} {"xP_caus":>7s} '
          f'{"(old)":>6s} {"err rel":>8s} {"raw u1":>7s}  loop')
    for c in argv or CONTROLLERS:
        runs = {a: run(c, a) for a in ('optimal', 'pb', 'smb', 'none')}
        sc, loop, log, o = runs['optimal']
        none = runs['none'][3]
        table31 = NominalLoop.build(loop.plant.model,
                                    NominalController(sc.plant, sc.controller, sc.dt))
        old = causal_limit(sc, log.u0, log.d, loop.plant, info_lag=LOOP_INFO_LAG,
                           loop=table31)['P_causal_W']
        found = run_nominal_loop(sc, log.u0, log.u, log.z, loop.plant, _NoModel())
        ident = float('nan') if found.loop is None else causal_limit(
            sc, log.u0, log.d, loop.plant, info_lag=LOOP_INFO_LAG, loop=found.loop)['P_causal_W']
        rel = abs(o['max_err_um'] - none['max_err_um']) / none['max_err_um']
        pc = o['P_causal_W']
        print(f'{c:11s} {o["P_total_W"]:8.4f} {runs["pb"][3]["P_total_W"]:7.3f} '
              f'{runs["smb"][3]["P_total_W"]:7.3f} {none["P_total_W"]:7.3f} '
              f'{pc:7.4f} {old:7.4f} {ident:7.4f} {o["P_opt_W"]:7.4f} '
              f'{o["P_total_W"] / pc:7.2f} {o["P_total_W"] / old:6.2f} {rel:8.1e} '
              f'{o["max_raw_force_N"][0]:7.1f}  {o["P_causal_loop"]}', flush=True)


if __name__ == '__main__':
    main(sys.argv[1:])
