"""Fixtures of the node tests: a private rclpy Context on a unique ROS domain per test."""
from typing import NamedTuple

import pytest

from node_helpers import next_domain


class RosEnv(NamedTuple):
    context: object
    domain_id: int


@pytest.fixture
def ros(monkeypatch):
    """rclpy initialised on a private Context and domain; subprocesses inherit the domain."""
    import rclpy
    from rclpy.context import Context

    domain = next_domain()
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield RosEnv(ctx, domain)
    finally:
        rclpy.try_shutdown(context=ctx)
