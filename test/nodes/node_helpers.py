"""Helpers of the node tests."""
from ros_support import next_domain, spin_until  # noqa: F401 - re-exported for the node tests


def short_scenario(allocator: str = 'pb', duration_s: float = 0.05):
    """The reference scenario cut to ``duration_s`` [s] (the tests stay fast)."""
    from hfd_control.core.scenario import load_scenario
    return load_scenario(allocator=allocator, duration_s=duration_s)
