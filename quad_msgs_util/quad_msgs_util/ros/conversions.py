"""
Plain values to and from the standard messages the system uses.

Kept free of any plant or controller types so that both sides (and tools) share
one conversion per message.
"""

from __future__ import annotations

from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped

NANOSECONDS = 1_000_000_000


def time_message(seconds: float) -> Time:
    """builtin_interfaces/Time of a non-negative time in seconds (rounded to 1 ns)."""
    total = round(seconds * NANOSECONDS)
    return Time(sec=total // NANOSECONDS, nanosec=total % NANOSECONDS)


def time_from_nanoseconds(nanoseconds: int) -> Time:
    """builtin_interfaces/Time of an integer nanosecond count."""
    return Time(sec=nanoseconds // NANOSECONDS, nanosec=nanoseconds % NANOSECONDS)


def stamp_nanoseconds(stamp: Time) -> int:
    """Integer nanoseconds of a stamp: exact, comparable."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def stamp_seconds(stamp: Time) -> float:
    """Seconds of a stamp as a float."""
    return stamp.sec + stamp.nanosec * 1e-9


def vector3_stamped(stamp: Time, frame_id: str, values: Sequence[float]) -> Vector3Stamped:
    """geometry_msgs/Vector3Stamped from three numbers."""
    message = Vector3Stamped()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    v = message.vector
    v.x, v.y, v.z = (float(x) for x in values)
    return message


def vector3_values(message: Vector3Stamped) -> tuple[float, float, float]:
    """Return the three numbers of a Vector3Stamped."""
    v = message.vector
    return v.x, v.y, v.z


def wrench_stamped(stamp: Time, frame_id: str, thrust: float,
                   torque: Sequence[float]) -> WrenchStamped:
    """geometry_msgs/WrenchStamped: force.z = collective thrust, torque = body torques."""
    message = WrenchStamped()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    message.wrench.force.z = float(thrust)
    t = message.wrench.torque
    t.x, t.y, t.z = (float(v) for v in torque)
    return message


def joint_trajectory(axes: Sequence[str], times: Sequence[float],
                     positions: Sequence[Sequence[float]],
                     velocities: Sequence[Sequence[float]] | None = None,
                     start_ns: int = 0):  # noqa: ANN201 - trajectory_msgs/JointTrajectory
    """trajectory_msgs/JointTrajectory of attitude samples; stamp 0 = start on receipt."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    message = JointTrajectory()
    message.header.stamp = time_from_nanoseconds(start_ns)
    message.joint_names = list(axes)
    for index, t in enumerate(times):
        point = JointTrajectoryPoint()
        point.positions = [float(v) for v in positions[index]]
        if velocities is not None:
            point.velocities = [float(v) for v in velocities[index]]
        total = round(t * NANOSECONDS)
        point.time_from_start = Duration(sec=total // NANOSECONDS,
                                         nanosec=total % NANOSECONDS)
        message.points.append(point)
    return message
