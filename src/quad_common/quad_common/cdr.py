"""Read the stamp of a serialized (CDR) message without deserializing it.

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
    """The leading ``builtin_interfaces/Time`` of a serialized message, in nanoseconds.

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
