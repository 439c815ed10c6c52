"""
Named QoS profiles of the node graph, chosen by role (REP-2003), each overridable.

Subscriptions ask for as little as works, so that any publisher matches: the inputs of the
control loop (state, setpoints, active waypoint, status, wrench) are RELIABLE + VOLATILE, the
system default of ``create_publisher(Type, topic, 10)``, of ``ros2 topic pub`` and of most
drivers and bridges. RELIABLE because lockstep may lose nothing; a BEST_EFFORT source (PX4's
DDS bridge publishes its odometry so) needs ``qos_overrides.<topic>.subscription.reliability:
best_effort``. Publishers offer more than any subscriber asks: RELIABLE + TRANSIENT_LOCAL
with a history, which matches every subscription. Latched mission data (``/waypoints/path``,
``/waypoints/markers``) is RELIABLE + TRANSIENT_LOCAL depth 1 on both sides, as REP-2003
does for maps: a viewer that connects later still gets it.

What the publishers' history gave a late joiner (a node restarted in flight got the step the
lockstep loop waits on; a subscription matched just after a first message still got it) a
volatile subscription does not get: each loop input also has a short-lived CATCH_UP_QOS
subscription, which holds the latest message of a TRANSIENT_LOCAL publisher's history, hands
it over only when the input's own subscription stays silent, and ends once that one delivers
(``ros_main.CatchUp``).
Every publisher and subscription of the graph declares rclpy's ``qos_overrides.<topic>.
<publisher|subscription>.<history|depth|reliability|durability>`` parameters
(:data:`OVERRIDES`), the ROS 2 way to change a QoS without code.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy)
from rclpy.qos_overriding_options import QoSOverridingOptions

STREAM_HISTORY = 500
"""Messages a publisher keeps: 1 s of the 500 Hz state. For TRANSIENT_LOCAL late joiners, and
the slack a RELIABLE subscriber that falls behind (the recorder on a busy machine) has before
KEEP_LAST overwrites what it has not acknowledged yet (at 100 messages, 0.2 s at 500 Hz, a
loaded run lost states from the bag)."""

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

CATCH_UP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The catch-up subscription of a loop input: the latest message of a TRANSIENT_LOCAL
publisher's history (it does not match a volatile publisher, and says nothing about it)."""

RECORDER_DEPTH = 10000
"""The recorder's queue: a busy moment never drops a message."""

OVERRIDES = QoSOverridingOptions(policy_kinds=(
    QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH, QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY))
"""The policies a parameter file may override on every publisher and subscription."""


def offered_profile(offered: list[QoSProfile]) -> QoSProfile:
    """
    Return a recorder's profile for a topic whose publishers offer ``offered``, as rosbag2 adapts.

    TRANSIENT_LOCAL when every publisher offers it, BEST_EFFORT when any publisher does.
    """
    latched = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORDER_DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def serves(offered: QoSProfile, requested: QoSProfile) -> bool:
    """
    Return whether a publisher offering ``offered`` matches a subscription of ``requested``.

    In the two policies the graph sets (DDS's request-offered rule: reliable asks a reliable
    publisher, transient_local a transient_local one).
    """
    return not ((requested.reliability == ReliabilityPolicy.RELIABLE
                 and offered.reliability == ReliabilityPolicy.BEST_EFFORT)
                or (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    and offered.durability == DurabilityPolicy.VOLATILE))
