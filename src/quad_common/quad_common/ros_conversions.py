"""Conversions between ROS messages and the cores' numpy arrays; stamps as integer ns."""

from __future__ import annotations

from typing import Any, Callable

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from quad_common import topics
from quad_common.cdr import decode_flat, encode_flat, stamp_ns_from_cdr
from rclpy.serialization import deserialize_message

NS_PER_S = 1_000_000_000


def stamp_ns(stamp: Time) -> int:
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def ros_time(ns: int) -> Time:
    """Integer nanoseconds (>= 0) as a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def type_name(msg_type: type) -> str:
    """Return the graph's name ``pkg/msg/Type`` of a generated message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def at_ticks(msg_type: type, period_ns: Callable[[], int],
             callback: Callable[[int, Any], None]) -> Callable[[bytes], None]:
    """
    Return a ``raw=True`` subscription callback that deserializes only messages stamped on a tick.

    The stamp is read from the serialized bytes, so the nine states in ten that are not
    guidance ticks cost no deserialization; ``callback(stamp_ns, message)`` gets the others.
    """
    def on_bytes(data: bytes) -> None:
        t = stamp_ns_from_cdr(data)
        if t is not None and t % period_ns() == 0:
            callback(t, deserialize_message(data, msg_type))
    return on_bytes


FLAT_LAYOUTS: dict[type, tuple[int, int]] = {Odometry: (2, 85), WrenchStamped: (1, 6)}
"""The inner loop's types as (strings after the stamp, float64s), the layout of
:func:`quad_common.cdr.encode_flat`.
Odometry's float64s: position 0-2, orientation 3-6, pose covariance 7-42, linear 43-45,
angular 46-48, twist covariance 49-84; WrenchStamped's: force 0-2, torque 3-5."""
ORIENTATION = slice(3, 7)
ANGULAR = slice(46, 49)
_COVARIANCE = (0.0,) * 36


def odometry_bytes(t_ns: int, position: Any, orientation: Any, linear: Any,
                   angular: Any) -> bytes:
    """
    Serialize a ``/quad/odometry`` message.

    Frames ``world`` -> ``base_link``, covariances zero (unknown: the true state), ``linear``
    and ``angular`` in ``base_link`` as REP-105 has it.
    """
    return encode_flat(t_ns, (topics.WORLD_FRAME, topics.BODY_FRAME),
                       (*position, *orientation, *_COVARIANCE, *linear, *angular, *_COVARIANCE))


def wrench_bytes(t_ns: int, thrust: float, torque: Any) -> bytes:
    """
    ``/attitude/wrench_command`` serialized: force (0, 0, thrust) N, torque N m.

    Frame ``base_link``.
    """
    x, y, z = (float(v) for v in torque)
    return encode_flat(t_ns, (topics.BODY_FRAME,), (0.0, 0.0, float(thrust), x, y, z))


def read_flat(data: bytes, msg_type: type) -> tuple[int, tuple[str, ...], tuple[float, ...]]:
    """
    (stamp ns, frame ids, float64s) of a serialized message of :data:`FLAT_LAYOUTS`.

    Plain CDR is read in place; any other encoding is deserialized and flattened in the same
    field order, so a publisher of either kind is understood.
    """
    flat = decode_flat(data, *FLAT_LAYOUTS[msg_type])
    if flat is not None:
        return flat
    msg = deserialize_message(data, msg_type)
    frame_ids: list[str] = []
    values: list[float] = []
    _flatten(msg, frame_ids, values)
    return stamp_ns(msg.header.stamp), tuple(frame_ids), tuple(values)


def _flatten(msg: Any, frame_ids: list[str], values: list[float]) -> None:
    """Strings and float64s of ``msg`` in field order, the stamp left out."""
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if isinstance(value, Time):
            continue
        if isinstance(value, str):
            frame_ids.append(value)
        elif isinstance(value, float):
            values.append(value)
        elif hasattr(value, 'get_fields_and_field_types'):
            _flatten(value, frame_ids, values)
        else:   # a fixed-size float64 array (a covariance)
            values.extend(float(v) for v in value)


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
    """Return a ``Vector3`` or ``Point`` as a numpy array."""
    return np.array([msg.x, msg.y, msg.z])


def xyzw(msg: Quaternion) -> np.ndarray:
    """Return a ``Quaternion`` as ``[x, y, z, w]``."""
    return np.array([msg.x, msg.y, msg.z, msg.w])
