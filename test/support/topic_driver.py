"""
An rclpy node inside the test process that drives one node under test through its topics.

:class:`TopicDriver` has its own :class:`Context` in the test's domain (``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE`` of the environment the node under test got), publishers for
the topics the test feeds (RELIABLE, TRANSIENT_LOCAL as the graph's own publishers) and
subscriptions collecting, deserialized and in arrival order, what the node under test
publishes. It spins in a thread of its own; the test waits on events (matched endpoints, a
message stamped t received) with timeouts, never on bare sleeps. Pace a node under test by
its replies rather than by ``wait_for_all_acked``: Fast DDS acknowledges only at its
heartbeat period (about 3 s).
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Mapping

from quad_common.ros_conversions import stamp_ns
from quad_common.ros_qos import STREAM_QOS
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
COLLECT_QOS = QoSProfile(depth=10000)
"""Reliable, volatile (rclpy's defaults), a queue deep enough that a test never drops."""


class TopicDriver:
    """
    Publishes on ``feeds`` and collects ``collects`` (both ``{topic: message class}``); ``raw``.

    Collects the serialized bytes instead of messages.
    """

    def __init__(self, env: Mapping[str, str], feeds: Mapping[str, type],
                 collects: Mapping[str, type], name: str = 'test_driver',
                 raw: bool = False) -> None:
        self.context = Context()
        saved = os.environ.get(DISCOVERY_RANGE)
        os.environ[DISCOVERY_RANGE] = env[DISCOVERY_RANGE]   # discovery as the node's
        try:
            rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
            self.node = rclpy.create_node(name, context=self.context)
        finally:
            if saved is None:
                del os.environ[DISCOVERY_RANGE]
            else:
                os.environ[DISCOVERY_RANGE] = saved
        self.publishers = {topic: self.node.create_publisher(cls, topic, STREAM_QOS)
                           for topic, cls in feeds.items()}
        self.received: dict[str, list[Any]] = {topic: [] for topic in collects}
        self.changed = threading.Condition()
        self.subscriptions = {
            topic: self.node.create_subscription(
                cls, topic, lambda msg, t=topic: self._add(t, msg), COLLECT_QOS, raw=raw)
            for topic, cls in collects.items()}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _add(self, topic: str, msg: Any) -> None:
        with self.changed:
            self.received[topic].append(bytes(msg) if isinstance(msg, bytes) else msg)
            self.changed.notify_all()

    def wait_matched(self, timeout: float) -> list[str]:
        """
        Wait until every publisher has a subscriber and every subscription a publisher.

        The topics still unmatched after ``timeout`` s (empty: all matched).
        """
        deadline = time.monotonic() + timeout
        while True:
            unmatched = ([t for t, p in self.publishers.items() if p.get_subscription_count() < 1]
                         + [t for t, s in self.subscriptions.items()
                            if s.get_publisher_count() < 1])
            if not unmatched or time.monotonic() > deadline:
                return unmatched
            time.sleep(0.02)

    def publish(self, topic: str, msg: Any) -> None:
        self.publishers[topic].publish(msg)

    def stamps(self, topic: str) -> list[int]:
        """Return the header stamps in ns that arrived on ``topic``, in arrival order."""
        with self.changed:
            return [stamp_ns(msg.header.stamp) for msg in self.received[topic]]

    def wait_for(self, topic: str, stamp: int, timeout: float) -> Any | None:
        """
        Return the first message on ``topic`` stamped ``stamp`` (ns).

        Or None after ``timeout`` s.
        """
        deadline = time.monotonic() + timeout
        with self.changed:
            while True:
                for msg in self.received[topic]:
                    if stamp_ns(msg.header.stamp) == stamp:
                        return msg
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.changed.wait(left)

    def wait_for_counts(self, counts: Mapping[str, int], timeout: float) -> bool:
        """Wait until at least ``counts[topic]`` messages arrived on each topic."""
        deadline = time.monotonic() + timeout
        with self.changed:
            while any(len(self.received[t]) < n for t, n in counts.items()):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.changed.wait(left)
            return True

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
