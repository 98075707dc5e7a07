"""Fixtures shared by every suite: ``ros`` gives a private rclpy Context on a private domain."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from ros_support import DOMAIN_BASE, RosEnv, next_domain  # noqa: E402


@pytest.fixture
def ros(monkeypatch, request):
    """rclpy initialised on a private Context and domain; subprocesses inherit the domain."""
    import rclpy
    from rclpy.context import Context

    suite = request.path.parent.name
    domain = next_domain(suite if suite in DOMAIN_BASE else 'nodes')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield RosEnv(ctx, domain)
    finally:
        rclpy.try_shutdown(context=ctx)
