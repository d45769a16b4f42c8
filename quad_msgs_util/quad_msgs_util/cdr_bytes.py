"""
Byte-level reading of classic CDR (XCDR1), shared by the control loop's codec and the analysis.

Only the standard library: :mod:`quad_msgs_util.ros.cdr_codec` (the nodes' hot path) imports it,
so it must not pull numpy or rosbags in; :mod:`quad_msgs_util.analysis.cdr_columns` uses the
same rules for its vectorised layouts.

The rules: a message starts with a 4-byte encapsulation header (``00 00`` big-endian,
``00 01`` little-endian, then two option bytes); every primitive is aligned to its own size
counted from the end of that header; a string is a uint32 length (NUL included), the bytes
and the NUL; a sequence is a uint32 count, then its elements.
"""

from __future__ import annotations

import struct

#: Bytes of the encapsulation header that precedes every CDR message.
ENCAPSULATION_SIZE = 4
#: Struct byte-order prefix of each classic-CDR encapsulation id (CDR_BE = 0, CDR_LE = 1).
BYTE_ORDERS = {0: '>', 1: '<'}
#: The encapsulation header of what the nodes send: little-endian, no options.
HEADER_LE = b'\x00\x01\x00\x00'


class CdrError(ValueError):
    """Bytes that are not a classic-CDR message of the expected type."""


def padding(position: int, size: int) -> int:
    """Bytes of padding that align ``position`` (from the buffer start) to ``size``."""
    return -(position - ENCAPSULATION_SIZE) % size


def align(position: int, size: int) -> int:
    """Return ``position`` moved forward to the next multiple of ``size`` (CDR alignment)."""
    return position + padding(position, size)


def byte_order(data: bytes) -> str:
    """Return the struct prefix ('<' or '>') of a classic-CDR message; raise CdrError else."""
    if len(data) < ENCAPSULATION_SIZE or data[0] != 0 or data[1] not in BYTE_ORDERS:
        raise CdrError(f'not classic CDR: encapsulation {bytes(data[:4]).hex() or "missing"} '
                       '(want 0000 or 0001)')
    return BYTE_ORDERS[data[1]]


def unpack(fmt: str, data: bytes, position: int, what: str) -> tuple:
    """``struct.unpack_from`` that says what was truncated (CdrError) instead of struct.error."""
    try:
        return struct.unpack_from(fmt, data, position)
    except struct.error:
        raise CdrError(f'{what} of {len(data)} bytes: truncated at byte {position}') from None


_UINT32 = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}


def read_uint32(order: str, data: bytes, position: int, what: str) -> tuple[int, int]:
    """Read an aligned uint32 (a length or count) at ``position``; return it and the end."""
    position += -(position - ENCAPSULATION_SIZE) % 4  # align(position, 4), inlined: hot path
    try:
        (value,) = _UINT32[order].unpack_from(data, position)
    except struct.error:
        raise CdrError(f'{what} of {len(data)} bytes: truncated at byte {position}') from None
    return value, position + 4


_HEADER = {'<': struct.Struct('<iII'), '>': struct.Struct('>iII')}


def read_stamped_header(data: bytes) -> tuple[str, int, int, int]:
    """
    Read a message that starts with a std_msgs/Header: byte order, stamp, offset after it.

    The frame_id is skipped (its length checked against the message's).
    """
    if len(data) < 16 or data[0] != 0 or data[1] not in BYTE_ORDERS:
        byte_order(data)  # raises the encapsulation error, if that is what is wrong
        raise CdrError(f'message of {len(data)} bytes: too short for a std_msgs/Header')
    order = BYTE_ORDERS[data[1]]
    sec, nanosec, length = _HEADER[order].unpack_from(data, 4)
    if 16 + length > len(data):
        raise CdrError(f'frame_id of {length} bytes at byte 16: beyond the {len(data)}-byte '
                       'message')
    return order, sec, nanosec, 16 + length


def read_sequence_length(order: str, data: bytes, position: int, limit: int,
                         what: str) -> tuple[int, int]:
    """Read a sequence's element count (at most ``limit``); return it and where they start."""
    count, position = read_uint32(order, data, position, what)
    if count > limit:
        raise CdrError(f'{what} sequence of {count} elements: more than {limit}')
    return count, position
