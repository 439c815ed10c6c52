"""Named QoS profiles of the node graph, chosen by role (REP-2003), each overridable.

Subscriptions ask for as little as works, so that any publisher matches: the inputs of the
control loop (state, setpoints, active waypoint, status, wrench) are RELIABLE + VOLATILE, the
system default of ``create_publisher(Type, topic, 10)``, of ``ros2 topic pub`` and of most
drivers and bridges. RELIABLE because lockstep may lose nothing; a BEST_EFFORT source (PX4's
DDS bridge publishes its odometry so) needs ``qos_overrides.<topic>.subscription.reliability:
best_effort``. Publishers offer more than any subscriber asks: RELIABLE + TRANSIENT_LOCAL
with a history, which matches every subscription. Latched mission data (``/waypoints/path``,
``/waypoints/markers``) is RELIABLE + TRANSIENT_LOCAL depth 1 on both sides, as REP-2003
does for maps: a viewer that connects later still gets it.

What the late joiner's history gave before (a restarted node got the step the loop was
waiting on) a volatile subscription does not get; :class:`LatestResender` gives it back.
Every publisher and subscription of the graph declares rclpy's ``qos_overrides.<topic>.
<publisher|subscription>.<history|depth|reliability|durability>`` parameters
(:data:`OVERRIDES`), the ROS 2 way to change a QoS without code.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.publisher import Publisher
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy)
from rclpy.qos_overriding_options import QoSOverridingOptions

STREAM_HISTORY = 100
"""Messages a publisher keeps for TRANSIENT_LOCAL late joiners: 1 s of the 100 Hz state."""

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_HISTORY,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publishers of state, setpoints, commands and wind: offers what every subscriber may ask."""

INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
"""Subscriptions of the control loop: the system default, so any publisher matches; a short
queue (lockstep keeps at most a step in flight)."""

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Both sides of latched data: only the latest value matters (the path, the markers)."""

RECORDER_DEPTH = 10000
"""The recorder's queue: a busy moment never drops a message."""

RECORDER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORDER_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
"""Subscriptions of the recorder to streams: any publisher matches."""

RECORDER_LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORDER_DEPTH,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions of the recorder to latched topics: it gets the value published before."""

OVERRIDES = QoSOverridingOptions(policy_kinds=(
    QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH, QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY))
"""The policies a parameter file may override on every publisher and subscription."""


def offered_profile(offered: list[QoSProfile]) -> QoSProfile:
    """A recorder's profile for a topic whose publishers offer ``offered``, as rosbag2 adapts:
    TRANSIENT_LOCAL when every publisher offers it, BEST_EFFORT when any publisher does."""
    latched = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORDER_DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class LatestResender:
    """Re-sends a publisher's latest message to each subscription that matches after it.

    A node (re)started in flight subscribes after the step the lockstep loop waits on was
    published; its volatile subscription would never get it, and the loop would stall. On
    every new match (the publisher's matched event) the latest message goes out again: the
    newcomer gets it, the others drop the repeated stamp quietly (``InputGate``); a recorder
    records it twice. Give ``events`` to ``create_publisher``, then set :attr:`publisher`.
    """

    def __init__(self) -> None:
        self.publisher: Publisher | None = None
        self.latest: Any = None
        self.events = PublisherEventCallbacks(matched=self._on_matched)

    def publish(self, msg: Any) -> None:
        self.latest = msg
        self.publisher.publish(msg)

    def _on_matched(self, info: Any) -> None:
        if info.current_count_change > 0 and self.latest is not None:
            self.publisher.publish(self.latest)

    def __getattr__(self, name: str) -> Any:   # topic_name, get_subscription_count, ...
        return getattr(self.publisher, name)
