"""
The frames of one simulated vehicle and what places them: transforms, rotor angles, pose, arrows.

No ROS here: :mod:`quad_plant.plant_visualization` turns these plain values into messages, and
the unit tests (quad_plant/test/test_vehicle_frames.py) check them against the plant's state.

Frames (REP-105 names, each with the vehicle's prefix, so several vehicles share one TF tree):

* ``<prefix>odom``: the world frame (ENU), the vehicle's start; ``world_frame_id`` names it.
* ``<prefix>base_link``: the body (FLU) at the centre of mass; ``frame_id`` names it.
* ``<prefix>stand`` (test-stand mode only): the stand's pivot, fixed under ``odom`` at its
  origin (a static transform, identity): the stand holds the centre of mass there, so
  ``stand -> base_link`` is the attitude alone.
* ``<prefix>rotor_1`` .. ``<prefix>rotor_4`` (:data:`quad_msgs_util.interface.ROTOR_NAMES`):
  one per rotor hub, children of ``base_link`` through continuous joints
  ``<prefix>rotor_N_joint`` at the arm positions of the "+" layout (rotor 1 front, 2 right,
  3 rear, 4 left, docs/PHYSICS.md). Each joint's axis is the rotor's spin vector (+z for rotors
  1 and 3, -z for 2 and 4), so a joint's position grows with its rotor's speed.

Free flight: ``odom -> base_link`` is the position and the attitude. Test stand:
``odom -> stand`` (static) and ``stand -> base_link`` = the attitude.

The prefix (:func:`frame_prefix`) is by default the node's namespace without its leading slash,
plus ``/`` (namespace ``/v0`` gives ``v0/``; the root namespace gives none, so a single vehicle
keeps the plain ``odom`` and ``base_link``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Protocol, Sequence

from quad_msgs_util.attitude_math import rotation_matrix
# The frame-prefix rule is the interface's, shared with the controller (re-exported here).
from quad_msgs_util.interface import AUTO_PREFIX, frame_prefix, ROTOR_NAMES  # noqa: F401

STAND = 'stand'
MODES = ('attitude', 'free_flight')
#: Spin direction of each rotor along body +z (rotors 1 and 3 counter-clockwise from above).
ROTOR_SPIN = (1.0, -1.0, 1.0, -1.0)
#: Unit arm directions in the body (FLU) frame, in the mixer's rotor order.
ARM_DIRECTIONS = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0))
_TWO_PI = 2.0 * math.pi

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
IDENTITY: Quaternion = (0.0, 0.0, 0.0, 1.0)


class Snapshot(Protocol):
    """What is read of the plant's state (:class:`quad_plant.simulation.PlantState`)."""

    time_ns: int
    orientation: Quaternion
    rotor_speeds: tuple[float, float, float, float]
    position: Vector
    thrust_coefficient: float


@dataclass(frozen=True)
class VehicleFrames:
    """The prefixed frame, link and joint names of one vehicle."""

    prefix: str
    world: str
    stand: str
    body: str
    rotors: tuple[str, ...]
    joints: tuple[str, ...]

    @classmethod
    def named(cls, prefix: str = '', world: str = 'odom',
              body: str = 'base_link') -> 'VehicleFrames':
        """Return the frames with ``prefix`` put before every name."""
        return cls(prefix=prefix, world=prefix + world, stand=prefix + STAND,
                   body=prefix + body, rotors=tuple(prefix + name for name in ROTOR_NAMES),
                   joints=tuple(f'{prefix}{name}_joint' for name in ROTOR_NAMES))


@dataclass(frozen=True)
class Transform:
    """One transform parent -> child at a stamp: p_parent = rotation * p_child + translation."""

    stamp_ns: int
    parent: str
    child: str
    translation: Vector
    rotation: Quaternion  # x, y, z, w


def rotor_positions(arm_length: float) -> tuple[Vector, ...]:
    """Rotor hub positions in the body frame [m], in the mixer's rotor order."""
    return tuple((arm_length * x, arm_length * y, 0.0) for x, y in ARM_DIRECTIONS)


def rotate(q: Quaternion, v: Sequence[float]) -> Vector:
    """Rotate vector ``v`` by the unit quaternion ``q`` (x, y, z, w): body to world."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v; v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def spin_rotation(angle: float, spin: float) -> Quaternion:
    """Quaternion of a rotation by ``angle`` about ``spin`` * z (spin = +1 or -1)."""
    half = 0.5 * angle
    return (0.0, 0.0, spin * math.sin(half), math.cos(half))


class RotorAngles:
    """
    The four rotor joint angles, integrated from the rotor speeds over the plant's time.

    The state has the speeds, not the angles, so each update adds the trapezoid of the speeds
    between the previous snapshot's time and this one's (simulated time, so a lockstep run
    gives the same angles every time); a state published twice (same time) or an earlier time
    adds nothing. Angles are wrapped to [-pi, pi) to keep their precision in long runs.
    """

    def __init__(self) -> None:
        self.angles: list[float] = [0.0, 0.0, 0.0, 0.0]
        self._time_ns: int | None = None
        self._speeds: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def update(self, time_ns: int, speeds: Sequence[float]) -> list[float]:
        """Advance to ``time_ns`` with the rotor ``speeds`` [rad/s] there; return the angles."""
        if self._time_ns is not None and time_ns > self._time_ns:
            dt = (time_ns - self._time_ns) * 1e-9
            angles = self.angles
            for i in range(4):
                angle = angles[i] + 0.5 * (self._speeds[i] + speeds[i]) * dt
                angles[i] = (angle + math.pi) % _TWO_PI - math.pi
        if self._time_ns is None or time_ns >= self._time_ns:
            self._time_ns = time_ns
            self._speeds = tuple(speeds)
        return self.angles


class VehicleTransforms:
    """
    The transforms of one vehicle from its state: the static ones and the ones of each state.

    ``rotor_tf``: include ``base_link -> rotor_N`` (the joint angles) in :meth:`dynamic`; off
    when robot_state_publisher computes them from the joint states instead.
    """

    def __init__(self, frames: VehicleFrames, arm_length: float, mode: str,
                 rotor_tf: bool = True) -> None:
        if mode not in MODES:
            raise ValueError(f'mode = {mode!r}: must be one of {", ".join(MODES)}')
        self.frames = frames
        self.free_flight = mode == 'free_flight'
        self.rotor_tf = rotor_tf
        self.positions = rotor_positions(arm_length)
        #: The parent of base_link: odom in free flight, the stand's pivot on the stand.
        self.body_parent = frames.world if self.free_flight else frames.stand

    def static(self, stamp_ns: int) -> list[Transform]:
        """Return the transforms that never change: ``odom -> stand`` on the test stand."""
        if self.free_flight:
            return []
        return [Transform(stamp_ns, self.frames.world, self.frames.stand, (0.0, 0.0, 0.0),
                          IDENTITY)]

    def dynamic(self, stamp_ns: int, snapshot: Snapshot,
                angles: Sequence[float]) -> list[Transform]:
        """Return the body transform (and the rotors', with ``rotor_tf``) of one state."""
        position = snapshot.position if self.free_flight else (0.0, 0.0, 0.0)
        frames = self.frames
        transforms = [Transform(stamp_ns, self.body_parent, frames.body, tuple(position),
                                tuple(snapshot.orientation))]
        if self.rotor_tf:
            for i in range(4):
                transforms.append(Transform(stamp_ns, frames.body, frames.rotors[i],
                                            self.positions[i],
                                            spin_rotation(angles[i], ROTOR_SPIN[i])))
        return transforms


def world_pose(snapshot: Snapshot, free_flight: bool) -> tuple[Vector, Quaternion]:
    """
    Return the vehicle's pose in the world frame (``odom``): position and attitude.

    On the test stand the position is the stand's pivot, the origin of ``odom``.
    """
    position = tuple(snapshot.position) if free_flight else (0.0, 0.0, 0.0)
    return position, tuple(snapshot.orientation)  # type: ignore[return-value]


@dataclass(frozen=True)
class ThrustArrow:
    """One rotor's thrust as an arrow in the world frame: from the hub along the body +z."""

    rotor: int  # 0..3, the mixer's order
    thrust: float  # N
    start: Vector
    end: Vector


def thrust_scale(arm_length: float, mass: float, gravity: float) -> float:
    """
    Return the arrow length per newton [m/N]: one rotor's hover thrust is an arm long.

    So the arrows read the same on any vehicle; without gravity (no hover) 0.1 m/N.
    """
    hover = mass * gravity / 4.0
    return arm_length / hover if hover > 0.0 else 0.1


def thrust_arrows(snapshot: Snapshot, positions: Sequence[Vector], scale: float,
                  free_flight: bool) -> list[ThrustArrow]:
    """Return each rotor's thrust b w^2 [N] as an arrow of ``scale`` m/N in the world frame."""
    origin, q = world_pose(snapshot, free_flight)
    b = snapshot.thrust_coefficient
    arrows = []
    for i, speed in enumerate(snapshot.rotor_speeds):
        thrust = b * speed * speed
        hub = rotate(q, positions[i])
        tip = rotate(q, (positions[i][0], positions[i][1], positions[i][2] + thrust * scale))
        arrows.append(ThrustArrow(i, thrust,
                                  tuple(o + h for o, h in zip(origin, hub)),  # type: ignore
                                  tuple(o + t for o, t in zip(origin, tip))))  # type: ignore
    return arrows


def reference_axes(origin: Sequence[float], roll: float, pitch: float, yaw: float,
                   length: float) -> list[tuple[Vector, Vector]]:
    """
    Return the x, y, z axes of a reference attitude (ZYX Euler) as arrows from ``origin``.

    Drawn at the vehicle's position, the "ghost frame" shows the attitude the controller
    tracks beside the one the vehicle has.
    """
    rows = rotation_matrix(roll, pitch, yaw)
    start = (float(origin[0]), float(origin[1]), float(origin[2]))
    return [(start, (start[0] + length * rows[0][axis], start[1] + length * rows[1][axis],
                     start[2] + length * rows[2][axis])) for axis in range(3)]
