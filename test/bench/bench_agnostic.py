"""Benchmark: the controller-agnostic optimal allocator with every nominal controller (issue 19).

Reference cut, 10 kHz, raw limit 444 N / 1000 N, seed 0. For the Table 3.1 PID, each Ch. 2 state
feedback (``--controller full|ee_direct|ee_indirect``; a design each, ~30 s), a PID with other
gains and the example foreign law (``hfd_control.nodes.examples.foreign_controller.SplitLoop``)
it prints P_total of ``optimal`` (forecast agnostic), PB, SMB and none, P_causal and P_opt of
the optimal run, the ratio to P_causal (issue: <= 2) and whether the agnostic allocator beats PB
and SMB, its max tracking error against none's (issue: equal to 1e-3 relative) and raw |u1|
(<= 444 N). Figures, not assertions.

Run: ``.venv/bin/python test/bench/bench_agnostic.py [pid full ee_direct ee_indirect pid2 split]``
"""
import dataclasses
import sys

from hfd_control.core.nominal import PidGains
from hfd_control.core.nominal_ch2 import with_controller
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics, offline_loop, run_loop
from hfd_control.nodes.examples.foreign_controller import SplitLoop

CONTROLLERS = ('pid', 'full', 'ee_direct', 'ee_indirect', 'pid2', 'split')
OTHER_PID = PidGains(kp=4.0e6, ki=2.0e6, kd=7.0e4, tf=2.0e-4)     # held out: not Table 3.1's


def build_loop(controller: str, allocator: str):
    """``(scenario, offline loop)`` of the reference cut with ``controller`` (one of
    :data:`CONTROLLERS`, or ``neo_full``: the NEO feedforward, eq. 2.26, with ``full``)."""
    sc = load_scenario(allocator=allocator)
    if controller == 'neo_full':
        sc = with_controller(sc.replace(nominal=dataclasses.replace(sc.nominal,
                                                                    feedforward='neo')), 'full')
    elif controller in ('full', 'ee_direct', 'ee_indirect'):
        sc = with_controller(sc, controller)
    elif controller == 'pid2':
        sc = sc.replace(controller=OTHER_PID)
    loop = offline_loop(sc)
    if controller == 'split':
        loop.controller = SplitLoop(sc.dt)
    return sc, loop


def run(controller: str, allocator: str):
    _, loop = build_loop(controller, allocator)
    return loop_metrics(loop, run_loop(loop), None)


def main(argv):
    print(f'{"controller":11s} {"optimal":>8s} {"PB":>7s} {"SMB":>7s} {"none":>7s} '
          f'{"P_caus":>7s} {"P_opt":>7s} {"xP_caus":>7s} {"err rel":>8s} {"raw u1":>7s}')
    for c in argv or CONTROLLERS:
        m = {a: run(c, a) for a in ('optimal', 'pb', 'smb', 'none')}
        o = m['optimal']
        rel = abs(o['max_err_um'] - m['none']['max_err_um']) / m['none']['max_err_um']
        print(f'{c:11s} {o["P_total_W"]:8.3f} {m["pb"]["P_total_W"]:7.3f} '
              f'{m["smb"]["P_total_W"]:7.3f} {m["none"]["P_total_W"]:7.3f} '
              f'{o["P_causal_W"]:7.4f} {o["P_opt_W"]:7.4f} '
              f'{o["P_total_W"] / o["P_causal_W"]:7.2f} {rel:8.1e} '
              f'{o["max_raw_force_N"][0]:7.1f}', flush=True)


if __name__ == '__main__':
    main(sys.argv[1:])
