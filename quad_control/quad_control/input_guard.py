"""
Supervision of the controller's inputs: what to accept, what to refuse and what to report.

Pure code (no ROS): :class:`InputGuard` takes times and decoded values and returns
decisions, and keeps the counters /diagnostics shows; ``controller_node`` (and
``attitude_sim``, which composes it) only decode messages, call it, log the lines it returns
and publish. Tested without rclpy in quad_control/test/test_input_guard.py.

What it decides (each rule injected by a test):

* imu: NaN/Inf orientation or rates (``non_finite``); a quaternion whose norm is not within
  1 +- 0.1 (``quaternion``); a body rate above 1000 rad/s (``rates``); a stamp beyond the int32
  seconds of builtin_interfaces/Time, or more than ``max_stamp_jump`` ahead of the
  controller's clock (``stamp``: issue #12.1, one IMU stamped now + 1000 s used to end the
  active trajectory at once); bytes that are no Imu (``malformed``); a law output that is
  not finite (``output``, reported by the node through :meth:`InputGuard.reject`). A stamp
  *behind* the clock is accepted (a restarted plant, a replay): only the future is bounded.
  The clock is the node's ROS clock, i.e. /clock under ``use_sim_time`` (lockstep); before
  the first /clock it reads 0 and the check waits for it.
* attitude_setpoint: NaN/Inf (``non_finite``, refused); roll or pitch beyond ``max_tilt``
  clamped, yaw beyond +-pi wrapped (accepted, counted as ``clamped_setpoints`` /
  ``wrapped_setpoints``).
* attitude_setpoint_quaternion (input ``quaternion_setpoint``): NaN/Inf (``non_finite``), a
  norm not within 1 +- 0.1 (``norm``; the all-zero quaternion among them) are refused; the
  quaternion is normalised, turned into ZYX roll, pitch, yaw and from there takes the Euler
  setpoint's own path (the same clamp, counters and notes).
* thrust_setpoint (``thrust_setpoint``): NaN/Inf (``non_finite``), a force x/y or any torque
  not exactly 0 (``components``: only a collective thrust along body z is meant), force.z < 0
  (``negative``: rotors do not pull down) or above ``max_thrust`` (``limit``: the four rotors
  at full speed; beyond, it is a unit error, not a command to fly clipped) are refused.
* rate_setpoint (``rate_setpoint``): NaN/Inf (``non_finite``) or any axis beyond
  ``max_rate_setpoint`` (``limit``, refused: likely deg/s sent as rad/s) are refused, and under
  a law that takes no body rates (``unsupported``, :meth:`InputGuard.rate_setpoint` is told).
* The header's frame_id of these setpoints is not interpreted (as for attitude_setpoint, and
  as MAVROS does with its setpoints): attitudes are ENU world -> FLU body, thrust and rates
  FLU body, whatever the frame_id says. Their stamps are not checked either: a thrust or rate
  setpoint's age is counted from its receipt, in the states' time
  (quad_control.reference.ReferenceGenerator), so a sender's clock, a zero stamp, a replay or a
  sensor delay never make one stale or fresh.
* attitude_trajectory: more than ``max_trajectory_points`` points (``size``: refused from the
  count at the front of the bytes, nothing else decoded; issue #12.2), no points (``empty``),
  joint names not distinct roll/pitch/yaw (``joint_names``), rows whose length differs from
  the joint names or between points (``lengths``), non-increasing or negative
  time_from_start (``times``), NaN/Inf (``non_finite``), roll or pitch beyond ``max_tilt``
  (``tilt``: refused, since clamping would change its shape), yaw beyond +-1000 rad or a rate
  beyond +-1000 rad/s (``limits``), bytes that are no JointTrajectory (``malformed``). All
  checks are vectorised: a trajectory of the largest allowed size is decoded and checked in
  a few milliseconds.
* stale state: no valid IMU for ``state_timeout`` (wall time) is stale until the next valid
  one.

Every string that comes from a message is cut before it reaches a reason (a 1 MB joint name
used to become a 1 MB ``last_error``, republished every second): values to
:data:`MAX_ECHO` characters, whole reasons to :data:`MAX_REASON`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Optional, Sequence

import numpy as np
from quad_control.measured_state import AttitudeState, state_from_imu
from quad_control.reference import AXES, SampledTrajectory
from quad_control.trajectory_cdr import (IrregularPoints, read_trajectory, TrajectoryArrays,
                                         TrajectoryCdrError, TrajectoryTooLarge)
from quad_msgs_util.attitude_math import (euler_from_quaternion, normalized_quaternion,
                                          wrap_angle)

#: Kinds of rejected input per subscription, each counted as ``rejected_<input>_<kind>``.
INPUT_ERRORS = {
    'imu': ('non_finite', 'quaternion', 'rates', 'stamp', 'output', 'malformed'),
    'setpoint': ('non_finite',),
    'quaternion_setpoint': ('non_finite', 'norm'),
    'thrust_setpoint': ('non_finite', 'components', 'negative', 'limit'),
    'rate_setpoint': ('non_finite', 'limit', 'unsupported'),
    'trajectory': ('size', 'empty', 'joint_names', 'lengths', 'times', 'non_finite', 'tilt',
                   'limits', 'malformed', 'invalid'),
}
QUATERNION_NORM_TOLERANCE = 0.1
MAX_BODY_RATE = 1000.0  # rad/s; beyond that an IMU reading is garbage
STAMP_MIN_NS = -2**31 * 1_000_000_000  # builtin_interfaces/Time: int32 sec, nanosec < 1e9
STAMP_MAX_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999
MAX_YAW = 1000.0  # rad; trajectory yaw bound (multi-turn allowed), keeps splines finite
MAX_REFERENCE_RATE = 1000.0  # rad/s; trajectory rate bound
MAX_ECHO = 40  # characters of one value quoted from a message
MAX_REASON = 300  # characters of one reason (last_error, a log line)
#: Bytes a trajectory point may take when rclpy has to read it (XCDR2): three joints in all
#: four sequences with their lengths and padding, and the Duration, with room to spare.
MAX_POINT_BYTES = 160


class InputError(ValueError):
    """An input message that is rejected; ``kind`` is one of INPUT_ERRORS[input]."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def echo(value: Any, limit: int = MAX_ECHO) -> str:
    """Return ``repr(value)`` on one line, cut to about ``limit`` characters."""
    if isinstance(value, (list, tuple)) and len(value) > 8:
        value = list(value[:8]) + ['...']
    text = ' '.join(repr(value).split())
    return text if len(text) <= limit else f'{text[:limit - 3]}...'


def cap(text: str, limit: int = MAX_REASON) -> str:
    """Return ``text`` on one line, at most ``limit`` characters."""
    line = ' '.join(str(text).split())
    return line if len(line) <= limit else f'{line[:limit - 3]}...'


def _names(names: Sequence[str]) -> str:
    """At most six joint names, each cut to 20 characters."""
    return '[' + ', '.join(echo(name, 20) for name in list(names)[:6]) + \
        (', ...]' if len(names) > 6 else ']')


# -- imu -----------------------------------------------------------------------------------------
def imu_state(stamp_ns: int, quaternion: tuple, rates: tuple, now_ns: int = 0,
              max_stamp_jump: float = math.inf) -> AttitudeState:
    """
    Validate an IMU reading and return the attitude state (raises InputError).

    ``now_ns`` is the controller's clock (0: not known yet, no bound applied);
    ``max_stamp_jump`` [s] bounds how far the stamp may be ahead of it.
    """
    if not STAMP_MIN_NS <= stamp_ns <= STAMP_MAX_NS:
        # sec is an int32; a nanosec field beyond 1e9 can carry a stamp past its end,
        # and the command must echo the stamp as builtin_interfaces/Time.
        raise InputError('stamp', f'stamp {stamp_ns} ns: beyond builtin_interfaces/Time '
                         f'(int32 seconds)')
    if now_ns > 0 and stamp_ns - now_ns > max_stamp_jump * 1e9:
        raise InputError('stamp', f'stamp {stamp_ns * 1e-9:.3f} s is '
                         f'{(stamp_ns - now_ns) * 1e-9:.3f} s ahead of the controller clock '
                         f'{now_ns * 1e-9:.3f} s: must be at most max_stamp_jump '
                         f'{max_stamp_jump:g} s ahead')
    if not all(math.isfinite(v) for v in quaternion + rates):
        raise InputError('non_finite', f'non-finite orientation or rates '
                         f'{quaternion + rates}')
    norm = math.sqrt(sum(v * v for v in quaternion))
    if not abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
        raise InputError('quaternion', f'orientation {quaternion} has norm {norm:g}: must '
                         f'be a unit quaternion (+-{QUATERNION_NORM_TOLERANCE:g})')
    if any(abs(v) > MAX_BODY_RATE for v in rates):
        raise InputError('rates', f'body rates {rates} rad/s: beyond +-{MAX_BODY_RATE:g}')
    try:
        return state_from_imu(stamp_ns, quaternion, rates)
    except ValueError as error:
        raise InputError('quaternion', cap(str(error))) from None


# -- trajectories --------------------------------------------------------------------------------
def arrays_from_message(message: Any, max_points: Optional[int] = None) -> TrajectoryArrays:
    """
    Return the arrays of a trajectory_msgs/JointTrajectory object (the rclpy reader's path).

    Raises InputError for more than ``max_points`` points (``size``) and rows of unequal
    length (``lengths``), as :func:`read_trajectory` does for bytes.
    """
    points = message.points
    if max_points is not None and len(points) > max_points:
        raise InputError('size', f'trajectory of {len(points)} points: more than '
                         f'max_trajectory_points {max_points}')
    names = list(message.joint_names)
    stamp = message.header.stamp
    count = len(points)
    if not count:
        return TrajectoryArrays(stamp.sec * 1_000_000_000 + stamp.nanosec, names,
                                np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0)))
    widths = [len(points[0].positions), len(points[0].velocities)]
    for index, point in enumerate(points):
        for what, row, width in (('positions', point.positions, widths[0]),
                                 ('velocities', point.velocities, widths[1])):
            if len(row) != width:
                if what == 'velocities' and 0 in (width, len(row)):
                    raise InputError('lengths', 'trajectory: velocities on some points only: '
                                     'give them on every point or on none')
                raise InputError('lengths', f'trajectory point {index}: {len(row)} {what}, '
                                 f'point 0 has {width}: every point must have as many')
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                      for p in points])
    positions = np.array([p.positions for p in points], dtype=np.float64).reshape(
        count, widths[0])
    velocities = np.array([p.velocities for p in points], dtype=np.float64).reshape(
        count, widths[1])
    return TrajectoryArrays(stamp.sec * 1_000_000_000 + stamp.nanosec, names, times,
                            positions, velocities)


def trajectory_from_arrays(arrays: TrajectoryArrays,
                           max_tilt: float = math.inf) -> SampledTrajectory:
    """
    Validate a roll/pitch/yaw trajectory (vectorised) and build it.

    Raises InputError with the kind and a one-line reason naming the first bad point.
    """
    names, times = arrays.joint_names, arrays.times
    positions, velocities = arrays.positions, arrays.velocities
    if not times.size:
        raise InputError('empty', 'trajectory: must have at least one point')
    if not names or len(set(names)) != len(names) or any(n not in AXES for n in names):
        raise InputError('joint_names', f'trajectory joint names {_names(names)}: must be '
                         f'distinct names from {", ".join(AXES)}')
    width = len(names)
    rows = [('positions', positions)]
    if velocities.shape[1]:
        rows.append(('velocities', velocities))
    for label, matrix in rows:
        if matrix.shape[1] != width:
            raise InputError('lengths', f'trajectory point 0: {matrix.shape[1]} {label} for '
                             f'{width} joints: must be equal')
    bad = np.flatnonzero((times < 0.0) | np.concatenate(([False], np.diff(times) <= 0.0)))
    if bad.size:
        index = int(bad[0])
        previous = f' (previous {times[index - 1]:g} s)' if index else ''
        raise InputError('times', f'trajectory point {index}: time_from_start '
                         f'{times[index]:g} s{previous}: times must be >= 0 and increasing')
    for label, matrix in rows:
        bad = np.flatnonzero(~np.isfinite(matrix).all(axis=1))
        if bad.size:
            index = int(bad[0])
            raise InputError('non_finite', f'trajectory point {index}: {label} '
                             f'{echo(matrix[index].tolist(), 80)}: must be finite')
    axes = np.array([name != 'yaw' for name in names])
    if axes.any():
        tilt = np.abs(positions[:, axes]) > max_tilt
        bad = np.flatnonzero(tilt.any(axis=1))
        if bad.size:
            index = int(bad[0])
            column = int(np.flatnonzero(axes)[np.flatnonzero(tilt[index])[0]])
            raise InputError('tilt', f'trajectory point {index}: {names[column]} '
                             f'{positions[index, column]:.3f} rad beyond max_tilt '
                             f'{max_tilt:g} rad')
    if not axes.all():
        yaw = names.index('yaw')
        bad = np.flatnonzero(np.abs(positions[:, yaw]) > MAX_YAW)
        if bad.size:
            index = int(bad[0])
            raise InputError('limits', f'trajectory point {index}: yaw '
                             f'{positions[index, yaw]:g} rad: must be within '
                             f'+-{MAX_YAW:g} rad')
    if velocities.shape[1]:
        bad = np.flatnonzero((np.abs(velocities) > MAX_REFERENCE_RATE).any(axis=1))
        if bad.size:
            index = int(bad[0])
            raise InputError('limits', f'trajectory point {index}: velocities '
                             f'{echo(velocities[index].tolist(), 80)}: must be within '
                             f'+-{MAX_REFERENCE_RATE:g} rad/s')
    try:
        return SampledTrajectory(times, positions,
                                 velocities if velocities.shape[1] else None, names)
    except ValueError as error:  # anything the checks above did not foresee
        raise InputError('invalid', cap(str(error))) from None


def trajectory_from_message(message: Any, max_tilt: float = math.inf) -> SampledTrajectory:
    """Validate a JointTrajectory object and build the trajectory (raises InputError)."""
    return trajectory_from_arrays(arrays_from_message(message), max_tilt)


# -- setpoints -----------------------------------------------------------------------------------
def clamp_setpoint(values: Sequence[float], max_tilt: float
                   ) -> tuple[list[float], Optional[str], Optional[str]]:
    """
    Return the setpoint to hold and what was changed: (values, clamped note, wrapped note).

    Raises InputError (``non_finite``) for NaN/Inf.
    """
    values = [float(v) for v in values]
    if not all(math.isfinite(v) for v in values):
        raise InputError('non_finite', f'{values}: roll, pitch, yaw must be finite (rad)')
    clamped = [max(-max_tilt, min(max_tilt, v)) for v in values[:2]]
    clamp_note = None
    if clamped != values[:2]:
        clamp_note = (f'setpoint roll/pitch {values[:2]} beyond max_tilt {max_tilt:g} rad: '
                      f'clamped to {clamped}')
    yaw, wrap_note = values[2], None
    if abs(yaw) > math.pi:
        yaw = wrap_angle(yaw)
        wrap_note = f'setpoint yaw {values[2]!r} rad beyond +-pi: wrapped to {yaw:.6f}'
    return clamped + [yaw], clamp_note, wrap_note


def euler_from_setpoint_quaternion(quaternion: Sequence[float]) -> tuple[float, float, float]:
    """
    Return the ZYX roll, pitch, yaw [rad] of an attitude quaternion (x, y, z, w).

    Raises InputError: ``non_finite`` for NaN/Inf, ``norm`` for a norm not within
    1 +- QUATERNION_NORM_TOLERANCE (the IMU's tolerance; hand-typed quaternions with four
    decimals pass). Normalised before it is converted.
    """
    values = tuple(float(v) for v in quaternion)
    if not all(math.isfinite(v) for v in values):
        raise InputError('non_finite', f'quaternion {echo(values, 80)}: x, y, z, w must be '
                         'finite')
    norm = math.sqrt(sum(v * v for v in values))
    if not abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
        raise InputError('norm', f'quaternion {echo(values, 80)} has norm {norm:g}: must be a '
                         f'unit quaternion (+-{QUATERNION_NORM_TOLERANCE:g})')
    x, y, z, w = normalized_quaternion(*values)
    return euler_from_quaternion(x, y, z, w)


def collective_thrust(force: Sequence[float], torque: Sequence[float],
                      max_thrust: float) -> float:
    """
    Return the collective thrust [N] of a thrust setpoint (force.z), or raise InputError.

    Kinds: ``non_finite``; ``components`` (force x/y or a torque not 0: this topic carries a
    collective thrust only, body torques are the controller's); ``negative``; ``limit``
    (above ``max_thrust``, what the four rotors give at full speed).
    """
    values = [float(v) for v in tuple(force) + tuple(torque)]
    if not all(math.isfinite(v) for v in values):
        raise InputError('non_finite', f'thrust setpoint force {echo(list(force), 60)} torque '
                         f'{echo(list(torque), 60)}: must be finite')
    fx, fy, fz, tx, ty, tz = values
    if fx or fy or tx or ty or tz:
        raise InputError('components', f'thrust setpoint force ({fx:g}, {fy:g}, {fz:g}) '
                         f'torque ({tx:g}, {ty:g}, {tz:g}): only force.z (collective thrust '
                         '[N]) may be non-zero')
    if fz < 0.0:
        raise InputError('negative', f'thrust setpoint {fz:g} N: must be >= 0')
    if fz > max_thrust:
        raise InputError('limit', f'thrust setpoint {fz:g} N: above {max_thrust:g} N, what '
                         'the rotors give at full speed')
    return fz


def body_rate_setpoint(rates: Sequence[float], max_rate: float) -> tuple[float, float, float]:
    """Return body rates (p, q, r) [rad/s] of a rate setpoint, or raise InputError."""
    values = tuple(float(v) for v in rates)
    if not all(math.isfinite(v) for v in values):
        raise InputError('non_finite', f'rate setpoint {echo(values, 80)}: must be finite '
                         '(rad/s)')
    if any(abs(v) > max_rate for v in values):
        raise InputError('limit', f'rate setpoint {echo(values, 80)} rad/s: beyond '
                         f'max_rate_setpoint {max_rate:g} rad/s')
    return values  # type: ignore[return-value]


# -- the guard -----------------------------------------------------------------------------------
@dataclass
class GuardSettings:
    """The limits the guard applies; the node keeps them equal to its parameters."""

    max_tilt: float = 1.3
    state_timeout: float = 0.2
    max_stamp_jump: float = 5.0
    max_trajectory_points: int = 5_000
    max_rate_setpoint: float = 10.0
    #: [N] what the rotors give at full speed; the node sets it from its vehicle's mixer
    max_thrust: float = math.inf


@dataclass
class Decision:
    """What to do with one input: its accepted value, or the rejection line to log."""

    value: Any = None
    rejection: str = ''  # non-empty: refused; the line for the log (already counted)
    key: str = ''  # throttling key of that line (``<input>_<kind>``)
    notes: list[tuple[str, str]] = field(default_factory=list)  # (key, warning) to log
    recovered: bool = False  # imu: the state was stale until this one

    @property
    def accepted(self) -> bool:
        """Return whether the input is to be used."""
        return not self.rejection


class InputGuard:
    """Validates the controller's inputs and keeps the per-kind counters and health state."""

    def __init__(self, settings: Optional[GuardSettings] = None) -> None:
        self.settings = settings or GuardSettings()
        self.rejected = dict.fromkeys(INPUT_ERRORS, 0)
        self.rejected_kinds = {f'{source}_{kind}': 0 for source, kinds in INPUT_ERRORS.items()
                               for kind in kinds}
        self.clamped_setpoints = 0
        self.wrapped_setpoints = 0
        self.stale = False
        self.stale_entries = 0
        self.last_state_wall = 0.0
        self.last_state_ns: Optional[int] = None
        self.last_error = ''

    def reject(self, source: str, kind: str, reason: str) -> Decision:
        """Count and remember a rejected input; return the decision with its log line."""
        self.rejected[source] += 1
        key = f'{source}_{kind}'
        self.rejected_kinds[key] = self.rejected_kinds.get(key, 0) + 1
        self.last_error = cap(f'rejected {source} ({kind}): {reason}')
        return Decision(rejection=self.last_error, key=key)

    def imu(self, stamp_ns: int, quaternion: tuple, rates: tuple, now_ns: int,
            wall: float) -> Decision:
        """Validate an IMU reading at wall time ``wall``; the value is the AttitudeState."""
        try:
            state = imu_state(stamp_ns, quaternion, rates, now_ns,
                              self.settings.max_stamp_jump)
        except InputError as error:
            return self.reject('imu', error.kind, str(error))
        self.last_state_wall = wall
        self.last_state_ns = stamp_ns
        recovered, self.stale = self.stale, False
        return Decision(value=state, recovered=recovered)

    def setpoint(self, values: Sequence[float], source: str = 'setpoint') -> Decision:
        """Validate a setpoint; the value is the (clamped, wrapped) roll, pitch, yaw."""
        try:
            held, clamped, wrapped = clamp_setpoint(values, self.settings.max_tilt)
        except InputError as error:
            return self.reject(source, error.kind, str(error))
        notes = []
        if clamped:
            self.clamped_setpoints += 1
            notes.append(('setpoint_clamped', clamped))
        if wrapped:
            self.wrapped_setpoints += 1
            notes.append(('setpoint_wrapped', wrapped))
        return Decision(value=held, notes=notes)

    def quaternion_setpoint(self, quaternion: Sequence[float]) -> Decision:
        """
        Validate an attitude quaternion (x, y, z, w); the value is as :meth:`setpoint`'s.

        Decoded to roll, pitch, yaw, then the Euler setpoint's path: one clamp, one set of
        counters for both.
        """
        try:
            angles = euler_from_setpoint_quaternion(quaternion)
        except InputError as error:
            return self.reject('quaternion_setpoint', error.kind, str(error))
        return self.setpoint(angles, 'quaternion_setpoint')

    def thrust_setpoint(self, force: Sequence[float], torque: Sequence[float]) -> Decision:
        """Validate a thrust setpoint (WrenchStamped's force, torque); the value is T [N]."""
        try:
            thrust = collective_thrust(force, torque, self.settings.max_thrust)
        except InputError as error:
            return self.reject('thrust_setpoint', error.kind, str(error))
        return Decision(value=thrust)

    def rate_setpoint(self, rates: Sequence[float], unsupported_by: str = '') -> Decision:
        """
        Validate a body-rate setpoint; the value is (p, q, r) [rad/s].

        ``unsupported_by`` names the active law when it takes no body rates: then a valid
        setpoint is refused too (``unsupported``).
        """
        try:
            values = body_rate_setpoint(rates, self.settings.max_rate_setpoint)
        except InputError as error:
            return self.reject('rate_setpoint', error.kind, str(error))
        if unsupported_by:
            return self.reject('rate_setpoint', 'unsupported', f'law {unsupported_by} takes '
                               'no body-rate setpoints (pid and geometric do): ignored')
        return Decision(value=values)

    def trajectory_bytes(self, data: bytes,
                         deserialize: Optional[Callable[[bytes], Any]] = None) -> Decision:
        """
        Read and validate a serialized JointTrajectory; the value is (trajectory, stamp_ns).

        ``deserialize`` (rclpy's, given by the node) reads what is not classic CDR, if the
        bytes are few enough for ``max_trajectory_points`` points.
        """
        limit = self.settings.max_trajectory_points
        try:
            arrays = read_trajectory(data, limit)
        except TrajectoryTooLarge as error:
            return self.reject('trajectory', 'size', f'{error}: refused unread')
        except IrregularPoints as error:
            kind = 'joint_names' if 'joint names' in str(error) else 'lengths'
            return self.reject('trajectory', kind, cap(str(error)))
        except TrajectoryCdrError as error:
            if deserialize is None:
                return self.reject('trajectory', 'malformed', f'{error}: dropped')
            budget = 4096 + limit * MAX_POINT_BYTES
            if len(data) > budget:
                return self.reject('trajectory', 'size', f'{len(data)} bytes of a '
                                   f'non-classic-CDR trajectory: more than {budget} (the most '
                                   f'{limit} points take): refused unread')
            try:
                message = deserialize(data)
            except Exception as failure:  # noqa: B902 - the deserializer raises many types
                return self.reject('trajectory', 'malformed',
                                   f'undecodable JointTrajectory of {len(data)} bytes '
                                   f'({cap(str(failure), 80)}): dropped')
            return self.trajectory_message(message)
        return self._trajectory(arrays)

    def trajectory_message(self, message: Any) -> Decision:
        """Validate a JointTrajectory object; the value is (trajectory, stamp_ns)."""
        try:
            arrays = arrays_from_message(message, self.settings.max_trajectory_points)
        except InputError as error:
            return self.reject('trajectory', error.kind, str(error))
        return self._trajectory(arrays)

    def _trajectory(self, arrays: TrajectoryArrays) -> Decision:
        try:
            trajectory = trajectory_from_arrays(arrays, self.settings.max_tilt)
        except InputError as error:
            return self.reject('trajectory', error.kind, str(error))
        return Decision(value=(trajectory, arrays.stamp_ns))

    def check_stale(self, wall: float) -> Optional[str]:
        """Return the warning when the state goes stale at wall time ``wall``, else None."""
        if self.last_state_ns is None or self.stale:
            return None
        if wall - self.last_state_wall <= self.settings.state_timeout:
            return None
        self.stale = True
        self.stale_entries += 1
        self.last_error = (f'no IMU for more than state_timeout '
                           f'{self.settings.state_timeout:g} s: not commanding')
        return self.last_error

    def status(self) -> Optional[tuple[str, str]]:
        """Return (level, message) when the inputs decide the status, None when running."""
        if self.stale:
            return 'WARN', 'state stale: not commanding'
        if self.last_state_ns is None:
            return 'OK', 'waiting for imu'
        return None

    def values(self, wall: float) -> dict[str, str]:
        """Return what /diagnostics shows of the guard: counters, health, last error."""
        values = {
            'clamped_setpoints': str(self.clamped_setpoints),
            'wrapped_setpoints': str(self.wrapped_setpoints),
            'stale': 'true' if self.stale else 'false',
            'stale_entries': str(self.stale_entries),
            'state_age_s': ('' if self.last_state_ns is None
                            else f'{wall - self.last_state_wall:.3f}'),
            'last_error': self.last_error,
        }
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected.items()})
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected_kinds.items()})
        return values


__all__ = ['AXES', 'arrays_from_message', 'body_rate_setpoint', 'clamp_setpoint',
           'collective_thrust', 'Decision', 'euler_from_setpoint_quaternion', 'GuardSettings',
           'imu_state', 'INPUT_ERRORS', 'InputError', 'InputGuard', 'trajectory_from_arrays',
           'trajectory_from_message']
