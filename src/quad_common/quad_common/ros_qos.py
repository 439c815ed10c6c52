"""Named QoS profiles of the node graph, chosen by role.

All topics are RELIABLE: in lockstep nothing may be lost. Publishers keep a TRANSIENT_LOCAL
history, so a subscriber that matches late (a recorder still discovering, a restarted node)
still receives what was published before it joined, up to the history depth.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_HISTORY = 100
"""Messages a publisher keeps for late joiners: 1 s of the 100 Hz state stream."""

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_HISTORY,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publishers of state, setpoints, commands and wind."""

INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions of the control loop: a short queue (lockstep keeps at most a step in flight);
on a (re)start the node gets the last few messages, enough to pick up the current step."""

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Published once, only the latest value matters (/waypoints/path)."""

RECORDER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions of the recorder: a deep queue, so a busy moment never drops a message."""
