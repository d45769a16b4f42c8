"""
The pure core of the position-controller example: waypoints in, attitude and thrust out.

An example of a larger stack built on ours (issue 16): a flight stack's outer loop sends our
controller what a flight stack sends an attitude controller, an attitude quaternion and a
collective thrust, and never touches the motors. No ROS here
(quad_control/quad_control/examples/position_controller_node.py is the thin node around it).

Frames are REP-103: positions and velocities in the world frame ENU (x east, y north, z up),
the attitude as the rotation body FLU -> world ENU.

The law is a cascade, the textbook one of multicopter stacks (PX4's and ArduPilot's position
controllers have the same shape):

1. position error -> velocity setpoint ``kp * e``, cut to ``max_speed`` (horizontal and
   vertical separately), so that a far waypoint is approached at a bounded speed;
2. velocity error -> desired acceleration ``kv * (v_sp - v) + ki * integral(e)``; within the
   speed limits this is a PID on the position error (P = kp kv, D = kv on the velocity), the
   integral (clamped, frozen while the output saturates) takes out a mass or thrust-model
   error;
3. desired force ``F = m (a + g z)``: the vertical part kept within the thrust limits first
   (altitude matters most), the horizontal part cut to the tilt limit and to what the maximum
   thrust leaves;
4. attitude: body z along F, heading at the yaw setpoint (ZYX Euler roll and pitch from F
   seen in the yaw frame); thrust: F along the current body z (less when the vehicle is not yet
   tilted where F points), within the limits.

:class:`WaypointSequencer` walks through waypoints: one is reached when the vehicle has stayed
within ``arrival_radius`` of it, slower than ``arrival_speed``, for ``dwell`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from quad_msgs_util.attitude_math import (quaternion_from_euler, rotation_matrix_from_quaternion,
                                          wrap_angle)

Vector = tuple[float, float, float]
#: Values per waypoint in the flat ``waypoints`` array: x, y, z [m], yaw [rad].
WAYPOINT_FIELDS = 4
#: Most waypoints one array may hold (a parameter is not a mission file).
MAX_WAYPOINTS = 1000


@dataclass(frozen=True)
class Waypoint:
    """A position in the world frame (ENU) [m] and the heading to hold there [rad]."""

    x: float
    y: float
    z: float
    yaw: float

    @property
    def position(self) -> Vector:
        """Return (x, y, z)."""
        return self.x, self.y, self.z


def waypoints_from_flat(values: Sequence[float], name: str = 'waypoints') -> tuple[Waypoint, ...]:
    """
    Return the waypoints of a flat array x, y, z, yaw, x, y, ...; raise a one-line ValueError.

    A ROS parameter cannot hold an array of structures, so waypoints travel as one float array
    (what the node's ``waypoints`` parameter is).
    """
    items = list(values)
    count = len(items)
    if count == 0 or count % WAYPOINT_FIELDS:
        raise ValueError(f'{name}: {count} numbers: must be x, y, z, yaw per waypoint (a '
                         f'non-empty multiple of {WAYPOINT_FIELDS})')
    if count > WAYPOINT_FIELDS * MAX_WAYPOINTS:
        raise ValueError(f'{name}: {count // WAYPOINT_FIELDS} waypoints: at most '
                         f'{MAX_WAYPOINTS}')
    for index, value in enumerate(items):
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            field = ('x', 'y', 'z', 'yaw')[index % WAYPOINT_FIELDS]
            raise ValueError(f'{name}: waypoint {index // WAYPOINT_FIELDS} {field} = '
                             f'{value!r}: must be a finite number')
    return tuple(Waypoint(*(float(v) for v in items[i:i + WAYPOINT_FIELDS]))
                 for i in range(0, count, WAYPOINT_FIELDS))


@dataclass(frozen=True)
class VehicleLimits:
    """What the law must know of the vehicle: mass, gravity and the thrust it may ask for."""

    mass: float  # kg
    gravity: float  # m/s^2
    thrust_min: float  # N, kept above 0 so that the attitude stays controllable
    thrust_max: float  # N, below the motors' maximum so that torque is left for attitude

    def __post_init__(self) -> None:
        """Refuse limits no law can fly with (one line naming the value)."""
        for name in ('mass', 'gravity', 'thrust_max'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} = {value}: must be a finite number > 0')
        if not (math.isfinite(self.thrust_min) and 0.0 <= self.thrust_min):
            raise ValueError(f'thrust_min = {self.thrust_min}: must be a finite number >= 0')
        weight = self.mass * self.gravity
        if not self.thrust_min < weight < self.thrust_max:
            raise ValueError(f'thrust limits [{self.thrust_min:.3f}, {self.thrust_max:.3f}] N: '
                             f'the weight {weight:.3f} N must lie strictly inside them')

    @classmethod
    def from_vehicle(cls, mass: float, gravity: float, max_thrust: float,
                     min_fraction: float = 0.3, max_fraction: float = 0.8) -> 'VehicleLimits':
        """
        Return limits from the vehicle's numbers.

        At least ``min_fraction`` of the weight, at most ``max_fraction`` of the thrust all
        four motors give at full voltage.
        """
        return cls(mass, gravity, min_fraction * mass * gravity, max_fraction * max_thrust)


@dataclass(frozen=True)
class PositionGains:
    """Gains and limits of the cascade (see the module docstring); SI units."""

    horizontal_p: float = 0.6  # 1/s: position error -> velocity setpoint
    vertical_p: float = 1.5  # 1/s
    horizontal_v: float = 1.6  # 1/s: velocity error -> acceleration
    vertical_v: float = 4.0  # 1/s
    horizontal_i: float = 0.0  # 1/s^2: velocity error integral -> acceleration
    vertical_i: float = 0.3  # 1/s^2
    integral_limit: float = 1.0  # m/s^2: most acceleration the integral may give, per axis
    max_speed_horizontal: float = 1.0  # m/s
    max_speed_vertical: float = 0.5  # m/s
    max_tilt: float = 0.35  # rad: most angle between body z and world z

    def __post_init__(self) -> None:
        """Refuse a gain or limit out of range (one line naming it)."""
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} = {value}: must be a finite number >= 0')
        for name in ('max_speed_horizontal', 'max_speed_vertical'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'{name} = {getattr(self, name)}: must be > 0')
        if not 0.0 < self.max_tilt < 0.5 * math.pi:
            raise ValueError(f'max_tilt = {self.max_tilt}: must be in (0, pi/2) rad')


@dataclass(frozen=True)
class PositionCommand:
    """What the law asks of the attitude controller, and why (for logs and tests)."""

    thrust: float  # N along body +z (the thrust_setpoint's force.z)
    orientation: tuple[float, float, float, float]  # x, y, z, w: body FLU -> world ENU
    roll: float  # rad, ZYX Euler angles of ``orientation``
    pitch: float
    yaw: float
    acceleration: Vector  # m/s^2, ENU, what the cascade asked for (before the limits)
    tilt_limited: bool  # the horizontal force was cut (tilt limit or maximum thrust)
    thrust_limited: bool  # the thrust was cut to [thrust_min, thrust_max]


def world_velocity(orientation: Sequence[float], body_velocity: Sequence[float]) -> Vector:
    """
    Return a body-frame (FLU) velocity in the world frame (ENU), rotated by ``orientation``.

    nav_msgs/Odometry carries the twist in the child (body) frame (REP-105); the law works in
    the world frame.
    """
    rotation = rotation_matrix_from_quaternion(*orientation)
    u, v, w = body_velocity
    return (rotation[0][0] * u + rotation[0][1] * v + rotation[0][2] * w,
            rotation[1][0] * u + rotation[1][1] * v + rotation[1][2] * w,
            rotation[2][0] * u + rotation[2][1] * v + rotation[2][2] * w)


def _cut(x: float, y: float, limit: float) -> tuple[float, float]:
    """Scale the 2-vector (x, y) down to norm ``limit`` if it is longer."""
    norm = math.hypot(x, y)
    if norm <= limit or norm == 0.0:
        return x, y
    return x * limit / norm, y * limit / norm


class PositionLaw:
    """The cascaded position controller; one :meth:`update` per outer-loop period."""

    def __init__(self, limits: VehicleLimits, gains: PositionGains = PositionGains()) -> None:
        self.limits = limits
        self.gains = gains
        self.integral = [0.0, 0.0, 0.0]  # m, the velocity error integral per axis

    def reset(self) -> None:
        """Forget the integral (a new flight, or the controller was out of the loop)."""
        self.integral = [0.0, 0.0, 0.0]

    def update(self, position: Vector, velocity: Vector, target: Vector, yaw: float,
               dt: float, orientation: Optional[Sequence[float]] = None) -> PositionCommand:
        """
        Return the attitude and thrust that move the vehicle from ``position`` to ``target``.

        ``velocity`` in the world frame (ENU) [m/s]; ``dt`` [s] the time since the last update
        (0 at the first: the integral is not advanced). ``orientation`` (x, y, z, w), the
        vehicle's attitude now: the thrust is the desired force along its body z; without it,
        the force's magnitude.
        """
        gains, limits = self.gains, self.limits
        error = [t - p for t, p in zip(target, position)]
        vx, vy = _cut(gains.horizontal_p * error[0], gains.horizontal_p * error[1],
                      gains.max_speed_horizontal)
        vz = min(max(gains.vertical_p * error[2], -gains.max_speed_vertical),
                 gains.max_speed_vertical)
        speed_error = (vx - velocity[0], vy - velocity[1], vz - velocity[2])
        ki = (gains.horizontal_i, gains.horizontal_i, gains.vertical_i)
        acceleration = (gains.horizontal_v * speed_error[0] + ki[0] * self.integral[0],
                        gains.horizontal_v * speed_error[1] + ki[1] * self.integral[1],
                        gains.vertical_v * speed_error[2] + ki[2] * self.integral[2])
        mass, weight = limits.mass, limits.mass * limits.gravity
        fz_wanted = mass * acceleration[2] + weight
        fz = min(max(fz_wanted, limits.thrust_min), limits.thrust_max)
        horizontal = min(fz * math.tan(gains.max_tilt),
                         math.sqrt(max(limits.thrust_max ** 2 - fz * fz, 0.0)))
        fx_wanted, fy_wanted = mass * acceleration[0], mass * acceleration[1]
        fx, fy = _cut(fx_wanted, fy_wanted, horizontal)
        tilt_limited = (fx, fy) != (fx_wanted, fy_wanted)
        # Seen in the frame turned by the yaw setpoint, F = |F| (cr sp, -sr, cr cp) for ZYX.
        cy, sy = math.cos(yaw), math.sin(yaw)
        forward, left = cy * fx + sy * fy, -sy * fx + cy * fy
        pitch = math.atan2(forward, fz)
        roll = math.atan2(-left, math.hypot(forward, fz))
        yaw = wrap_angle(yaw)
        quaternion = quaternion_from_euler(roll, pitch, yaw)
        if orientation is None:
            wanted = math.sqrt(fx * fx + fy * fy + fz * fz)
        else:
            rotation = rotation_matrix_from_quaternion(*orientation)
            wanted = fx * rotation[0][2] + fy * rotation[1][2] + fz * rotation[2][2]
        thrust = min(max(wanted, limits.thrust_min), limits.thrust_max)
        thrust_limited = thrust != wanted or fz != fz_wanted
        if dt > 0.0 and not (tilt_limited or thrust_limited):
            # Frozen while the output saturates (anti-windup), clamped to integral_limit.
            for axis in range(3):
                if ki[axis] > 0.0:
                    bound = gains.integral_limit / ki[axis]
                    self.integral[axis] = min(max(self.integral[axis] + speed_error[axis] * dt,
                                                  -bound), bound)
        return PositionCommand(thrust, quaternion, roll, pitch, yaw, acceleration,
                               tilt_limited, thrust_limited)


@dataclass(frozen=True)
class Arrival:
    """A waypoint reached: which, when, and how close the vehicle was."""

    index: int
    waypoint: Waypoint
    time: float  # s: end of the dwell (in the time base of the updates)
    error: float  # m: distance to the waypoint at ``time``
    max_error: float  # m: largest distance during the dwell
    leg_time: float  # s: from the start of this leg to ``time``


class WaypointSequencer:
    """
    Which waypoint to fly to, and when one is reached.

    Reached = inside ``arrival_radius`` [m] and slower than ``arrival_speed`` [m/s] without a
    break for ``dwell`` [s]; then the next waypoint becomes the target. After the last one,
    the last stays the target and :attr:`finished` is True.
    """

    def __init__(self, waypoints: Sequence[Waypoint], arrival_radius: float = 0.1,
                 arrival_speed: float = 0.2, dwell: float = 0.5) -> None:
        if not waypoints:
            raise ValueError('waypoints: at least one is needed')
        for name, value in (('arrival_radius', arrival_radius),
                            ('arrival_speed', arrival_speed)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} = {value}: must be a finite number > 0')
        if not (math.isfinite(dwell) and dwell >= 0.0):
            raise ValueError(f'dwell = {dwell}: must be a finite number >= 0')
        self.waypoints = tuple(waypoints)
        self.arrival_radius = arrival_radius
        self.arrival_speed = arrival_speed
        self.dwell = dwell
        self.index = 0
        self.arrivals: list[Arrival] = []
        self._leg_start: Optional[float] = None
        self._inside_since: Optional[float] = None
        self._dwell_max = 0.0

    @property
    def target(self) -> Waypoint:
        """Return the waypoint flown to now (the last one once all are reached)."""
        return self.waypoints[min(self.index, len(self.waypoints) - 1)]

    @property
    def finished(self) -> bool:
        """Tell whether every waypoint has been reached."""
        return self.index >= len(self.waypoints)

    def restart_dwell(self) -> None:
        """Forget a dwell in progress and the leg's start (the time base jumped)."""
        self._inside_since = None
        self._leg_start = None

    def update(self, time: float, position: Vector, velocity: Vector) -> Optional[Arrival]:
        """Take the state at ``time`` [s]; return the arrival it completes, if any."""
        if self.finished:
            return None
        if self._leg_start is None:
            self._leg_start = time
        target = self.target
        error = math.dist(position, target.position)
        inside = error <= self.arrival_radius and math.hypot(*velocity) <= self.arrival_speed
        if not inside:
            self._inside_since = None
            return None
        if self._inside_since is None:
            self._inside_since, self._dwell_max = time, error
        self._dwell_max = max(self._dwell_max, error)
        if time - self._inside_since < self.dwell:
            return None
        arrival = Arrival(self.index, target, time, error, self._dwell_max,
                          time - self._leg_start)
        self.arrivals.append(arrival)
        self.index += 1
        self._leg_start, self._inside_since = time, None
        return arrival
