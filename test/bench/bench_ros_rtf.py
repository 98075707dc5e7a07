"""Benchmark: the lock-step ROS graph on the full reference scenario (5.62 s, 56,200 samples).

Prints ``rtf`` (simulated s per wall s) in one process (EventsExecutor) and with one process per
node, and the differences to the offline core (issue 3: P_total_W within 1e-9 relative, errors
within 1e-6 µm; the graph is in fact bit-identical). Figures, not timed assertions: the machine
is shared and noisy.

Run: ``.venv/bin/python test/bench/bench_ros_rtf.py [--processes-all]``
(or ``.venv/bin/python -m pytest -s test/bench/bench_ros_rtf.py``).
Goal: in-process rtf >= 0.5 (>= 1 desired).
"""
import os
import sys

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline
from hfd_sim.graph import run_inprocess, run_processes

#: Private domain (100 or 101, outside the test suites' 20..99) so that another graph running on
#: this machine does not cross-talk (the nodes would drop its messages, and the run would stall).
DOMAIN = 100 + os.getpid() % 2


def compare(allocator: str, processes: bool) -> dict:
    sc = load_scenario(allocator=allocator)
    off = run_offline(sc).metrics
    out = (run_processes(sc, domain_id=DOMAIN, timeout_s=1800.0) if processes
           else run_inprocess(sc, domain_id=DOMAIN))
    d_p = abs(out['P_total_W'] - off['P_total_W']) / abs(off['P_total_W'])
    d_max = abs(out['max_err_um'] - off['max_err_um'])
    d_rms = abs(out['rms_err_um'] - off['rms_err_um'])
    ok = d_p <= 1e-9 and d_max <= 1e-6 and d_rms <= 1e-6
    same = all(out[k] == off[k] for k in off if k not in ('wall_s',))
    mode = 'processes ' if processes else 'in-process'
    print(f'{mode} {allocator:4s}: {out["steps"]} samples, wall {out["wall_s"]:7.2f} s, '
          f'rtf {out["rtf"]:.3f}, P_total {out["P_total_W"]:.6f} W '
          f'(offline {off["P_total_W"]:.6f}), |dP|/P {d_p:.1e}, dmax {d_max:.1e} µm, '
          f'drms {d_rms:.1e} µm, {"within tolerance" if ok else "OUT OF TOLERANCE"}'
          f'{", bit-identical metrics" if same else ""}', flush=True)
    return {'rtf': out['rtf'], 'ok': ok}


def test_ros_rtf():
    for allocator in ('none', 'smb', 'pb'):
        assert compare(allocator, processes=False)['ok']
    assert compare('pb', processes=True)['ok']


if __name__ == '__main__':
    for alloc in ('none', 'smb', 'pb'):
        compare(alloc, processes=False)
    for alloc in (('none', 'smb', 'pb') if '--processes-all' in sys.argv else ('pb',)):
        compare(alloc, processes=True)
