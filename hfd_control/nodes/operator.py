"""The operator's tool: reset the CiA 402 driver as the configured operator, make a key file.

::

    python -m hfd_control.nodes.operator reset                 # /hfd/reset as node hfd_operator
    python -m hfd_control.nodes.operator reset --key hfd.key   # signed token on /hfd/reset_auth
    python -m hfd_control.nodes.operator keygen hfd.key        # new random key, mode 0600

The driver accepts ``/hfd/reset`` only while every client of it is on a node in its
``reset_operators`` (default ``hfd_operator``, this tool's node name); with ``auth_key_file`` it
takes only signed tokens (:mod:`hfd_control.nodes.auth`). One line of output, exit code 0 when
the reset was accepted.
"""
import argparse
import sys
import time
from typing import List, Optional

NODE_NAME = 'hfd_operator'


def _reset(key: Optional[str], timeout_s: float) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from hfd_control.nodes import messages as m
    from hfd_control.nodes.auth import TOPIC_RESET_AUTH, authenticator
    from hfd_control.nodes.diagnostics import parse_status
    auth = authenticator(key) if key else None
    rclpy.init()
    node = rclpy.create_node(NODE_NAME)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + timeout_s
    try:
        if auth is None:
            client = node.create_client(Trigger, m.SERVICE_RESET)
            if not client.wait_for_service(timeout_sec=timeout_s):
                print(f'hfd_operator: no /hfd/reset service within {timeout_s} s',
                      file=sys.stderr)
                return 1
            time.sleep(0.5)     # let the driver discover this node's name before it checks
            fut = client.call_async(Trigger.Request())
            ex.spin_until_future_complete(fut, timeout_sec=max(0.1, deadline - time.monotonic()))
            if not fut.done():
                print('hfd_operator: no answer from /hfd/reset', file=sys.stderr)
                return 1
            res = fut.result()
            print(f'hfd_operator: {res.message}')
            return 0 if res.success else 1
        seen = {}

        def on_diag(msg):
            for st in msg.status:
                if st.name == 'hfd/cia402_driver':
                    values = parse_status(st)
                    seen['n'] = int(values.get('reset_requests', 0))
                    seen['last_reset'] = values.get('last_reset', '')
        node.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, on_diag,
                                 m.DIAGNOSTICS_QOS)
        pub = node.create_publisher(String, TOPIC_RESET_AUTH, 10)
        while (pub.get_subscription_count() < 1 or 'n' not in seen) \
                and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1:
            print(f'hfd_operator: nobody subscribes {TOPIC_RESET_AUTH} (is authentication on '
                  f'in the driver?)', file=sys.stderr)
            return 1
        base = seen.get('n', 0)
        pub.publish(String(data=auth.reset_token()))
        while time.monotonic() < deadline and seen.get('n', 0) <= base:
            ex.spin_once(timeout_sec=0.05)
        text = seen['last_reset'] if seen.get('n', 0) > base else 'no answer on /hfd/diagnostics'
        print(f'hfd_operator: {text}')
        return 1 if text.startswith(('reset refused', 'no answer')) else 0
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``python -m hfd_control.nodes.operator``."""
    parser = argparse.ArgumentParser(prog='python -m hfd_control.nodes.operator',
                                     description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p_reset = sub.add_parser('reset', help='reset the driver\'s latched faults')
    p_reset.add_argument('--key', help='shared key file: send a signed reset token')
    p_reset.add_argument('--timeout', type=float, default=5.0, help='[s] (default 5)')
    p_key = sub.add_parser('keygen', help='write a new random key file (mode 0600)')
    p_key.add_argument('path')
    args = parser.parse_args(argv)
    if args.command == 'keygen':
        from hfd_control.nodes.auth import write_key
        write_key(args.path)
        print(f'hfd_operator: wrote a new key to {args.path} (mode 0600)')
        return 0
    from hfd_control.nodes.auth import AuthError
    try:
        return _reset(args.key, args.timeout)
    except AuthError as exc:
        print(f'hfd_operator: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
