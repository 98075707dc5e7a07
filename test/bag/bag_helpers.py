"""Helpers shared by the bag tests (a plain module: conftest names clash across test dirs)."""
import itertools
import os
import time
from typing import Callable

#: Domain IDs 60..99 (inside 0..101, the range safe for Fast DDS ports on Linux), offset by the
#: pid so that concurrent test runs on one machine rarely share a domain.
_DOMAINS = itertools.count()


def next_domain() -> int:
    """A ROS domain ID for the next test."""
    return 60 + (os.getpid() * 7 + next(_DOMAINS)) % 40


def spin_until(executor, done: Callable[[], bool], timeout_s: float, step_s: float = 0.01) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout_s`` [s] (wall) have passed."""
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step_s)
    return True
