"""
ZYX Euler angles, quaternions and rotation matrices (REP-103: FLU body, ENU world).

Body-to-world rotation R = Rz(yaw) Ry(pitch) Rx(roll). Quaternions are
(x, y, z, w) as in geometry_msgs/Quaternion.
"""

from __future__ import annotations

import math

Quaternion = tuple[float, float, float, float]
Euler = tuple[float, float, float]


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> Quaternion:
    """Quaternion (x, y, z, w) of the ZYX Euler angles."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quaternion(x: float, y: float, z: float, w: float) -> Euler:
    """ZYX Euler angles (roll, pitch, yaw) of a quaternion; normalises it first."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0 or not math.isfinite(norm):
        raise ValueError(f'quaternion ({x}, {y}, {z}, {w}): must be finite and non-zero')
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = 2.0 * (w * y - z * x)
    pitch = math.asin(max(-1.0, min(1.0, sin_pitch)))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_matrix(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """Body-to-world rotation matrix as three row tuples."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def rotation_matrix_from_quaternion(x: float, y: float, z: float,
                                    w: float) -> tuple[tuple[float, ...], ...]:
    """
    Body-to-world rotation matrix of a unit quaternion (x, y, z, w), as three row tuples.

    Plain arithmetic, so numpy arrays work element-wise too (the batched plant and its
    realism models call it with one array per component, bit for bit the scalar result).
    """
    return ((1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
            (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
            (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)))


def normalized_quaternion(x: float, y: float, z: float, w: float) -> Quaternion:
    """Return the quaternion scaled to unit norm (raises on a zero or non-finite one)."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0 or not math.isfinite(norm):
        raise ValueError(f'quaternion ({x}, {y}, {z}, {w}): must be finite and non-zero')
    return x / norm, y / norm, z / norm, w / norm


def euler_rates(roll: float, pitch: float, p: float, q: float, r: float) -> Euler:
    """Euler angle rates from body rates (singular at pitch = +-90 degrees)."""
    sr, cr = math.sin(roll), math.cos(roll)
    cp = math.cos(pitch)
    tp = math.tan(pitch)
    return (p + (q * sr + r * cr) * tp,
            q * cr - r * sr,
            (q * sr + r * cr) / cp)


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
