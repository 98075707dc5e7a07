"""What the optimal allocator's plan source is worth (``allocator.optimal.plan``,
docs/allocator_node.md): offline runs, seed 0, raw limit on (444 N / 1000 N), agnostic forecast.

Per case (the reference cut at 10 kHz, the 1 kHz preset, the held-out tooth-pass cut, the
Ch. 2 ``full`` controller, and the held-out move ``config/scenarios/move_held_out.yaml``) one row
per plan source: ``scenario``, ``topic`` (the trajectory's plan, as /hfd/plan gives it),
``hold`` with each extrapolation order (0 held, 1 constant velocity, 2 constant acceleration),
and no allocator for the tracking reference. For the held-out move one more row: the allocator
previewing the *reference scenario's* move while the table follows the held-out one (what
``plan: scenario`` gives a graph whose trajectory generator is not ours).

Columns: P_total [W], × P_causal, × P_opt, max / RMS tracking error relative to no allocator,
raw max |u1| [N], raw clamped samples. ``CASES=ref,full`` and ``PLANS=scenario,hold2`` select.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python test/bench/bench_plan_source.py
"""
import dataclasses
import os
import sys
import time

from hfd_control.core.factory import build_allocator, build_loop
from hfd_control.core.nominal_ch2 import with_controller
from hfd_control.core.sample_order import run_loop
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics
from hfd_sim.run import preset_scenario

CASES = {
    'ref': lambda: load_scenario(allocator='optimal'),
    'rate1000': lambda: load_scenario(path=preset_scenario(1000.0), allocator='optimal'),
    'tooth_pass': lambda: load_scenario(path='config/scenarios/cut_tooth_pass.yaml',
                                        allocator='optimal'),
    'full': lambda: with_controller(load_scenario(allocator='optimal'), 'full'),
    'move': lambda: load_scenario(path='config/scenarios/move_held_out.yaml',
                                  allocator='optimal'),
}
PLANS = ('none', 'scenario', 'topic', 'hold0', 'hold1', 'hold2', 'wrong')


def _scenario(sc, plan: str):
    if plan == 'none':
        return sc.replace(allocator='none')
    if plan.startswith('hold'):
        return sc.replace(optimal=dataclasses.replace(sc.optimal, plan='hold',
                                                      hold_order=int(plan[4:])))
    return sc.replace(optimal=dataclasses.replace(sc.optimal, plan='scenario' if plan == 'wrong'
                                                  else plan))


def run(sc, plan: str):
    """The metrics of ``sc`` with plan source ``plan`` (``wrong``: the allocator previews the
    reference scenario's move)."""
    loop = build_loop(_scenario(sc, plan))
    if plan == 'wrong':
        other = loop.scenario.replace(trajectory=load_scenario().trajectory)
        loop.allocator = build_allocator(other, loop.model, loop.null_map)[0]
    loop.build()
    return loop_metrics(loop, run_loop(loop), None)


def main() -> int:
    cases = os.environ.get('CASES', ','.join(CASES)).split(',')
    plans = os.environ.get('PLANS', ','.join(PLANS)).split(',')
    print(f'{"case":11s} {"plan":9s} {"P_total W":>10s} {"xP_causal":>9s} {"xP_opt":>7s} '
          f'{"max err rel":>11s} {"rms err rel":>11s} {"raw u1 N":>8s} {"clamped":>7s} {"s":>5s}')
    for case in cases:
        sc = CASES[case]()
        none = None
        for plan in plans:
            if plan == 'wrong' and case != 'move':
                continue
            t0 = time.perf_counter()
            m = run(sc, plan)
            if plan == 'none':
                none = m
            rel = ('' if none is None else
                   f'{abs(m["max_err_um"] / none["max_err_um"] - 1):11.1e} '
                   f'{abs(m["rms_err_um"] / none["rms_err_um"] - 1):11.1e}')
            print(f'{case:11s} {plan:9s} {m["P_total_W"]:10.5f} '
                  f'{m["P_total_W"] / m["P_causal_W"]:9.3f} {m["P_total_W"] / m["P_opt_W"]:7.2f} '
                  f'{rel:23s} {m["max_raw_force_N"][0]:8.1f} {m["raw_clamped_samples"]:7d} '
                  f'{time.perf_counter() - t0:5.0f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
