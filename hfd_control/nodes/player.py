"""Player node: republish a bag's topics.

``ros2 run hfd_control player BAG [--topics T ...] [--rate R | --lockstep ACK_TOPIC] [--loop]``
(or ``python -m hfd_control.nodes.player``). Messages go out as recorded (raw CDR bytes, no
decoding), in receive-time order, on publishers with the recorder's QoS (RELIABLE, KEEP_ALL).
``/clock`` is republished from the bag like any topic when selected, so nodes with
``use_sim_time`` follow the recorded simulated time.

Timing:

* ``--rate R``: the recorded receive-time gaps divided by ``R`` (1 = as recorded);
* ``--lockstep ACK_TOPIC``: as fast as the graph takes it. Messages are grouped by their stamp
  (first field ``Header``/``Time``, see :func:`~hfd_control.nodes.recorder.stamp_from_cdr`); before
  the first message of a later stamp goes out, the player waits until a message on
  ``ACK_TOPIC`` stamped at least the previous stamp has arrived (e.g. ``/hfd/force_cmd`` when
  ``/hfd/nominal_force`` is replayed into the allocator and saturation nodes).
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from hfd_control.bag.errors import BagError
from hfd_control.bag.msgdefs import message_class
from hfd_control.bag.reader import BagReader, RawMessage
from hfd_control.nodes.recorder import RECORDER_QOS, stamp_from_cdr
from hfd_control.contract import JOINT_STATE_TYPE

DISCOVERY_TIMEOUT_S = 10.0
ACK_TIMEOUT_S = 10.0


class PlayerNode(Node):
    """Publishes the messages of one bag (see module doc).

    Args:
        bag: bag directory or ``.mcap`` file.
        topics: topics to play (default: all in the bag).
        rate: time scale of the recorded receive-time gaps (real-time mode).
        lockstep: acknowledgement topic for lock-step mode (``None``: real-time mode).
        loop: start again at the end.
    """

    def __init__(self, bag: str, *, topics: Sequence[str] | None = None, rate: float = 1.0,
                 lockstep: str | None = None, loop: bool = False, node_name: str = 'player',
                 **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        if not rate > 0.0:
            raise ValueError(f'rate must be > 0, got {rate}')
        self.bag = BagReader(bag)
        available = self.bag.topics()
        selected = list(available) if not topics else list(topics)
        unknown = [t for t in selected if t not in available]
        if unknown:
            raise ValueError(f'topic(s) {unknown} not in the bag; it has {sorted(available)}')
        self.topics = selected
        self.rate, self.loop, self.lockstep = rate, loop, lockstep
        self.publishers_by_topic = {
            t: self.create_publisher(message_class(available[t]), t, RECORDER_QOS)
            for t in selected}
        self.published = 0
        self._ack_stamp = -1
        if lockstep:
            self._ack_sub = self.create_subscription(
                message_class(available.get(lockstep, JOINT_STATE_TYPE)), lockstep,
                self._on_ack, RECORDER_QOS, raw=True)

    def _on_ack(self, data: bytes) -> None:
        stamp = stamp_from_cdr(data)
        if stamp is not None and stamp > self._ack_stamp:
            self._ack_stamp = stamp

    def messages(self) -> Iterator[RawMessage]:
        """The selected messages, once or (``loop``) forever."""
        while True:
            yield from self.bag.messages(self.topics)
            if not self.loop:
                return

    def wait_for_subscribers(self, executor: Any, timeout_s: float = DISCOVERY_TIMEOUT_S,
                             topics: Sequence[str] | None = None) -> bool:
        """Spin until every publisher of ``topics`` (default: all) has a subscriber."""
        deadline = time.monotonic() + timeout_s
        wanted = [self.publishers_by_topic[t] for t in (topics or self.topics)]
        while not all(p.get_subscription_count() for p in wanted):
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.01)
        return True

    def play(self, executor: Any, ack_timeout_s: float = ACK_TIMEOUT_S) -> int:
        """Publish everything (spinning ``executor`` for acknowledgements); returns the count.

        Raises:
            TimeoutError: lock-step mode and no acknowledgement within ``ack_timeout_s`` [s].
        """
        t_wall0 = time.monotonic()
        t_bag0 = None
        previous_stamp = None
        for msg in self.messages():
            if self.lockstep:
                stamp = stamp_from_cdr(msg.data)
                if stamp is None:
                    stamp = msg.log_time
                if previous_stamp is not None and stamp > previous_stamp:
                    self._wait_ack(executor, previous_stamp, ack_timeout_s)
                previous_stamp = stamp
            else:
                if t_bag0 is None:
                    t_bag0 = msg.log_time
                due = t_wall0 + (msg.log_time - t_bag0) * 1e-9 / self.rate
                while (delay := due - time.monotonic()) > 0:
                    executor.spin_once(timeout_sec=min(delay, 0.05))
            self.publishers_by_topic[msg.topic].publish(msg.data)
            self.published += 1
        if self.lockstep and previous_stamp is not None:
            self._wait_ack(executor, previous_stamp, ack_timeout_s)
        return self.published

    def _wait_ack(self, executor: Any, stamp: int, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while self._ack_stamp < stamp:
            if time.monotonic() > deadline:
                raise TimeoutError(f'no {self.lockstep} stamped {stamp * 1e-9:.6f} s within '
                                   f'{timeout_s} s (last {self._ack_stamp * 1e-9:.6f} s)')
            executor.spin_once(timeout_sec=0.01)

    def destroy_node(self) -> None:
        self.bag.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``player``."""
    argv = list(sys.argv if args is None else args)
    user = rclpy.utilities.remove_ros_args(argv)[1:]
    parser = argparse.ArgumentParser(prog='player', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('--topics', nargs='+', help='topics to play (default: all)')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='time scale of the recorded timing (default 1.0)')
    parser.add_argument('--lockstep', metavar='ACK_TOPIC',
                        help='as fast as the graph takes it: wait for ACK_TOPIC per stamp')
    parser.add_argument('--loop', action='store_true', help='play again from the start')
    parser.add_argument('--wait-subscribers', type=float, default=DISCOVERY_TIMEOUT_S,
                        metavar='S', help='wait up to S seconds for subscribers (default 10)')
    opts = parser.parse_args(user)
    rclpy.init(args=argv)
    node = None
    try:
        from rclpy.executors import SingleThreadedExecutor
        node = PlayerNode(opts.bag, topics=opts.topics, rate=opts.rate, lockstep=opts.lockstep,
                          loop=opts.loop)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if not node.wait_for_subscribers(executor, opts.wait_subscribers):
            node.get_logger().warning('not every topic has a subscriber; playing anyway')
        n = node.play(executor)
        node.get_logger().info(f'published {n} messages')
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, TimeoutError, BagError, OSError) as exc:   # one line, no traceback
        print(f'player: {exc}', file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
