"""Benchmark: start-up time of each node, constructed standalone from its parameters (issue 10).

Each case constructs ONE node (``Node(context=ctx, parameter_overrides=...)``, the scenario
``config/scenarios/thesis_table_3_2.yaml`` with ``allocator`` pb or optimal, saturation also with
``force_limit_N: 100``) on its own rclpy Context in a fresh Python process (no cache of an
earlier case helps it; the node's module is imported before the clock starts, the core modules
it imports on construction count), and prints the time to construct it [s]: what the node
builds of the core before it can take its first input.

Run: ``.venv/bin/python test/bench/bench_startup.py [--repeat N]`` — this tree's figures;
``--before DIR`` adds the figures of another checkout (its package root on ``PYTHONPATH``, e.g. a
``git worktree`` of an older commit) and the ratio after/before per node. Best of ``--repeat``
runs (default 2). Figures, not timed assertions: the machine is shared and noisy.
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

#: (label, node, allocator, force_limit_N, extra parameters)
CASES = [
    ('trajectory', 'trajectory', 'pb', 0.0, {}),
    ('controller', 'controller', 'pb', 0.0, {}),
    ('allocator', 'allocator', 'pb', 0.0, {}),
    ('saturation', 'saturation', 'pb', 0.0, {}),
    ('saturation ±100 N', 'saturation', 'pb', 100.0, {}),
    ('plant_sim', 'plant_sim', 'pb', 0.0, {}),
    ('cia402_driver (bus not opened; simulated drives are started beside it)',
     'cia402_driver', 'pb', 0.0, {'interface': 'virtual'}),
]
CASES += [(label, node, 'optimal', limit, extra) for label, node, _, limit, extra in CASES]

MODULES = {'trajectory': ('hfd_control.nodes.trajectory', 'TrajectoryNode'),
           'controller': ('hfd_control.nodes.controller', 'ControllerNode'),
           'allocator': ('hfd_control.nodes.allocator', 'AllocatorNode'),
           'saturation': ('hfd_control.nodes.saturation', 'SaturationNode'),
           'plant_sim': ('hfd_sim.plant_node', 'PlantSimNode'),
           'cia402_driver': ('hfd_control.nodes.cia402_driver', 'Cia402DriverNode')}

#: Domain of the constructed nodes (outside the test suites' 20..99; they are never spun).
DOMAIN = int(os.environ.get('HFD_BENCH_DOMAIN', str(100 + os.getpid() % 2)))


def construct(node: str, allocator: str, force_limit: float, extra: dict) -> float:
    """Time [s] to construct ``node`` on a fresh Context (this process; imports done first)."""
    import importlib

    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    import hfd_control
    module, cls_name = MODULES[node]
    cls = getattr(importlib.import_module(module), cls_name)
    scenario = Path(hfd_control.__file__).resolve().parents[1] / 'config' / 'scenarios' / \
        'thesis_table_3_2.yaml'
    values = {'scenario_file': str(scenario), 'allocator': allocator,
              'force_limit_N': force_limit, **extra}
    if extra.get('interface') == 'virtual':
        values['channel'] = f'hfd_bench_startup_{os.getpid()}'
    params = [Parameter(k, value=v) for k, v in values.items()]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    try:
        t0 = time.perf_counter()
        n = cls(context=ctx, parameter_overrides=params)
        wall = time.perf_counter() - t0
        n.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return wall


def measure(pythonpath: str, case, repeat: int) -> float:
    """Best of ``repeat`` fresh processes with ``PYTHONPATH=pythonpath`` [s]."""
    _, node, allocator, limit, extra = case
    env = dict(os.environ, PYTHONPATH=pythonpath, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    best = float('inf')
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, '--one', json.dumps(
            [node, allocator, limit, extra])], env=env, capture_output=True, text=True,
            timeout=600, cwd=pythonpath)
        if out.returncode != 0:
            raise RuntimeError(f'{case[0]} ({allocator}) under {pythonpath} failed:\n'
                               + out.stderr[-2000:])
        best = min(best, json.loads(out.stdout.strip().splitlines()[-1])['construct_s'])
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--before', metavar='DIR', help='checkout to compare with (package root)')
    ap.add_argument('--repeat', type=int, default=2, help='runs per case (best is printed)')
    ap.add_argument('--one', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        node, allocator, limit, extra = json.loads(args.one)
        print(json.dumps({'construct_s': construct(node, allocator, limit, extra)}))
        return 0
    here = str(Path(__file__).resolve().parents[2])
    trees = ([('before', str(Path(args.before).resolve()))] if args.before else []) + \
        [('after' if args.before else 'this tree', here)]
    head = f'{"node":42s} {"allocator":9s}' + ''.join(f' {name + " [s]":>14s}'
                                                      for name, _ in trees)
    print(f'start-up (construct one node from its parameters), best of {args.repeat}, '
          f'{", ".join(f"{n}: {p}" for n, p in trees)}\n' + head
          + (f' {"after/before":>13s}' if args.before else ''), flush=True)
    for case in CASES:
        times = [measure(path, case, args.repeat) for _, path in trees]
        line = f'{case[0]:42s} {case[2]:9s}' + ''.join(f' {t:14.3f}' for t in times)
        if args.before:
            line += f' {times[1] / times[0]:13.3f}'
        print(line, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
