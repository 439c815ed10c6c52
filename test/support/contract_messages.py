"""
Known messages for every topic of the contract: message ``index`` stamped ``stamp_ns``.

Both ``publish_contract.py`` (which publishes them) and the tests (which check what a bag or a
replay holds against them) build the same messages from the same (topic, index, stamp).
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (Point, PointStamped, Pose, PoseStamped, Quaternion,
                               QuaternionStamped, TwistStamped, Vector3, Vector3Stamped,
                               WrenchStamped)
from nav_msgs.msg import Odometry, Path
from quad_common import topics
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

START_NS = 1234 * 1_000_000_000 + 500_000_001   # first stamp: 1234.500000001 s (sim time)
PERIOD_NS = 10_000_000                          # stamp step: 10 ms, the 100 Hz state stream


def stamp_ns(index: int, start_ns: int = START_NS, period_ns: int = PERIOD_NS) -> int:
    return start_ns + index * period_ns


def _time(ns: int) -> Time:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _header(ns: int, frame: str = topics.WORLD_FRAME) -> Header:
    return Header(stamp=_time(ns), frame_id=frame)


def _quaternion(angle: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(angle / 2), w=math.cos(angle / 2))


def _pose(index: int, ns: int) -> PoseStamped:
    return PoseStamped(header=_header(ns), pose=Pose(
        position=Point(x=0.001 * index, y=-0.002 * index, z=3.0), orientation=_quaternion(
            0.01 * index)))


def make_message(topic: str, index: int, ns: int) -> Any:
    """Message ``index`` of ``topic`` (a contract topic), its stamp ``ns``."""
    x = float(index)
    if topic == topics.CLOCK:
        return Clock(clock=_time(ns))
    if topic == topics.POSE:
        return _pose(index, ns)
    if topic == topics.TWIST:
        msg = TwistStamped(header=_header(ns, topics.BODY_FRAME))
        msg.twist.linear = Vector3(x=x, y=-x, z=0.5)
        msg.twist.angular = Vector3(x=0.0, y=0.1, z=-x)
        return msg
    if topic in (topics.ODOMETRY, topics.GROUND_TRUTH):
        msg = Odometry(header=_header(ns), child_frame_id=topics.BODY_FRAME)
        msg.pose.pose = _pose(index, ns).pose
        msg.pose.covariance[0] = 0.25 * x    # a covariance entry: its array survives too
        msg.twist.twist.linear = Vector3(x=x, y=0.5, z=-x)
        msg.twist.twist.angular = Vector3(x=0.1, y=-x, z=0.0)
        return msg
    if topic in (topics.WIND, topics.THRUST_SETPOINT, topics.SLIDING_SURFACE,
                 topics.CONTROL_INPUT):
        offset = sorted(topics.TOPIC_TYPES).index(topic)
        return Vector3Stamped(header=_header(ns), vector=Vector3(x=x, y=offset + 0.25, z=-x))
    if topic == topics.ACTIVE_WAYPOINT:
        return PointStamped(header=_header(ns), point=Point(x=3.0, y=x, z=3.0))
    if topic == topics.PATH:
        return Path(header=_header(ns), poses=[_pose(index + k, ns) for k in range(3)])
    if topic == topics.MARKERS:   # no header of its own: each marker has one
        sphere = Marker(header=_header(ns), ns='spheres', id=index, type=Marker.SPHERE)
        sphere.pose = _pose(index, ns).pose
        return MarkerArray(markers=[sphere])
    if topic == topics.MISSION_STATUS:
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name='mission',
                                  message=f'tick {index}', hardware_id='quad',
                                  values=[KeyValue(key='active_waypoint', value=str(index % 5))])
        return DiagnosticArray(header=_header(ns), status=[status])
    if topic == topics.ATTITUDE_SETPOINT:
        return QuaternionStamped(header=_header(ns), quaternion=_quaternion(-0.02 * index))
    if topic == topics.WRENCH_COMMAND:
        msg = WrenchStamped(header=_header(ns, topics.BODY_FRAME))
        msg.wrench.force = Vector3(x=0.0, y=0.0, z=9.81 + 0.001 * x)
        msg.wrench.torque = Vector3(x=0.01, y=-0.01, z=0.001 * x)
        return msg
    raise KeyError(f'{topic} is not a contract topic')
