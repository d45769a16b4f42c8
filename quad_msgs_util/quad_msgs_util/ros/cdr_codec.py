"""
The two messages of the control loop, sensor_msgs/Imu and sensor_msgs/JointState, as CDR bytes.

Every control cycle the plant publishes an Imu and the controller answers with a JointState.
Going through rclpy's message objects costs, per message, a Python object tree (18 us for an
Imu) and a conversion to C (8 us) on the sender, and the reverse conversion (29 us) on the
receiver; on this machine that was a fifth of the cycle's CPU. The nodes instead publish bytes
packed here with one precompiled ``struct`` (``Publisher.publish`` accepts serialized
messages) and take their inputs raw and read them here. The bytes are exactly what rclpy
would send for the same message (a test compares them with ``serialize_message``), so every
other subscriber, recorder and ``ros2 topic echo`` sees the standard types.

Layout: classic CDR (XCDR1) with its 4-byte encapsulation header, which is what ROS 2 Jazzy's
rmw implementations use; primitives are aligned to their size counted from the end of that
header. Readers accept both byte orders; anything else (XCDR2, truncated data) raises
:class:`CdrError`, and the nodes then fall back to rclpy's deserializer. The byte-level rules
(alignment, encapsulation, lengths) are :mod:`quad_msgs_util.cdr_bytes`, which the bag
analysis shares.
"""

from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

from quad_msgs_util.cdr_bytes import (CdrError, HEADER_LE, padding,
                                      read_sequence_length, read_stamped_header, read_uint32,
                                      unpack)

__all__ = ['CdrError', 'decode_imu', 'decode_joint_state', 'HEADER_LE', 'ImuEncoder',
           'ImuReading', 'JointStateEncoder', 'JointStateReading', 'MAX_SEQUENCE',
           'NANOSECONDS']

NANOSECONDS = 1_000_000_000
MAX_SEQUENCE = 4096  # a JointState with more joints than this is not a motor command


def _string(text: str, position: int) -> tuple[bytes, int]:
    """CDR of a string at ``position`` (length with NUL, bytes, NUL); return it and the end."""
    encoded = text.encode('utf-8') + b'\x00'
    pad = padding(position, 4)
    block = b'\x00' * pad + struct.pack('<I', len(encoded)) + encoded
    return block, position + len(block)


def _header_block(frame_id: str) -> tuple[bytes, int]:
    """Return the constant part of a std_msgs/Header after its stamp, and where it ends."""
    return _string(frame_id, 12)


# -- sensor_msgs/Imu ---------------------------------------------------------------------------
class ImuReading(NamedTuple):
    """The fields of an Imu the controller uses."""

    stamp_ns: int
    orientation: tuple[float, float, float, float]  # x, y, z, w
    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]


class ImuEncoder:
    """Serializes Imu messages of one frame with constant diagonal covariances (REP-145)."""

    def __init__(self, frame_id: str, variances: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        frame, end = _header_block(frame_id)
        pad = padding(end, 8)
        self._struct = struct.Struct(f'<4siI{len(frame) + pad}s4d9d3d9d3d9d')
        self._frame = frame + b'\x00' * pad
        self._covariances = [tuple(float(v) if i in (0, 4, 8) else 0.0 for i in range(9))
                             for v in variances]

    def encode(self, stamp_ns: int, orientation: Sequence[float],
               angular_velocity: Sequence[float], linear_acceleration: Sequence[float]) -> bytes:
        """Return the serialized Imu (orientation x, y, z, w)."""
        orientation_cov, rate_cov, acceleration_cov = self._covariances
        return self._struct.pack(
            HEADER_LE, stamp_ns // NANOSECONDS, stamp_ns % NANOSECONDS, self._frame,
            *orientation, *orientation_cov, *angular_velocity, *rate_cov,
            *linear_acceleration, *acceleration_cov)


def decode_imu(data: bytes) -> ImuReading:
    """Read stamp, orientation, angular velocity and linear acceleration of a serialized Imu."""
    order, sec, nanosec, position = read_stamped_header(data)
    position += padding(position, 8)
    values = unpack(f'{order}37d', data, position, 'Imu')  # every field: none truncated
    return ImuReading(sec * NANOSECONDS + nanosec, values[0:4], values[13:16], values[25:28])


# -- sensor_msgs/JointState --------------------------------------------------------------------
class JointStateReading(NamedTuple):
    """A JointState as plain values."""

    stamp_ns: int
    name: list[str]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class JointStateEncoder:
    """Serializes JointStates of fixed joint names: velocity and effort given, position empty."""

    def __init__(self, names: Sequence[str], frame_id: str = '') -> None:
        block, position = _header_block(frame_id)
        parts = [block]
        pad = padding(position, 4)
        parts.append(b'\x00' * pad + struct.pack('<I', len(names)))
        position += pad + 4
        for name in names:
            encoded, position = _string(name, position)
            parts.append(encoded)
        count = len(names)
        # position: empty sequence (no element, so no alignment); velocity: count, doubles
        pad = padding(position, 4)
        parts.append(b'\x00' * pad + struct.pack('<II', 0, count))
        position += pad + 8
        pad = padding(position, 8) if count else 0
        parts.append(b'\x00' * pad)
        position += pad + 8 * count
        middle = b''.join(parts)
        pad = padding(position, 4)
        effort_count = b'\x00' * pad + struct.pack('<I', count)
        position += pad + 4
        pad = padding(position, 8) if count else 0
        effort_count += b'\x00' * pad
        self._count = count
        self._struct = struct.Struct(f'<4siI{len(middle)}s{count}d{len(effort_count)}s{count}d')
        self._middle = middle
        self._effort_count = effort_count

    def encode(self, stamp_ns: int, velocity: Sequence[float],
               effort: Sequence[float]) -> bytes:
        """Return the serialized JointState; one velocity and one effort per name."""
        if len(velocity) != self._count or len(effort) != self._count:
            raise ValueError(f'joint state with {len(velocity)} velocities and {len(effort)} '
                             f'efforts: must have {self._count} each')
        return self._struct.pack(HEADER_LE, stamp_ns // NANOSECONDS, stamp_ns % NANOSECONDS,
                                 self._middle, *velocity, self._effort_count, *effort)


def decode_joint_state(data: bytes) -> JointStateReading:
    """Read every field of a serialized JointState (frame_id skipped)."""
    order, sec, nanosec, position = read_stamped_header(data)
    count, position = read_sequence_length(order, data, position, MAX_SEQUENCE, 'JointState')
    names = []
    for _ in range(count):
        length, position = read_uint32(order, data, position, 'JointState')
        if length < 1 or position + length > len(data):
            raise CdrError(f'JointState name of {length} bytes at byte {position}: beyond the '
                           f'{len(data)}-byte message')
        names.append(data[position:position + length - 1].decode('utf-8', 'replace'))
        position += length
    arrays = []
    for _ in range(3):  # position, velocity, effort
        count, position = read_sequence_length(order, data, position, MAX_SEQUENCE,
                                               'JointState')
        if count:
            position += padding(position, 8)
            arrays.append(unpack(f'{order}{count}d', data, position, 'JointState'))
            position += 8 * count
        else:
            arrays.append(())
    return JointStateReading(sec * NANOSECONDS + nanosec, names, *arrays)
