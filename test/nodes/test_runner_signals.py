"""SIGTERM/SIGINT to ``python -m hfd_sim.run --backend ros`` (issue 13, item 5), no launch.

Before: SIGTERM to ``--processes`` left the five node processes running, orphaned; SIGINT printed
a traceback; ``--record`` on SIGTERM left an unindexed, unreadable bag. Now every child is stopped
(SIGINT, 5 s bounded wait, then SIGKILL), the bag is finished, and the runner prints one line and
exits with 128 + the signal number.
"""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from hfd_control.bag.reader import BagReader
from ros_support import next_domain

REPO = Path(__file__).resolve().parents[2]


def children(pid):
    """Pids whose parent is ``pid`` (from /proc)."""
    out = []
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                fields = (d / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def alive(pid):
    """Running (not gone, not a zombie)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


def start_runner(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    return subprocess.Popen([sys.executable, '-m', 'hfd_sim.run', '--backend', 'ros',
                             '--allocator', 'none', '--domain-id', str(next_domain('nodes')),
                             *args], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for(cond, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def finish(proc, sig):
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=30.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f'runner did not stop within 30 s of {sig!r}:\n{err}')
    return time.monotonic() - t0, out, err


def own_lines(err):
    """stderr without the ROS log lines ([INFO] ...) of the recorder."""
    return [x for x in err.strip().splitlines() if not x.startswith('[')]


def test_sigterm_to_processes_stops_every_node_and_finishes_the_bag(tmp_path):
    bag = tmp_path / 'bag'
    proc = start_runner('--processes', '--duration', '5.0', '--record', str(bag))
    try:
        wait_for(lambda: len(children(proc.pid)) >= 5, 60.0, 'five node processes')
        kids = children(proc.pid)
        wait_for(lambda: (bag / 'bag_0.mcap').is_file()
                 and (bag / 'bag_0.mcap').stat().st_size > 20_000, 90.0, 'samples recorded')
    except BaseException:
        proc.kill()
        raise
    t_sig = time.monotonic()
    took, _, err = finish(proc, signal.SIGTERM)
    lines = own_lines(err)
    print(f'\nSIGTERM -> runner exit in {took:.2f} s; {lines[-1]}')
    assert proc.returncode == 128 + signal.SIGTERM
    assert 'Traceback' not in err
    assert len(lines) == 1 and lines[0].startswith('stopped by SIGTERM'), err
    assert 'every node process stopped' in lines[0]
    while time.monotonic() < t_sig + 10.0 and any(alive(k) for k in kids):
        time.sleep(0.2)
    assert not [k for k in kids if alive(k)], 'node processes alive 10 s after SIGTERM'
    with BagReader(bag) as reader:             # indexed: the summary exists
        n = reader.message_count()
        audit = reader.audit()
    assert n > 0 and f'{n} messages, indexed' in lines[0]
    assert all(a.lost == 0 for a in audit.values()), audit


def test_sigint_in_process_prints_one_line_and_finishes_the_bag(tmp_path):
    bag = tmp_path / 'bag'
    proc = start_runner('--record', str(bag))
    try:
        wait_for(lambda: (bag / 'bag_0.mcap').is_file()
                 and (bag / 'bag_0.mcap').stat().st_size > 200_000, 90.0, 'samples recorded')
    except BaseException:
        proc.kill()
        raise
    took, _, err = finish(proc, signal.SIGINT)
    lines = own_lines(err)
    print(f'\nSIGINT -> runner exit in {took:.2f} s; {lines[-1]}')
    assert proc.returncode == 128 + signal.SIGINT
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err
    assert len(lines) == 1 and lines[0].startswith('stopped by SIGINT'), err
    with BagReader(bag) as reader:
        counts = reader.message_counts()
        audit = reader.audit()
    assert counts['/hfd/force_cmd'] > 0
    assert all(a.lost == 0 for a in audit.values()), audit


def test_sigterm_offline_run_is_one_line():
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    proc = subprocess.Popen([sys.executable, '-m', 'hfd_sim.run', '--allocator', 'none',
                             '--duration', '120'], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # the estimate line is printed once the handlers are installed (a fixed sleep raced the
    # imports, 3.8-5.4 s on the loaded test machine); then the loop runs
    first = []
    reader = threading.Thread(target=lambda: first.append(proc.stderr.readline()), daemon=True)
    reader.start()
    reader.join(timeout=60.0)
    if not first:
        proc.kill()
        raise AssertionError('no estimate line from the runner within 60 s')
    time.sleep(0.5)
    took, out, rest = finish(proc, signal.SIGTERM)
    err = first[0] + rest
    print(f'\nSIGTERM offline -> exit in {took:.2f} s; {err.strip()}')
    assert proc.returncode == 128 + signal.SIGTERM and out == ''
    lines = err.strip().splitlines()
    assert lines[-1].startswith('stopped by SIGTERM') and 'Traceback' not in err
    # the memory/time estimate of a long run comes first, then the one line of the signal
    assert lines[0].startswith('no allocator, raw≤444: 1,200,000 samples'), err
    assert len(lines) == 2, err


def test_sigkill_to_processes_runner_takes_the_nodes_along():
    """SIGKILL cannot be handled by the runner; the nodes, started through hfd_sim.child, get
    SIGTERM from the kernel when it dies (PR_SET_PDEATHSIG)."""
    proc = start_runner('--processes', '--duration', '5.0')
    try:
        wait_for(lambda: len(children(proc.pid)) >= 5, 60.0, 'five node processes')
        kids = children(proc.pid)
        time.sleep(2.0)                          # the nodes are up (rclpy initialised)
    finally:
        proc.kill()
        proc.communicate(timeout=10.0)
    t0 = time.monotonic()
    while time.monotonic() < t0 + 10.0 and any(alive(k) for k in kids):
        time.sleep(0.1)
    left = [k for k in kids if alive(k)]
    print(f'\nSIGKILL to the runner: {len(kids) - len(left)} of {len(kids)} nodes gone after '
          f'{time.monotonic() - t0:.2f} s')
    assert not left, 'node processes alive 10 s after the runner was killed'
