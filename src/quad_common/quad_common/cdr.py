"""
Read the stamp of a serialized (CDR) message without deserializing it.

Every stamped message of the topic contract starts with a ``builtin_interfaces/Time``
(``rosgraph_msgs/Clock``, and every type with a ``std_msgs/Header`` first), so its stamp sits
at a fixed offset after the 4-byte encapsulation header (OMG DDS-XTypes 1.3, 7.6.3.1.2). The
recorder logs messages by it; the nodes use it to skip the states that are not guidance ticks
before paying for a deserialization.
"""

from __future__ import annotations

import struct

_INT32_UINT32 = {False: struct.Struct('>iI'), True: struct.Struct('<iI')}

# Representation identifiers (XTypes 1.3 Table 60, as Fast CDR numbers them) whose payload
# starts with the first member: CDR (0x0000 BE, 0x0001 LE) and PLAIN_CDR2 (0x0006, 0x0007).
# DELIMITED_CDR2 (0x0008, 0x0009) puts a 4-byte DHEADER first. Parameter lists have no fixed
# layout. The low bit is the endianness: 1 = little endian.
_FIRST_MEMBER_OFFSET = {0x0000: 4, 0x0001: 4, 0x0006: 4, 0x0007: 4, 0x0008: 8, 0x0009: 8}


def stamp_ns_from_cdr(data: bytes | bytearray | memoryview) -> int | None:
    """
    Return the leading ``builtin_interfaces/Time`` of a serialized message, in nanoseconds.

    For messages whose first field is a Time (``rosgraph_msgs/Clock``, every type with a
    ``std_msgs/Header`` first): ``sec`` (int32) and ``nanosec`` (uint32) follow the 4-byte
    encapsulation header, in the byte order the header's flag gives. None for data too short to
    hold them or an encapsulation without a fixed layout.
    """
    if len(data) < 4:
        return None
    representation = (data[0] << 8) | data[1]
    offset = _FIRST_MEMBER_OFFSET.get(representation)
    if offset is None or len(data) < offset + 8:
        return None
    sec, nanosec = _INT32_UINT32[bool(representation & 1)].unpack_from(data, offset)
    return sec * 1_000_000_000 + nanosec


_ENCAPSULATION_CDR_LE = b'\x00\x01\x00\x00'
_NS_PER_S = 1_000_000_000


def encode_flat(stamp_ns: int, frame_ids: tuple[str, ...], values: tuple[float, ...]) -> bytes:
    """
    Serialize (CDR, little endian) a message laid out as a Header, more strings, float64s.

    That is the layout of the inner loop's types, whose fields after the header are strings
    and then only float64s (Vector3, Point, Quaternion and the covariance arrays, all of fixed
    size): ``geometry_msgs/WrenchStamped`` (frame_id; force, torque: 6 values) and
    ``nav_msgs/Odometry`` (frame_id, child_frame_id; pose, its covariance, twist, its
    covariance: 85 values). The bytes are those rclpy's serializer gives (tested), at a
    fraction of its cost. Strings are 4-aligned, float64s 8-aligned from the payload's start.
    """
    sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
    parts = [_INT32_UINT32[True].pack(sec, nanosec)]
    position = 8
    for frame_id in frame_ids:
        raw = frame_id.encode() + b'\x00'
        pad = -position % 4
        parts.append(b'\x00' * pad + struct.pack('<I', len(raw)) + raw)
        position += pad + 4 + len(raw)
    parts.append(b'\x00' * (-position % 8) + struct.pack(f'<{len(values)}d', *values))
    return _ENCAPSULATION_CDR_LE + b''.join(parts)


def decode_flat(data: bytes | bytearray | memoryview, strings: int, count: int
                ) -> tuple[int, tuple[str, ...], tuple[float, ...]] | None:
    """
    (stamp ns, the ``strings`` frame ids, the ``count`` float64s) in :func:`encode_flat`'s layout.

    Plain CDR of either byte order; None for another encapsulation (XCDR2 aligns float64s
    to 4) or data too short for the layout: the caller then deserializes the usual way.
    """
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    little = bool(data[1])
    order = '<' if little else '>'
    sec, nanosec = _INT32_UINT32[little].unpack_from(data, 4)
    position = 8          # from the start of the payload, after the encapsulation header
    frame_ids = []
    for _ in range(strings):
        position += -position % 4
        if 4 + position + 4 > len(data):
            return None
        (size,) = struct.unpack_from(order + 'I', data, 4 + position)
        start = 4 + position + 4
        if size == 0 or start + size > len(data):
            return None
        frame_ids.append(bytes(data[start:start + size - 1]).decode('utf-8', 'replace'))
        position += 4 + size
    position += -position % 8
    if 4 + position + 8 * count > len(data):
        return None
    values = struct.unpack_from(f'{order}{count}d', data, 4 + position)
    return sec * _NS_PER_S + nanosec, tuple(frame_ids), values
