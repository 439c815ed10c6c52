"""Conversions between ROS messages and the cores' numpy arrays; stamps as integer ns."""

from __future__ import annotations

from typing import Any, Callable

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3
import numpy as np
from rclpy.serialization import deserialize_message

from quad_common.cdr import stamp_ns_from_cdr

NS_PER_S = 1_000_000_000


def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def ros_time(ns: int) -> Time:
    """Integer nanoseconds (>= 0) as a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def type_name(msg_type: type) -> str:
    """The graph's name ``pkg/msg/Type`` of a generated message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def at_ticks(msg_type: type, period_ns: Callable[[], int],
             callback: Callable[[int, Any], None]) -> Callable[[bytes], None]:
    """A ``raw=True`` subscription callback that deserializes only messages stamped on a tick.

    The stamp is read from the serialized bytes, so the nine states in ten that are not
    guidance ticks cost no deserialization; ``callback(stamp_ns, message)`` gets the others.
    """
    def on_bytes(data: bytes) -> None:
        t = stamp_ns_from_cdr(data)
        if t is not None and t % period_ns() == 0:
            callback(t, deserialize_message(data, msg_type))
    return on_bytes


def vector3(values: np.ndarray) -> Vector3:
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def point(values: np.ndarray) -> Point:
    x, y, z = (float(v) for v in values)
    return Point(x=x, y=y, z=z)


def quaternion(values: np.ndarray) -> Quaternion:
    """``[x, y, z, w]`` as a ``geometry_msgs/Quaternion``."""
    x, y, z, w = (float(v) for v in values)
    return Quaternion(x=x, y=y, z=z, w=w)


def xyz(msg: Vector3 | Point) -> np.ndarray:
    """A ``Vector3`` or ``Point`` as a numpy array."""
    return np.array([msg.x, msg.y, msg.z])


def xyzw(msg: Quaternion) -> np.ndarray:
    """A ``Quaternion`` as ``[x, y, z, w]``."""
    return np.array([msg.x, msg.y, msg.z, msg.w])
