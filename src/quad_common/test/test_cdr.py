"""The flat CDR codec of the inner loop against rclpy's own serializer."""

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from quad_common.cdr import decode_flat, encode_flat, stamp_ns_from_cdr
from quad_common.ros_conversions import _flatten, read_flat


def odometry() -> tuple[Odometry, tuple[float, ...]]:
    """An Odometry with a value in each part, and its 85 float64s in field order."""
    msg = Odometry(child_frame_id='base_link')
    msg.header.stamp = Time(sec=12, nanosec=345)
    msg.header.frame_id = 'world'
    msg.pose.pose.position.x = 1.5
    msg.pose.pose.orientation.w = 0.9
    msg.pose.covariance[3] = 7.0
    msg.twist.twist.linear.y = 0.25
    msg.twist.twist.angular.z = -2.0
    msg.twist.covariance[35] = 1.25
    values = [0.0] * 85
    values[0], values[6], values[7 + 3] = 1.5, 0.9, 7.0    # position, w, pose covariance
    values[43 + 1], values[43 + 5], values[84] = 0.25, -2.0, 1.25   # linear, angular, cov.
    return msg, tuple(values)


def test_odometry_round_trips_through_rclpy():
    msg, values = odometry()
    assert decode_flat(serialize_message(msg), 2, 85) == (
        12_000_000_345, ('world', 'base_link'), values)
    assert deserialize_message(encode_flat(12_000_000_345, ('world', 'base_link'), values),
                               Odometry) == msg


@pytest.mark.parametrize('frame_id', ['', 'b', 'bl', 'base_link', 'a_longer_frame_name'])
def test_wrench_round_trips_for_every_string_padding(frame_id):
    msg = WrenchStamped()
    msg.header.stamp = Time(sec=3, nanosec=999_999_999)
    msg.header.frame_id = frame_id
    msg.wrench.force.z = 9.81
    msg.wrench.torque.x = -0.125
    values = (0.0, 0.0, 9.81, -0.125, 0.0, 0.0)
    data = encode_flat(3_999_999_999, (frame_id,), values)
    assert deserialize_message(data, WrenchStamped) == msg
    assert stamp_ns_from_cdr(data) == 3_999_999_999
    assert decode_flat(serialize_message(msg), 1, 6) == (3_999_999_999, (frame_id,), values)


def test_a_layout_that_does_not_fit_gives_none():
    data = serialize_message(WrenchStamped())
    assert decode_flat(data, 1, 7) is None            # one float64 more than there is
    assert decode_flat(data[:10], 1, 6) is None       # cut inside the frame id
    assert decode_flat(b'\x00\x07\x00\x00' + data[4:], 1, 6) is None   # PLAIN_CDR2


def test_a_deserialized_message_flattens_to_the_values_read_in_place():
    """read_flat's fallback (an encoding decode_flat does not read) gives the same fields."""
    msg, values = odometry()
    frame_ids, flattened = [], []
    _flatten(msg, frame_ids, flattened)
    assert (tuple(frame_ids), tuple(flattened)) == (('world', 'base_link'), values)
    assert read_flat(serialize_message(msg), Odometry) == (
        12_000_000_345, ('world', 'base_link'), values)
