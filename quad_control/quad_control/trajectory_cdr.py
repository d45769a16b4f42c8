"""
Read a serialized trajectory_msgs/JointTrajectory straight into numpy arrays, size first.

Issue #12.2: rclpy took 4.1 s to deserialise a 200,000-point trajectory (and 0.4 s for 20,000)
in the control thread, so the motor commands stopped and the plant went into its failsafe.
The controller now takes the trajectory topic raw and reads it here:

1. the header, the joint names and the *number* of points, from a few bytes at the front:
   a message with more than ``max_points`` points (or more than three joint names) is
   refused from that count, before anything else of it is read;
2. the points with numpy, not one by one: every point of a well-formed trajectory has the
   same numbers of positions, velocities, accelerations and efforts, so its fields sit at
   offsets that repeat with a period of one or two points (CDR aligns doubles to 8 bytes,
   so a point can shift the next one by 4). The offsets of every point are computed from
   the first ones, and every point's lengths are checked at those offsets in one vectorised
   comparison; a point that differs is reported (``lengths``) with its index.

Layout: classic CDR (XCDR1), either byte order, primitives aligned to their size from the end
of the 4-byte encapsulation header, empty sequences not aligned (what Fast DDS and rclpy
write). Bytes that are no such message raise :class:`TrajectoryCdrError` and the caller may
fall back to rclpy's deserializer (XCDR2) within a byte budget. Pure: numpy, struct and the
standard-library quad_msgs_util.cdr_bytes (its alignment and uint32 reader) only.
"""

from __future__ import annotations

import struct
from typing import NamedTuple, Optional

import numpy as np
from quad_msgs_util.cdr_bytes import BYTE_ORDERS, CdrError, padding, read_uint32

#: A point's four sequences (positions, velocities, accelerations, effort), then its Duration.
FIELDS = ('positions', 'velocities', 'accelerations', 'effort')
MAX_JOINT_NAMES = 3  # roll, pitch, yaw: any more cannot be valid
MAX_NAME_BYTES = 256  # a joint name longer than this is not roll/pitch/yaw either
MIN_POINT_BYTES = 24  # four sequence lengths and a Duration


class TrajectoryCdrError(CdrError):
    """Bytes that are not a classic-CDR JointTrajectory (the caller may try rclpy's reader)."""


class TrajectoryTooLarge(ValueError):
    """A trajectory with more points than allowed: refused from its count, nothing decoded."""

    def __init__(self, points: int, limit: int) -> None:
        super().__init__(f'trajectory of {points} points: more than max_trajectory_points '
                         f'{limit}')
        self.points = points
        self.limit = limit


class IrregularPoints(ValueError):
    """Points that do not all have the same sequence lengths (index and field in the text)."""


class TrajectoryArrays(NamedTuple):
    """What the controller uses of a JointTrajectory, as arrays."""

    stamp_ns: int
    joint_names: list[str]
    times: np.ndarray  # (N,) s: sec + nanosec * 1e-9, as the message object would give
    positions: np.ndarray  # (N, len(positions of each point))
    velocities: np.ndarray  # (N, len(velocities)): width 0 when the points carry none


def _u32(order: str, data: bytes, position: int) -> tuple[int, int]:
    """Read the aligned uint32 at ``position``; return it and the end (TrajectoryCdrError)."""
    try:
        return read_uint32(order, data, position, 'JointTrajectory')
    except CdrError as error:
        raise TrajectoryCdrError(str(error)) from None


def _skip_string(order: str, data: bytes, position: int) -> tuple[int, bytes]:
    """Return the end of the CDR string at ``position`` and its first MAX_NAME_BYTES bytes."""
    length, position = _u32(order, data, position)
    if length < 1 or position + length > len(data):
        raise TrajectoryCdrError(f'JointTrajectory string of {length} bytes at byte '
                                 f'{position}: beyond the {len(data)}-byte message')
    return position + length, bytes(data[position:position + min(length - 1, MAX_NAME_BYTES)])


def _layout(lengths: tuple[int, int, int, int], start: int
            ) -> tuple[list[int], list[int], int, int]:
    """Offsets (from ``start``) of the four lengths and data, of the Duration; the size."""
    position = start
    length_at, data_at = [], []
    for count in lengths:
        position += padding(position, 4)
        length_at.append(position - start)
        position += 4
        if count:
            position += padding(position, 8)
        data_at.append(position - start)
        position += 8 * count
    position += padding(position, 4)
    duration_at = position - start
    return length_at, data_at, duration_at, duration_at + 8


def read_header(data: bytes, max_points: int) -> tuple[str, int, list[str], int, int]:
    """
    Byte order, stamp, joint names, point count and the offset of the first point.

    Raises TrajectoryTooLarge for more than ``max_points`` points, IrregularPoints for more
    than MAX_JOINT_NAMES names (their count is all that is read), TrajectoryCdrError for
    bytes that are not classic CDR.
    """
    if len(data) < 16 or data[0] != 0 or data[1] not in BYTE_ORDERS:
        raise TrajectoryCdrError(f'not classic CDR: encapsulation '
                                 f'{bytes(data[:4]).hex() or "missing"} (want 0000 or 0001)')
    order = BYTE_ORDERS[data[1]]
    sec, nanosec = struct.unpack_from(f'{order}iI', data, 4)
    position, _ = _skip_string(order, data, 12)  # frame_id
    count, position = _u32(order, data, position)
    if count > MAX_JOINT_NAMES:
        raise IrregularPoints(f'{count} joint names: must be distinct names from roll, '
                              'pitch, yaw')
    names = []
    for _ in range(count):
        position, raw = _skip_string(order, data, position)
        names.append(raw.decode('utf-8', 'replace'))
    points, position = _u32(order, data, position)
    if points > max_points:
        raise TrajectoryTooLarge(points, max_points)
    if points * MIN_POINT_BYTES > len(data) - position:
        raise TrajectoryCdrError(f'JointTrajectory of {points} points in {len(data)} bytes: '
                                 'truncated')
    return order, sec * 1_000_000_000 + nanosec, names, points, position


def _first_lengths(order: str, data: bytes, start: int) -> tuple[int, int, int, int]:
    """Read the four sequence lengths of the point at ``start`` one by one."""
    lengths: list[int] = []
    position = start
    for _ in FIELDS:
        count, position = _u32(order, data, position)
        if count > len(data):
            raise TrajectoryCdrError(f'JointTrajectory sequence of {count} doubles at byte '
                                     f'{position}: beyond the {len(data)}-byte message')
        if count:
            position += padding(position, 8)
        position += 8 * count
        lengths.append(count)
    return tuple(lengths)  # type: ignore[return-value]


def read_trajectory(data: bytes, max_points: int) -> TrajectoryArrays:
    """Read a serialized JointTrajectory (see the module docstring for what raises what)."""
    order, stamp_ns, names, count, start = read_header(data, max_points)
    empty = np.zeros((0, 0))
    if count == 0:
        return TrajectoryArrays(stamp_ns, names, np.zeros(0), empty, empty)
    lengths = _first_lengths(order, data, start)
    # The layout of a point depends on its lengths and on its start modulo 8 (from the CDR
    # origin): with the same lengths everywhere, the class of the next start follows from
    # the class of this one. Class of the first point, then a fixed point or a 2-cycle.
    layouts = {c: _layout(lengths, 4 + c) for c in (0, 4)}
    classes = [(start - 4) % 8]
    for _ in range(min(count, 3) - 1):
        c = classes[-1]
        classes.append((c + layouts[c][3]) % 8)
    sequence = np.empty(count, dtype=np.int64)
    sequence[:len(classes)] = classes
    if count > 3:
        if classes[2] == classes[1]:
            sequence[3:] = classes[1]
        else:  # alternating (then point 2 is like point 0, point 3 like point 1)
            sequence[3::2] = classes[1]
            sequence[4::2] = classes[2]
    sizes = np.where(sequence == 0, layouts[0][3], layouts[4][3])
    starts = start + np.concatenate(([0], np.cumsum(sizes[:-1])))
    words = np.frombuffer(data, dtype=f'{order}u4', count=len(data) // 4)
    doubles = np.frombuffer(data, dtype=f'{order}f8', offset=4, count=(len(data) - 4) // 8)
    zero = sequence == 0

    def at(table_index: int, field: Optional[int] = None) -> np.ndarray:
        """Absolute offset, per point, of a layout entry (0 lengths, 1 data, 2 duration)."""
        if field is None:
            return starts + np.where(zero, layouts[0][table_index], layouts[4][table_index])
        return starts + np.where(zero, layouts[0][table_index][field],  # type: ignore
                                 layouts[4][table_index][field])  # type: ignore

    for field, expected in enumerate(lengths):
        # A point with other lengths moves every later one: check what lies inside the bytes
        # first (an irregular message is reported as such, not as truncated).
        offsets = at(0, field)
        inside = offsets + 4 <= len(data)
        found = np.full(count, expected, dtype=np.int64)
        found[inside] = words[offsets[inside] // 4]
        wrong = np.flatnonzero(found != expected)
        if wrong.size:
            index = int(wrong[0])
            what = FIELDS[field]
            if field == 1 and 0 in (expected, int(found[index])):
                raise IrregularPoints('trajectory: velocities on some points only: give them '
                                      'on every point or on none')
            raise IrregularPoints(f'trajectory point {index}: {int(found[index])} {what}, '
                                  f'point 0 has {expected}: every point must have as many')

    end = int(starts[-1] + sizes[-1])
    if end > len(data):
        raise TrajectoryCdrError(f'JointTrajectory of {count} points: needs {end} bytes, has '
                                 f'{len(data)}')

    def matrix(field: int) -> np.ndarray:
        width = lengths[field]
        if not width:
            return np.zeros((count, 0))
        first = (at(1, field) - 4) // 8
        return doubles[first[:, None] + np.arange(width)].astype(np.float64)

    duration = at(2) // 4
    seconds = words[duration].astype(np.int64)
    seconds = np.where(seconds >= 2**31, seconds - 2**32, seconds)  # int32 sec
    times = seconds.astype(np.float64) + words[duration + 1].astype(np.float64) * 1e-9
    return TrajectoryArrays(stamp_ns, names, times, matrix(0), matrix(1))
