"""
The control loop's direct CDR codec agrees with rclpy's serializer both ways.

Encoders: rclpy deserializes our bytes into exactly the message rclpy would have built, and
they are as long as rclpy's own (padding bytes are not compared: Fast CDR leaves them
uninitialised). Decoders: they read exactly what rclpy serialized, in either byte order,
and reject truncated or foreign bytes with CdrError.
"""

from __future__ import annotations

import random
import struct

import pytest

pytest.importorskip('rclpy')

from quad_msgs_util.ros.cdr_codec import (CdrError, decode_imu, decode_joint_state,  # noqa: E402
                                          ImuEncoder, JointStateEncoder)
from quad_msgs_util.ros.conversions import time_from_nanoseconds  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

FRAMES = ['', 'a', 'imu', 'base_link', 'abcdefg', 'abcdefgh', 'vehicle_7/base_link']


def imu_message(stamp, frame_id, orientation, angular_velocity, linear_acceleration,
                variances=(0.0, 0.0, 0.0)) -> Imu:
    """Build the Imu as an rclpy message, field by field: what the encoder must match."""
    message = Imu()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    o = message.orientation
    o.x, o.y, o.z, o.w = orientation
    w = message.angular_velocity
    w.x, w.y, w.z = angular_velocity
    a = message.linear_acceleration
    a.x, a.y, a.z = linear_acceleration
    for field, variance in zip(('orientation_covariance', 'angular_velocity_covariance',
                                'linear_acceleration_covariance'), variances):
        setattr(message, field, [variance, 0.0, 0.0, 0.0, variance, 0.0, 0.0, 0.0, variance])
    return message


def _random_imu_values(rng: random.Random) -> tuple:
    stamp_ns = rng.randrange(0, 2**31 * 10**9)
    orientation = tuple(rng.uniform(-1, 1) for _ in range(4))
    rates = tuple(rng.uniform(-50, 50) for _ in range(3))
    force = tuple(rng.uniform(-30, 30) for _ in range(3))
    return stamp_ns, orientation, rates, force


@pytest.mark.parametrize('frame_id', FRAMES)
def test_imu_encoder_gives_what_rclpy_serializes(frame_id: str) -> None:
    rng = random.Random(frame_id)
    for variances in ((0.0, 0.0, 0.0), (1e-4, 2e-3, 0.05)):
        stamp_ns, orientation, rates, force = _random_imu_values(rng)
        expected = imu_message(time_from_nanoseconds(stamp_ns), frame_id, orientation, rates,
                               force, variances)
        ours = ImuEncoder(frame_id, variances).encode(stamp_ns, orientation, rates, force)
        assert deserialize_message(ours, Imu) == expected
        assert len(ours) == len(serialize_message(expected))


@pytest.mark.parametrize('frame_id', FRAMES)
def test_decode_imu_reads_rclpy_bytes(frame_id: str) -> None:
    rng = random.Random(frame_id + 'decode')
    stamp_ns, orientation, rates, force = _random_imu_values(rng)
    message = imu_message(time_from_nanoseconds(stamp_ns), frame_id, orientation, rates, force)
    reading = decode_imu(serialize_message(message))
    assert reading.stamp_ns == stamp_ns
    assert reading.orientation == orientation
    assert reading.angular_velocity == rates
    assert reading.linear_acceleration == force


def test_decode_imu_reads_big_endian() -> None:
    """Big-endian CDR (encapsulation 0000), built by hand for frame 'base_link'."""
    values = [float(i) for i in range(37)]
    data = struct.pack('>4siII10s2x37d', b'\x00\x00\x00\x00', 12, 345, 10, b'base_link\x00',
                       *values)
    reading = decode_imu(data)
    assert reading.stamp_ns == 12 * 10**9 + 345
    assert reading.orientation == tuple(values[0:4])
    assert reading.angular_velocity == tuple(values[13:16])
    assert reading.linear_acceleration == tuple(values[25:28])


@pytest.mark.parametrize('names', [('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'), ('a',),
                                   ('ab', 'c', 'defgh'), ('joint_with_a_long_name', 'x'), ()])
def test_joint_state_encoder_gives_what_rclpy_serializes(names: tuple) -> None:
    rng = random.Random(' '.join(names))
    stamp_ns = rng.randrange(0, 2**31 * 10**9)
    velocity = [rng.uniform(-1e3, 1e3) for _ in names]
    effort = [rng.uniform(-12, 12) for _ in names]
    expected = JointState(name=list(names), velocity=velocity, effort=effort)
    expected.header.stamp = time_from_nanoseconds(stamp_ns)
    ours = JointStateEncoder(names).encode(stamp_ns, velocity, effort)
    assert deserialize_message(ours, JointState) == expected
    # rclpy's buffer may end with up to 8 bytes of alignment slack; the message is ours
    assert 0 <= len(serialize_message(expected)) - len(ours) <= 8
    with pytest.raises(ValueError, match='must have'):
        JointStateEncoder(names).encode(stamp_ns, velocity + [1.0], effort)


def test_decode_joint_state_reads_every_field_of_rclpy_bytes() -> None:
    rng = random.Random(3)
    for _ in range(200):
        count = rng.randrange(0, 6)
        message = JointState(
            name=[''.join(rng.choice('abc_1') for _ in range(rng.randrange(0, 12)))
                  for _ in range(count)],
            position=[rng.uniform(-9, 9) for _ in range(rng.randrange(0, 4))],
            velocity=[rng.uniform(-9, 9) for _ in range(rng.randrange(0, 4))],
            effort=[rng.uniform(-9, 9) for _ in range(rng.randrange(0, 6))])
        message.header.frame_id = 'f' * rng.randrange(0, 9)
        message.header.stamp = time_from_nanoseconds(rng.randrange(0, 10**15))
        reading = decode_joint_state(serialize_message(message))
        assert reading.stamp_ns == message.header.stamp.sec * 10**9 \
            + message.header.stamp.nanosec
        assert reading.name == list(message.name)
        assert list(reading.position) == list(message.position)
        assert list(reading.velocity) == list(message.velocity)
        assert list(reading.effort) == list(message.effort)


def test_truncated_and_foreign_bytes_raise_cdr_error() -> None:
    imu = ImuEncoder('base_link').encode(1, (0.0, 0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3)
    joints = JointStateEncoder(('rotor_1', 'rotor_2')).encode(1, [1.0, 2.0], [3.0, 4.0])
    for data, decode in ((imu, decode_imu), (joints, decode_joint_state)):
        decode(data)
        for cut in range(len(data)):
            with pytest.raises(CdrError):
                decode(data[:cut])
        with pytest.raises(CdrError, match='encapsulation'):
            decode(b'\x00\x07\x00\x00' + data[4:])  # XCDR2: left to rclpy
    huge = bytearray(joints)
    huge[20:24] = struct.pack('<I', 10**6)  # the name count, after frame_id '' and padding
    with pytest.raises(CdrError, match='more than'):
        decode_joint_state(bytes(huge))


# -- the shared byte-level rules (quad_msgs_util.cdr_bytes) ----------------------------------
def test_alignment_counts_from_the_end_of_the_encapsulation_header() -> None:
    from quad_msgs_util.cdr_bytes import align, padding
    # Offsets 4..12 of the buffer are 0..8 of the CDR stream.
    assert [align(p, 8) for p in range(4, 14)] == [4, 12, 12, 12, 12, 12, 12, 12, 12, 20]
    assert [padding(p, 4) for p in range(4, 9)] == [0, 3, 2, 1, 0]
    assert all(padding(p, 1) == 0 for p in range(4, 20))


def test_byte_reader_helpers_report_what_and_where() -> None:
    from quad_msgs_util.cdr_bytes import byte_order, read_sequence_length, read_uint32
    assert byte_order(b'\x00\x01\x00\x00') == '<' and byte_order(b'\x00\x00\x00\x00') == '>'
    with pytest.raises(CdrError, match='encapsulation missing'):
        byte_order(b'')
    data = b'\x00\x01\x00\x00' + b'\x01' + b'\x00' * 3 + struct.pack('<I', 7)
    assert read_uint32('<', data, 5, 'X') == (7, 12)  # aligned from 5 to 8
    with pytest.raises(CdrError, match='X of 12 bytes: truncated at byte 12'):
        read_uint32('<', data, 9, 'X')
    with pytest.raises(CdrError, match='X sequence of 7 elements: more than 6'):
        read_sequence_length('<', data, 8, 6, 'X')


def test_the_analysis_reads_with_the_same_rules() -> None:
    """cdr_columns lays messages out with cdr_bytes (no alignment code of its own)."""
    pytest.importorskip('numpy')
    from quad_msgs_util import cdr_bytes
    from quad_msgs_util.analysis import cdr_columns
    assert cdr_columns.align is cdr_bytes.align
    assert not hasattr(cdr_columns, '_align')


def test_the_codec_pulls_in_neither_numpy_nor_rosbags() -> None:
    """The control loop's codec stays light: importing it loads no numpy or rosbags."""
    import subprocess
    import sys
    code = ('import sys, quad_msgs_util.ros.cdr_codec, quad_msgs_util.cdr_bytes; '
            "print(sorted(m for m in ('numpy', 'rosbags') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == '[]'
