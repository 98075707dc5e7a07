"""Shared support of the tests that start ROS nodes (a plain module, imported by name).

Every test gets its own ``rclpy`` Context on a private ROS domain; waits are bounded.
"""
import itertools
import os
import time
from typing import Callable, NamedTuple

#: Domain ID ranges per suite (inside 0..101, the range safe for Fast DDS ports on Linux),
#: offset by the pid so that concurrent test runs on one machine rarely share a domain.
DOMAIN_BASE = {'nodes': 20, 'cia402': 40, 'bag': 60}
DOMAIN_SPAN = 20
_DOMAINS = itertools.count()


#: ``HFD_TEST_DOMAIN_SLOT=s`` (0..4): this run uses only domains ``base + 4 s .. base + 4 s + 3``
#: of each suite, so up to five suites run at once on one machine without ever sharing one.
SLOT_ENV = 'HFD_TEST_DOMAIN_SLOT'
SLOT_WIDTH = 4


def next_domain(suite: str = 'nodes') -> int:
    """A ROS domain ID for the next test of ``suite`` (nodes, cia402, bag)."""
    slot = os.environ.get(SLOT_ENV, '')
    if slot:
        if not slot.isdigit() or int(slot) >= DOMAIN_SPAN // SLOT_WIDTH:
            raise ValueError(f'{SLOT_ENV}={slot!r}: allowed 0..{DOMAIN_SPAN // SLOT_WIDTH - 1}')
        return DOMAIN_BASE[suite] + int(slot) * SLOT_WIDTH + next(_DOMAINS) % SLOT_WIDTH
    return DOMAIN_BASE[suite] + (os.getpid() * 7 + next(_DOMAINS)) % DOMAIN_SPAN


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


class RosEnv(NamedTuple):
    context: object
    domain_id: int
