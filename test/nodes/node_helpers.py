"""Helpers of the node tests (a plain module: conftest names clash across test dirs)."""
import itertools
import os
import time
from typing import Callable

#: Domain IDs 20..59 (the bag tests use 60..99), offset by the pid so that concurrent test runs
#: on one machine rarely share a domain.
_DOMAINS = itertools.count()


def next_domain() -> int:
    """A ROS domain ID for the next test."""
    return 20 + (os.getpid() * 7 + next(_DOMAINS)) % 40


def spin_until(executor, done: Callable[[], bool], timeout_s: float, step_s: float = 0.02) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout_s`` [s] (wall) have passed.

    ``spin_for``, not ``spin_once``: see :func:`hfd_control.nodes.base.spin_for`.
    """
    from hfd_control.nodes.base import spin_for
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            return False
        spin_for(executor, step_s)
    return True


def short_scenario(allocator: str = 'pb', duration_s: float = 0.05):
    """The reference scenario cut to ``duration_s`` [s] (the tests stay fast)."""
    from hfd_control.core.scenario import load_scenario
    return load_scenario(allocator=allocator, duration_s=duration_s)
