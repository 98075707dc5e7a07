"""Behaviour baseline of issue 20: every headline output of the package, as JSON, and a compare.

``python test/bench/baseline.py --out FILE``        run every case, write their outputs to FILE
``python test/bench/baseline.py --compare FILE``    run every case, compare with FILE (1e-9 rel.)
``python test/bench/baseline.py --compare A --against B``   compare two saved files, run nothing

The cases (each a CLI of the package, run in a child process with this interpreter):

* ``hfd_sim.run --json``: the default rows (Table 3.2 and the machine rows);
* ``hfd_sim.run --allocator {pb,optimal,smb} --json`` on each ``config/scenarios/cut_*.yaml``;
* ``hfd_sim.run --allocator optimal --rate 1000 --json`` (config/scenarios/cia402_1khz.yaml);
* ``hfd_sim.run --backend ros --allocator optimal --json`` (the in-process graph, 5.62 s);
* ``hfd_control.mimo --json`` on thesis_4_4_step.yaml and thesis_4_4_sine.yaml (§4.4);
* ``hfd_sim.run --scenario ... --json`` on the same two files (the lti plant through the runner);
* ``hfd_control.analyze --json`` of the committed reference bag ``bags/reference``.

Wall-clock figures (``wall_s``, ``rtf`` and any key naming wall or elapsed time) are dropped
before saving: they differ run to run. Numbers compare as equal when
``|a - b| <= 1e-9 * max(|a|, |b|)`` (exact for zero; NaN equals NaN); every other value exactly.
Prints ``ALL EQUAL`` or each difference (case, key path, saved, now) and exits 1 on any;
keys (and cases) added since the baseline are listed apart as 'added' and do not fail.
With ``HFD_TEST_DOMAIN_SLOT=s`` set, the ROS case runs on domain ``80 + s``, outside the test
suites' domains 20-79 (test/ros_support), so a baseline and a test run of one slot do not meet.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / 'config' / 'scenarios'
REL_TOL = 1e-9
#: keys whose values are wall-clock figures (dropped wherever they occur)
WALL_KEYS = {'wall_s', 'rtf', 'elapsed_s', 'wall_time_s', 'cpu_s'}


def cases() -> List[Tuple[str, List[str]]]:
    """(name, argv after ``python -m``) of every case, in run order."""
    out: List[Tuple[str, List[str]]] = [('run_default_rows', ['hfd_sim.run', '--json'])]
    for path in sorted(SCENARIOS.glob('cut_*.yaml')):
        for allocator in ('pb', 'optimal', 'smb'):
            out.append((f'run_{path.stem}_{allocator}',
                        ['hfd_sim.run', '--scenario', str(path), '--allocator', allocator,
                         '--json']))
    out.append(('run_optimal_1khz', ['hfd_sim.run', '--scenario',
                                     str(SCENARIOS / 'cia402_1khz.yaml'),
                                     '--allocator', 'optimal', '--json']))
    ros = ['hfd_sim.run', '--backend', 'ros', '--allocator', 'optimal', '--json']
    slot = os.environ.get('HFD_TEST_DOMAIN_SLOT', '')
    if slot.isdigit():
        ros += ['--domain-id', str(80 + int(slot))]
    out.append(('ros_inprocess_optimal', ros))
    for name in ('thesis_4_4_step', 'thesis_4_4_sine'):
        out.append((f'mimo_{name}', ['hfd_control.mimo', '--scenario',
                                     str(SCENARIOS / f'{name}.yaml'), '--json']))
    for name in ('thesis_4_4_step', 'thesis_4_4_sine'):    # the lti plant through the runner
        out.append((f'run_lti_{name}', ['hfd_sim.run', '--scenario',
                                        str(SCENARIOS / f'{name}.yaml'), '--json']))
    out.append(('analyze_reference_bag', ['hfd_control.analyze', str(ROOT / 'bags' / 'reference'),
                                          '--json', '--no-progress']))
    return out


def strip_wall(x: Any) -> Any:
    """``x`` without the wall-clock keys (recursively)."""
    if isinstance(x, dict):
        return {k: strip_wall(v) for k, v in x.items()
                if k not in WALL_KEYS and 'wall' not in k.lower()}
    if isinstance(x, list):
        return [strip_wall(v) for v in x]
    return x


def run_case(argv: List[str]) -> Tuple[Any, float]:
    """The parsed JSON stdout of ``python -m argv`` and its wall time [s]."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-m'] + argv, cwd=ROOT, capture_output=True,
                          text=True, timeout=1800)
    wall = time.monotonic() - t0
    if proc.returncode != 0:
        raise RuntimeError(f'{" ".join(argv)}: exit {proc.returncode}\n{proc.stderr[-2000:]}')
    return strip_wall(json.loads(proc.stdout)), wall


def _num_equal(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= REL_TOL * max(abs(a), abs(b))


def differences(saved: Any, now: Any, path: str = '',
                added: Optional[List[str]] = None) -> List[str]:
    """Every difference between ``saved`` and ``now`` as 'path: saved -> now'. With ``added``
    (a list), keys that ``now`` has and ``saved`` lacks go there ('path: value') instead: an
    addition since the baseline changes no value it holds."""
    if isinstance(saved, bool) or isinstance(now, bool):
        return [] if saved == now else [f'{path}: {saved!r} -> {now!r}']
    if isinstance(saved, (int, float)) and isinstance(now, (int, float)):
        return [] if _num_equal(float(saved), float(now)) else [f'{path}: {saved!r} -> {now!r}']
    if isinstance(saved, dict) and isinstance(now, dict):
        out = []
        for k in sorted(set(saved) | set(now)):
            if k not in now:
                out.append(f'{path}/{k}: missing now (saved {saved[k]!r})')
            elif k not in saved:
                if added is None:
                    out.append(f'{path}/{k}: new key ({now[k]!r})')
                else:
                    added.append(f'{path}/{k}: {now[k]!r}')
            else:
                out += differences(saved[k], now[k], f'{path}/{k}', added)
        return out
    if isinstance(saved, list) and isinstance(now, list):
        if len(saved) != len(now):
            return [f'{path}: length {len(saved)} -> {len(now)}']
        out = []
        for i, (a, b) in enumerate(zip(saved, now)):
            out += differences(a, b, f'{path}[{i}]', added)
        return out
    return [] if saved == now else [f'{path}: {saved!r} -> {now!r}']


def run_all(only: str = '') -> Dict[str, Any]:
    results: Dict[str, Any] = {}
    total = time.monotonic()
    for name, argv in cases():
        if only and only not in name:
            continue
        results[name], wall = run_case(argv)
        print(f'  {name}: {wall:.1f} s', file=sys.stderr)
    print(f'  all cases: {time.monotonic() - total:.1f} s wall', file=sys.stderr)
    return results


def compare(saved: Dict[str, Any], now: Dict[str, Any], partial: bool = False) -> int:
    """Print every difference (or ``ALL EQUAL``); 1 if any. ``partial``: cases not run now
    are skipped instead of reported. Keys and cases added since the baseline are listed
    under 'added' and do not fail the compare; a changed or removed value does."""
    diffs = [f'{name}: not run now' for name in saved if name not in now and not partial]
    added = [f'{name}: new case' for name in now if name not in saved]
    for name in saved:
        if name not in now:
            continue
        new: List[str] = []
        diffs += [f'{name}{d}' for d in differences(saved[name], now[name], added=new)]
        added += [f'{name}{a}' for a in new]
    for line in diffs:
        print(line)
    if added:
        print(f'added since the baseline ({len(added)}, not a difference):')
        for line in added:
            print(f'  {line}')
    if not diffs:
        print('ALL EQUAL' + (' (with additions)' if added else ''))
    return 1 if diffs else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--out', help='write the outputs (JSON) to this file')
    ap.add_argument('--compare', help='saved outputs to compare with')
    ap.add_argument('--against', help='with --compare: a second saved file instead of a run')
    ap.add_argument('--only', default='', help='run only the cases whose name contains this')
    args = ap.parse_args(argv)
    if not (args.out or args.compare):
        ap.error('give --out FILE and/or --compare FILE')
    if args.against:
        return compare(json.loads(Path(args.compare).read_text()),
                       json.loads(Path(args.against).read_text()))
    now = run_all(args.only)
    if args.out:
        Path(args.out).write_text(json.dumps(now, indent=1, sort_keys=True) + '\n')
    if args.compare:
        return compare(json.loads(Path(args.compare).read_text()), now, partial=bool(args.only))
    return 0


if __name__ == '__main__':
    sys.exit(main())
