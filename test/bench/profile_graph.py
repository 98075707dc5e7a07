"""Profile the lock-step graph with py-spy: where the CPU of a sample goes.

Starts ``python -m hfd_sim.run --backend ros ...`` (the arguments after ``--``), attaches
``py-spy record`` to it once the run is under way (``--delay`` s: building the blocks and the
saturation calibration come first) for ``--seconds`` s, and prints the functions with the
largest share of the samples taken inside the run (self time, then inclusive), plus three shares:
the rclpy/DDS layer (``rclpy/`` frames and the executor's native spin), the bag recorder
(``bag/`` frames) and the control core (``hfd_control/core/``). py-spy samples Python frames;
time in native code is charged to the Python frame that called it.

(py-spy launching the run itself, ``py-spy record -- python ...``, lost most samples to errors
here with the intra-process hand-off; attaching to the running process does not.)

Run: ``.venv/bin/python test/bench/profile_graph.py [--delay S] [--seconds S] [--top N]
[--raw FILE] -- --allocator pb --duration 3 [--record DIR] [--handoff dds]``, or
``... profile_graph.py --summarise RAW [TOP]`` for a raw file recorded before.
"""
import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

#: A frame inside the run: the in-process runner's spin (both hand-offs pass through it).
RUN_FRAME = '_spin_until_finished'


def summarise(raw_path: str, top: int) -> str:
    self_count, incl = collections.Counter(), collections.Counter()
    shares = collections.Counter()
    total = 0
    with open(raw_path) as f:
        for line in f:
            stack, _, count = line.rstrip().rpartition(' ')
            frames = stack.split(';')
            idx = [i for i, fr in enumerate(frames) if RUN_FRAME in fr]
            if not idx:
                continue
            frames = frames[idx[0]:]
            n = int(count)
            total += n
            names = [re.sub(r' \(/.*?([^/]+/[^/]+\.py):\d+\)', r' (\1)', fr) for fr in frames]
            names = [re.sub(r':\d+\)$', ')', fr) for fr in names]
            self_count[names[-1]] += n
            for name in set(names):
                incl[name] += n
            leaf = frames[-1]
            if 'rclpy/' in leaf or len(frames) == 1:
                shares['rclpy / DDS / executor'] += n
            if any('/bag/' in fr or 'mcap/' in fr or 'zstandard' in fr for fr in frames):
                shares['bag recorder'] += n
            if 'hfd_control/core/' in leaf:
                shares['control core (self)'] += n
    if not total:
        return 'no samples inside the run (delay too long, or the run too short)'
    out = [f'{total} samples inside the run']
    out += [f'  {100 * c / total:5.1f} %  {k}' for k, c in shares.most_common()]
    out.append('--- self')
    out += [f'  {100 * c / total:5.1f} %  {k}' for k, c in self_count.most_common(top)]
    out.append('--- inclusive')
    out += [f'  {100 * c / total:5.1f} %  {k}' for k, c in incl.most_common(top)]
    return '\n'.join(out)


def main() -> int:
    argv = sys.argv[1:]
    if argv[:1] == ['--summarise']:          # an existing raw file: --summarise FILE [TOP]
        print(summarise(argv[1], int(argv[2]) if len(argv) > 2 else 25))
        return 0
    default_run = ['--allocator', 'pb', '--duration', '3']
    run_args = argv[argv.index('--') + 1:] if '--' in argv else default_run
    own = argv[:argv.index('--')] if '--' in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--delay', type=float, default=5.0, help='wait before attaching [s]')
    ap.add_argument('--seconds', type=float, default=4.0, help='sampling time [s]')
    ap.add_argument('--top', type=int, default=25)
    ap.add_argument('--raw', help='keep py-spy\'s raw (collapsed stacks) output here')
    args = ap.parse_args(own)
    spy = shutil.which('py-spy', path=os.path.dirname(sys.executable)) or shutil.which('py-spy')
    if spy is None:
        print('py-spy not found: pip install -r requirements.txt', file=sys.stderr)
        return 2
    if args.raw:
        raw = args.raw
    else:
        with tempfile.NamedTemporaryFile(suffix='.txt', prefix='hfd_pyspy_', delete=False) as f:
            raw = f.name
    child = subprocess.Popen([sys.executable, '-m', 'hfd_sim.run', '--backend', 'ros',
                              '--json'] + run_args, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        time.sleep(args.delay)
        subprocess.run([spy, 'record', '-r', '200', '-d', str(int(args.seconds)), '-f', 'raw',
                        '-o', raw, '--pid', str(child.pid)], check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=args.seconds + 30)
    finally:
        try:
            child.wait(timeout=600)
        except subprocess.TimeoutExpired:
            child.kill()
    print(f'python -m hfd_sim.run --backend ros {" ".join(run_args)}')
    print(summarise(raw, args.top))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
