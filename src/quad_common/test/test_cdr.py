"""The flat CDR codec of the inner loop against rclpy's own serializer."""

import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from quad_common.cdr import decode_flat, encode_flat, stamp_ns_from_cdr
from quad_common.ros_conversions import _flatten, read_flat
from rclpy.serialization import deserialize_message, serialize_message


def odometry() -> tuple[Odometry, tuple[float, ...]]:
    """Return an Odometry with a value in each part, and its 85 float64s in field order."""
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


# Hand-built buffers: a 4-byte encapsulation header (identifier big endian, two option bytes),
# for DELIMITED_CDR2 a 4-byte DHEADER, then sec (int32) and nanosec (uint32) in the byte order
# the identifier's low bit gives (XTypes 1.3, 7.6.3.1.2). 345_678_901 = 0x149A9B35: the last
# byte is non-zero in either order.
STAMP = 12 * 1_000_000_000 + 345_678_901


def stamped(identifier: int, order: str, dheader: bool = False) -> bytes:
    return (identifier.to_bytes(2, 'big') + b'\x00\x00' + (b'\x2c\x01\x00\x00' if dheader else b'')
            + struct.pack(order + 'iI', 12, 345_678_901))


@pytest.mark.parametrize('identifier, order, dheader', [
    (0x0000, '>', False), (0x0001, '<', False),    # CDR BE, LE
    (0x0006, '>', False), (0x0007, '<', False),    # PLAIN_CDR2 BE, LE
    (0x0008, '>', True), (0x0009, '<', True),      # DELIMITED_CDR2 BE, LE: after the DHEADER
], ids=['CDR_BE', 'CDR_LE', 'PLAIN_CDR2_BE', 'PLAIN_CDR2_LE', 'D_CDR2_BE', 'D_CDR2_LE'])
def test_stamp_of_every_fixed_layout_encapsulation_by_hand(identifier, order, dheader):
    data = stamped(identifier, order, dheader)
    assert stamp_ns_from_cdr(data) == STAMP            # exactly long enough
    assert stamp_ns_from_cdr(data + b'\x07') == STAMP  # more after the stamp
    assert stamp_ns_from_cdr(data[:-1]) is None        # one byte short of the nanosec


@pytest.mark.parametrize('data', [
    b'', b'\x00', b'\x00\x01\x00', b'\x00\x01\x00\x00',          # too short for a stamp
    stamped(0x0003, '<'), stamped(0x0002, '>'),                  # parameter lists (PL_CDR)
    # no such identifier (8 bytes more: room for a stamp after a DHEADER too)
    stamped(0x0100, '<') + bytes(8), stamped(0x0101, '<') + bytes(8),
], ids=['empty', '1 byte', '3 bytes', 'header only', 'PL_CDR_LE', 'PL_CDR_BE', '0x0100',
        '0x0101'])
def test_no_stamp_without_a_fixed_layout_or_the_bytes_for_it(data):
    assert stamp_ns_from_cdr(data) is None


def test_decode_reads_big_endian_cdr_by_hand():
    # CDR BE: header 00 00 00 00; sec, nanosec; the string 'ab' as its length 3 (with the NUL)
    # and 'ab\0'; 0 to 7 pad bytes up to a multiple of 8 from the payload's start (8 + 4 + 3
    # = 15 -> 16: one byte); two float64s
    data = (b'\x00\x00\x00\x00' + struct.pack('>iII', 12, 345_678_901, 3) + b'ab\x00' + b'\x00'
            + struct.pack('>2d', 1.5, -2.0))
    assert decode_flat(data, 1, 2) == (STAMP, ('ab',), (1.5, -2.0))
    assert decode_flat(data, 1, 1) == (STAMP, ('ab',), (1.5,))   # fewer values than there are
    assert decode_flat(data[:-8], 1, 1) == (STAMP, ('ab',), (1.5,))   # 28 bytes, one value
    assert decode_flat(b'\x01' + data[1:], 1, 2) is None           # identifier 0x0100


def test_a_time_alone_decodes():
    # builtin_interfaces/Time: 4 + 8 bytes, no string, no float64
    time = serialize_message(Time(sec=1, nanosec=2))
    assert len(time) == 12 and decode_flat(time, 0, 0) == (1_000_000_002, (), ())


def test_a_string_without_its_nul_is_refused():
    # a CDR string's length counts the terminating NUL, so it is at least 1; 0 is no string
    # (were it read as '', the float64 would start at 8 + 4 -> 16: it is there)
    data = b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 2, 0) + bytes(4) + struct.pack('<d', 1.0)
    assert decode_flat(data, 1, 1) is None


@pytest.mark.parametrize('frame_id', ['', 'a', 'ab', 'abc', 'abcd', 'abcde', 'abcdef',
                                      'abcdefg'])
@pytest.mark.parametrize('child_frame_id', ['', 'b', 'bl', 'blk', 'base_link'])
def test_odometry_bytes_for_every_padding_of_both_strings(frame_id, child_frame_id):
    # 8 + 4 + len + 1 bytes after the first string: every residue mod 4 and mod 8 of the
    # second string's and the float64s' start. encode_flat's bytes deserialize to the message
    # (they equal rclpy's but in the pad bytes, which rclpy leaves unset: 0x75, 0xff seen)
    msg = Odometry(child_frame_id=child_frame_id)
    msg.header.stamp = Time(sec=5, nanosec=6)
    msg.header.frame_id = frame_id
    msg.pose.pose.position.x = 1.5
    values = [0.0] * 85
    values[0], values[6] = 1.5, 1.0    # x, and the default orientation's w = 1
    data = serialize_message(msg)
    assert decode_flat(data, 2, 85) == (5_000_000_006, (frame_id, child_frame_id),
                                        tuple(values))
    assert deserialize_message(
        encode_flat(5_000_000_006, (frame_id, child_frame_id), tuple(values)), Odometry) == msg


def test_every_cut_of_a_message_gives_none():
    # "None for data too short for the layout": each prefix of a WrenchStamped and an Odometry
    for msg, strings, count in ((WrenchStamped(), 1, 6), (odometry()[0], 2, 85)):
        msg.header.frame_id = 'abc'
        data = serialize_message(msg)
        assert decode_flat(data, strings, count) is not None
        for cut in range(len(data)):
            assert decode_flat(data[:cut], strings, count) is None, cut
