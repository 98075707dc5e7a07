"""A node started alone says what it is and what it waits for (issue 19), as a real process.

``python -m hfd_control.nodes.allocator`` with nobody else on its ROS domain must print, within
5 s of its start (the issue's bound), an INFO line naming every topic it waits for, and repeat
it while it waits (:data:`hfd_control.nodes.base.WAIT_LOG_PERIOD_S` = 3 s).
"""
import os
import selectors
import signal
import subprocess
import sys
import time

from ros_support import next_domain

from hfd_control.nodes import messages as m
from hfd_control.nodes.base import WAIT_LOG_PERIOD_S

#: issue 19: "within 5 s an INFO line naming the topics it waits for"
FIRST_LINE_S = 5.0


def _lines_until(proc, deadline: float, want) -> list:
    """Lines of ``proc``'s stderr until ``want(lines)`` or the monotonic ``deadline``."""
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    lines, buf = [], b''
    while time.monotonic() < deadline and not want(lines):
        if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
            break
        chunk = os.read(proc.stderr.fileno(), 4096)
        if not chunk:
            break
        buf += chunk
        *done, buf = buf.split(b'\n')
        lines += [(time.monotonic(), x.decode(errors='replace')) for x in done]
    return lines


def allocator_alone(params: list, seconds: float, want) -> tuple:
    """Start ``python -m hfd_control.nodes.allocator --ros-args -p <params>`` alone on its own
    domain; return ``(t0, lines)``: its stderr lines until ``want(lines)`` or ``seconds`` after
    the start, then SIGINT (a bounded wait, then SIGKILL)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    args = [a for p in params for a in ('-p', p)]
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, '-m', 'hfd_control.nodes.allocator', '--ros-args',
                             *args], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env)
    try:
        lines = _lines_until(proc, t0 + seconds, want)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    return t0, lines


def test_allocator_alone_names_what_it_waits_for():
    topics = (m.TOPIC_NOMINAL_FORCE, m.TOPIC_FORCE_CMD, m.TOPIC_ALLOCATION_APPLIED,
              m.TOPIC_JOINT_STATES)

    def waits(lines):
        return [t for t, x in lines if '[INFO]' in x and 'waiting for' in x]
    t0, lines = allocator_alone(['allocator:=optimal'], FIRST_LINE_S + WAIT_LOG_PERIOD_S + 5.0,
                                lambda ls: len(waits(ls)) >= 2)
    text = '\n'.join(x for _, x in lines)
    what = [x for _, x in lines if '[INFO]' in x and 'allocator optimal' in x]
    assert what and 'agnostic' in what[0] and '10000 Hz' in what[0], text
    first = [(t, x) for t, x in lines if '[INFO]' in x and 'waiting for' in x]
    assert first, text
    assert first[0][0] - t0 <= FIRST_LINE_S, (first[0][0] - t0, text)
    for topic in topics:
        assert topic in first[0][1], (topic, first[0][1])
    # repeated while it waits, one period later (±1.5 s of scheduling on a loaded machine)
    assert len(first) >= 2, text
    gap = first[1][0] - first[0][0]
    assert abs(gap - WAIT_LOG_PERIOD_S) < 1.5, (gap, text)
