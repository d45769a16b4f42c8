"""
The attitude state a controller sees, built the same way in-process and in the node.

Both paths go through the IMU quaternion, so the in-process closed loop and the
DDS run see bit-identical inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

from quad_msgs_util.attitude_math import euler_from_quaternion, normalized_quaternion


@dataclass(frozen=True)
class AttitudeState:
    """
    ZYX Euler angles [rad] and body rates [rad/s] at ``time`` [s].

    ``orientation`` is the unit quaternion (x, y, z, w) the angles came from, when they
    came from one: laws on SO(3) use it, as it has no singularity at pitch +-90 degrees.
    """

    time: float
    roll: float
    pitch: float
    yaw: float
    p: float
    q: float
    r: float
    orientation: Optional[tuple[float, float, float, float]] = None

    @property
    def angles(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw)."""
        return self.roll, self.pitch, self.yaw

    @property
    def rates(self) -> tuple[float, float, float]:
        """(p, q, r)."""
        return self.p, self.q, self.r


def state_from_imu(time_ns: int, orientation: Sequence[float],
                   angular_velocity: Sequence[float]) -> AttitudeState:
    """
    Attitude state from an IMU reading: stamp [ns], quaternion (x, y, z, w), body rates.

    The stamp is taken in integer nanoseconds so that the node (message stamp) and
    the in-process loop compute the very same float time.
    """
    roll, pitch, yaw = euler_from_quaternion(*orientation)
    p, q, r = angular_velocity
    return AttitudeState(time_ns * 1e-9, roll, pitch, yaw, float(p), float(q), float(r),
                         normalized_quaternion(*(float(v) for v in orientation)))
