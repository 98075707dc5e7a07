"""Helpers shared by the bag tests."""
from ros_support import next_domain as _next_domain
from ros_support import spin_until  # noqa: F401 - re-exported for the bag tests


def next_domain() -> int:
    """A ROS domain ID for the next bag test."""
    return _next_domain('bag')
