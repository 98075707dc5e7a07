"""Benchmark: the cost per sample of the command-path checks (issue 13, item 1).

* HMAC-SHA256 signing of a /hfd/force_cmd sample (saturation node) and its verification
  (plant_sim / cia402_driver), against the codec's own encode / decode of the same sample;
* the per-sample writer check, ``Subscription.get_publisher_count()``.

Run: ``make bench`` (or ``.venv/bin/python test/bench/bench_auth.py``). Figures, not assertions.
"""
import os
import tempfile
import time

from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import Authenticator, load_key, write_key

N = 200_000


def _us(fn, n=N):
    best = float('inf')
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / n


def test_auth_cost_per_sample():
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, 'key')
        write_key(path)
        auth = Authenticator(load_key(path))
    plain = m.FORCE.encode(123_400_000, 12.5, -3.25)
    signed = auth.sign(plain)
    assert auth.verify(signed) == plain
    enc = _us(lambda: m.FORCE.encode(123_400_000, 12.5, -3.25))
    dec = _us(lambda: m.FORCE.decode(plain))
    sign = _us(lambda: auth.sign(plain))
    verify = _us(lambda: auth.verify(signed))
    print(f'\n/hfd/force_cmd sample ({len(plain)} B, signed {len(signed)} B), best of 3 x {N}: '
          f'encode {enc:.2f} µs, decode {dec:.2f} µs, sign {sign:.2f} µs, verify {verify:.2f} '
          f'µs (+{sign + verify:.2f} µs per sample and hop, '
          f'{(sign + verify) * 1e-6 * 10_000 * 100:.1f} % of a core at 10 kHz)')
    _publisher_count()


def _publisher_count():
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    ctx = Context()
    rclpy.init(context=ctx, domain_id=101)
    try:
        node = Node('bench_guard', context=ctx)
        sub = node.create_subscription(JointState, m.TOPIC_FORCE_CMD, lambda d: None,
                                       m.SAMPLED_QOS, raw=True)
        us = _us(sub.get_publisher_count, 50_000)
        info = _us(lambda: node.get_publishers_info_by_topic(m.TOPIC_FORCE_CMD), 2_000)
        print(f'writer check per sample (get_publisher_count): {us:.2f} µs; writer identity '
              f'(get_publishers_info_by_topic, every watchdog tick): {info:.1f} µs')
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


if __name__ == '__main__':
    test_auth_cost_per_sample()
