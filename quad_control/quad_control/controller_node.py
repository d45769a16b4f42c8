"""
ROS 2 node around :class:`quad_control.attitude_controller.AttitudeController`.

Answers every IMU message with a motor command stamped like that message, so it
runs as fast as the plant publishes, in real time and in lockstep alike. The law
(``controller`` = lyapunov or fuzzy) can be switched at run time with
``ros2 param set``; the switch cross-fades the torques over ``blend_time``.

Reliability (each behaviour is injected by a test, tests/test_reliability_*.py):

* Stale state: no valid IMU for ``state_timeout`` (wall time) means the state is stale:
  /diagnostics goes WARN at once (``stale: true``) and nothing is commanded (commands only
  ever answer a valid IMU message). The next valid IMU message ends it, without a restart.
* Bad input never crashes the node and never reaches the motors. Each rejection is counted
  per kind in /diagnostics (``rejected_<input>_<kind>``, plus the totals
  ``rejected_<input>``), ``last_error`` holds the latest reason and the log repeats it
  (throttled per kind):

  - imu: NaN/Inf orientation or rates (``non_finite``), a quaternion whose norm is not within
    1 +- 0.1 (``quaternion``), a body rate above 1000 rad/s (``rates``), a stamp whose
    nanoseconds carry it past the int32 seconds of builtin_interfaces/Time (``stamp``), bytes
    that are no Imu (``malformed``), or a law output that is not finite (``output``: the command is
    dropped, the last good one stays at the plant);
  - attitude_setpoint: NaN/Inf (``non_finite``: rejected). Roll or pitch beyond ``max_tilt``
    are *clamped* to +-max_tilt and yaw beyond +-pi is wrapped into [-pi, pi) (accepted;
    counted as ``clamped_setpoints`` / ``wrapped_setpoints``);
  - attitude_trajectory: no points (``empty``), joint names not distinct roll/pitch/yaw
    (``joint_names``), rows whose length differs from the joint names or velocities on some
    points only (``lengths``), non-increasing or negative time_from_start (``times``),
    NaN/Inf (``non_finite``), roll or pitch beyond ``max_tilt`` (``tilt``: a trajectory is
    rejected, not clamped, since clamping would change its shape), or a yaw beyond
    +-1000 rad or a rate beyond +-1000 rad/s (``limits``). A rejected trajectory leaves
    the current reference untouched.
* Parameters: an unknown ``controller``, gains that are not finite and > 0, a missing or
  malformed ``fuzzy_file`` or ``vehicle_file`` are one line on stderr and exit code 2 at
  start-up (no traceback); at run time they are rejected with the reason and the old value
  is kept (``vehicle_file`` is read-only; a malformed ``fuzzy_file`` keeps the loaded one).
"""

from __future__ import annotations

import math
import time
from typing import Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from quad_control.attitude_controller import AttitudeController, LAWS
from quad_control.fuzzy import FuzzySystemError
from quad_control.lyapunov import check_gains, DEFAULT_GAINS
from quad_control.reference import ReferenceGenerator, SampledTrajectory
from quad_control.state import state_from_imu
from quad_msgs_util import topics
from quad_msgs_util.cdr_codec import decode_imu, JointStateEncoder
from quad_msgs_util.conversions import (stamp_nanoseconds, time_from_nanoseconds,
                                        vector3_stamped, vector3_values, wrench_stamped)
from quad_msgs_util.node_runtime import (parameter_error_line, run_node, stops_quietly,
                                         ThrottledWarnings)
from quad_msgs_util.raw_input import MalformedMessage, read_raw
from quad_plant.attitude import wrap_angle
from quad_plant.vehicle import default_vehicle_file, load_vehicle, VehicleFileError
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

AXES = ('roll', 'pitch', 'yaw')
#: Kinds of rejected input per subscription, each counted as ``rejected_<input>_<kind>``.
INPUT_ERRORS = {
    'imu': ('non_finite', 'quaternion', 'rates', 'stamp', 'output', 'malformed'),
    'setpoint': ('non_finite',),
    'trajectory': ('empty', 'joint_names', 'lengths', 'times', 'non_finite', 'tilt',
                   'limits', 'invalid'),
}
QUATERNION_NORM_TOLERANCE = 0.1
MAX_BODY_RATE = 1000.0  # rad/s; beyond that an IMU reading is garbage
STAMP_MIN_NS = -2**31 * 1_000_000_000  # builtin_interfaces/Time: int32 sec, nanosec < 1e9
STAMP_MAX_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999
MAX_YAW = 1000.0  # rad; trajectory yaw bound (multi-turn allowed), keeps splines finite
MAX_REFERENCE_RATE = 1000.0  # rad/s; trajectory rate bound
LOG_THROTTLE = 2.0  # s between two log lines about the same kind of bad input


class InputError(ValueError):
    """An input message that is rejected; ``kind`` is one of INPUT_ERRORS[input]."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def _descriptor(description: str, low: Optional[float] = None,
                high: Optional[float] = None, read_only: bool = False) -> ParameterDescriptor:
    """Parameter descriptor with an optional floating-point range."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    return descriptor


def trajectory_from_message(message: JointTrajectory,
                            max_tilt: float = math.inf) -> SampledTrajectory:
    """
    Validate a JointTrajectory of roll/pitch/yaw and turn it into a trajectory.

    Raises :class:`InputError` (a ValueError, one line, with its kind) for what the module
    docstring lists; ``max_tilt`` bounds |roll| and |pitch| [rad].
    """
    points = list(message.points)
    names = list(message.joint_names)
    if not points:
        raise InputError('empty', 'trajectory: must have at least one point')
    if not names or len(set(names)) != len(names) or any(n not in AXES for n in names):
        raise InputError('joint_names', f'trajectory joint names {names[:6]}: must be '
                         f'distinct names from {", ".join(AXES)}')
    width = len(names)
    with_rates = [bool(len(point.velocities)) for point in points]
    if any(with_rates) and not all(with_rates):
        raise InputError('lengths', 'trajectory: velocities on some points only: give them '
                         'on every point or on none')
    times = []
    for index, point in enumerate(points):
        t = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        if t < 0.0 or (times and t <= times[-1]):
            previous = f' (previous {times[-1]:g} s)' if times else ''
            raise InputError('times', f'trajectory point {index}: time_from_start {t:g} s'
                             f'{previous}: times must be >= 0 and increasing')
        times.append(t)
        rows = [('positions', point.positions)]
        if with_rates[index]:
            rows.append(('velocities', point.velocities))
        for label, row in rows:
            if len(row) != width:
                raise InputError('lengths', f'trajectory point {index}: {len(row)} {label} '
                                 f'for {width} joints: must be equal')
            if not all(math.isfinite(v) for v in row):
                raise InputError('non_finite', f'trajectory point {index}: {label} '
                                 f'{list(row)}: must be finite')
        for axis, value in zip(names, point.positions):
            if axis != 'yaw' and abs(value) > max_tilt:
                raise InputError('tilt', f'{axis} {value:.3f} rad beyond max_tilt '
                                 f'{max_tilt:g} rad')
            if axis == 'yaw' and abs(value) > MAX_YAW:
                raise InputError('limits', f'trajectory point {index}: yaw {value:g} rad: '
                                 f'must be within +-{MAX_YAW:g} rad')
        if with_rates[index] and any(abs(v) > MAX_REFERENCE_RATE for v in point.velocities):
            raise InputError('limits', f'trajectory point {index}: velocities '
                             f'{list(point.velocities)}: must be within '
                             f'+-{MAX_REFERENCE_RATE:g} rad/s')
    positions = [list(point.positions) for point in points]
    velocities = [list(point.velocities) for point in points] if all(with_rates) else None
    try:
        return SampledTrajectory(times, positions, velocities, names)
    except ValueError as error:  # anything the checks above did not foresee
        raise InputError('invalid', str(error)) from None


def _all_finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


class ControllerNode(Node):
    """The attitude controller."""

    def __init__(self, **node_options) -> None:
        """Declare and check the parameters, build the controller; options go to Node."""
        super().__init__('controller', **node_options)
        declare = self.declare_parameter
        declare('controller', 'lyapunov', _descriptor(
            'control law: lyapunov or fuzzy; switchable at run time'))
        declare('k1', DEFAULT_GAINS[0], _descriptor('Lyapunov roll damping gain k1', 1e-6, 100.0))
        declare('k2', DEFAULT_GAINS[1], _descriptor('Lyapunov pitch damping gain k2', 1e-6,
                                                    100.0))
        declare('k3', DEFAULT_GAINS[2], _descriptor('Lyapunov yaw damping gain k3', 1e-6, 100.0))
        declare('fuzzy_file', '', _descriptor(
            'fuzzy system YAML; empty = share/quad_control/config/fuzzy_lyapunov.yaml'))
        declare('vehicle_file', '', _descriptor(
            'vehicle YAML the controller assumes; empty = share/quad_plant/config/os4.yaml',
            read_only=True))
        declare('blend_time', 0.2, _descriptor('law switch cross-fade [s]', 0.0, 10.0))
        declare('tilt_compensation', True, _descriptor(
            'scale collective thrust by 1/(cos roll cos pitch) to hold altitude'))
        declare('max_tilt', 1.3, _descriptor(
            'setpoints with |roll| or |pitch| above this are clamped to it, trajectories '
            'with such a point are rejected [rad]', 0.0, 1.5))
        declare('state_timeout', 0.2, _descriptor(
            'no IMU for this long (wall time) = stale state: stop commanding [s]', 0.001, 60.0))
        declare('frame_id', 'base_link', _descriptor('body frame of published effort',
                                                     read_only=True))

        get = self.get_parameter
        law = get('controller').value
        if law not in LAWS:
            raise ValueError(f'parameter controller = {law!r}: must be one of '
                             f'{", ".join(LAWS)}')
        vehicle_file = get('vehicle_file').value or default_vehicle_file()
        self.vehicle = load_vehicle(vehicle_file)
        gains = check_gains([get('k1').value, get('k2').value, get('k3').value])
        try:
            self.controller = AttitudeController(
                self.vehicle, law, gains, fuzzy_file=get('fuzzy_file').value or None,
                blend_time=get('blend_time').value,
                tilt_compensation=get('tilt_compensation').value)
        except FuzzySystemError as error:
            raise ValueError(f'parameter fuzzy_file: {error}') from None
        self.max_tilt = get('max_tilt').value
        self.state_timeout = get('state_timeout').value
        self.frame_id = get('frame_id').value
        self.references = ReferenceGenerator()
        self.pending_trajectory: Optional[tuple[SampledTrajectory, int]] = None
        self.pending_law: Optional[str] = None
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos = topics.state_qos()
        self.command_pub = self.create_publisher(JointState, topics.MOTOR_COMMAND, qos)
        self.reference_pub = self.create_publisher(Vector3Stamped, topics.ATTITUDE_REFERENCE,
                                                   qos)
        self.effort_pub = self.create_publisher(WrenchStamped, topics.CONTROL_EFFORT, qos)
        self.lyapunov_pub = self.create_publisher(Vector3Stamped, topics.LYAPUNOV, qos)
        self.lyapunov_rate_pub = self.create_publisher(Vector3Stamped, topics.LYAPUNOV_RATE,
                                                       qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        self.monitoring_pubs = (self.reference_pub, self.effort_pub, self.lyapunov_pub,
                                self.lyapunov_rate_pub)
        self.command_encoder = JointStateEncoder(topics.ROTOR_NAMES)
        inputs = topics.input_qos()
        # Taken raw and read by quad_msgs_util.cdr_codec: a fifth of the cycle's CPU saved.
        self.create_subscription(Imu, topics.IMU, self._on_imu_raw, inputs, raw=True)
        self.create_subscription(Vector3Stamped, topics.ATTITUDE_SETPOINT, self._on_setpoint,
                                 inputs)
        self.create_subscription(JointTrajectory, topics.ATTITUDE_TRAJECTORY,
                                 self._on_trajectory, inputs)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.updates = 0
        self.rejected = {'imu': 0, 'setpoint': 0, 'trajectory': 0}
        self.rejected_kinds = {f'{source}_{kind}': 0 for source, kinds in INPUT_ERRORS.items()
                               for kind in kinds}
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.clamped_setpoints = 0
        self.wrapped_setpoints = 0
        self.commands_published = 0
        self.saturated_updates = 0
        self.saturated = False
        self.stale = False
        self.stale_entries = 0
        self.last_state_wall = 0.0
        self.last_state_ns: Optional[int] = None
        self.last_error = ''
        self.create_timer(0.05, self._check_stale, clock=self.steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.get_logger().info(f'controller {law}, vehicle {self.vehicle.name}, gains {gains}')

    # -- parameters -------------------------------------------------------------------
    def _on_set_parameters(self, parameters: list) -> SetParametersResult:
        """Validate run-time changes; a rejected value keeps the old one."""
        updates = {p.name: p.value for p in parameters}
        for name, value in updates.items():
            if isinstance(value, float) and not math.isfinite(value):
                return SetParametersResult(successful=False, reason=(
                    f'{name} = {value!r}: must be a finite number'))
        law = updates.get('controller')
        if law is not None and law not in LAWS:
            return SetParametersResult(successful=False, reason=(
                f'controller = {law!r}: must be one of {", ".join(LAWS)}'))
        gains = [updates.get(name, self.get_parameter(name).value)
                 for name in ('k1', 'k2', 'k3')]
        try:
            gains = check_gains(gains)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if 'fuzzy_file' in updates:
            try:
                self.controller.set_fuzzy_file(updates['fuzzy_file'] or None)
            except (FuzzySystemError, OSError, ValueError) as error:
                return SetParametersResult(successful=False, reason=f'fuzzy_file: {error}')
        if any(name in updates for name in ('k1', 'k2', 'k3')):
            self.controller.set_gains(gains)
        if law is not None:
            self.pending_law = law
        if 'blend_time' in updates:
            self.controller.blend_time = updates['blend_time']
            if updates['blend_time'] == 0.0:
                # AttitudeController.update divides by blend_time while a cross-fade is in
                # progress: a zero blend time ends the cross-fade now.
                self.controller._previous_law = None  # noqa: SLF001 - no public API yet
        if 'tilt_compensation' in updates:
            self.controller.tilt_compensation = updates['tilt_compensation']
        if 'max_tilt' in updates:
            self.max_tilt = updates['max_tilt']
        if 'state_timeout' in updates:
            self.state_timeout = updates['state_timeout']
        return SetParametersResult(successful=True)

    # -- inputs -----------------------------------------------------------------------
    def _clamp_tilt(self, values: list[float]) -> list[float]:
        """Clamp roll and pitch to +-max_tilt and wrap yaw into [-pi, pi); count it."""
        clamped = [max(-self.max_tilt, min(self.max_tilt, v)) for v in values[:2]]
        if clamped != values[:2]:
            self.clamped_setpoints += 1
            self.warnings.warn(
                'setpoint_clamped', f'setpoint roll/pitch {values[:2]} beyond max_tilt '
                f'{self.max_tilt:g} rad: clamped to {clamped}')
        yaw = values[2]
        if abs(yaw) > math.pi:
            yaw = wrap_angle(yaw)
            self.wrapped_setpoints += 1
            self.warnings.warn('setpoint_wrapped', f'setpoint yaw {values[2]!r} rad beyond '
                               f'+-pi: wrapped to {yaw:.6f}')
        return clamped + [yaw]

    def _reject(self, source: str, reason: str, kind: str = 'invalid') -> None:
        """Count, remember and log (throttled per kind) a rejected input."""
        self.rejected[source] += 1
        key = f'{source}_{kind}'
        self.rejected_kinds[key] = self.rejected_kinds.get(key, 0) + 1
        self.last_error = f'rejected {source} ({kind}): {reason}'
        self.warnings.warn(key, self.last_error)

    @stops_quietly
    def _on_setpoint(self, message: Vector3Stamped) -> None:
        """Hold a new attitude setpoint (cancels a trajectory)."""
        values = list(vector3_values(message))
        if not _all_finite(values):
            self._reject('setpoint', f'{values}: roll, pitch, yaw must be finite (rad)',
                         'non_finite')
            return
        self.pending_trajectory = None
        setpoint = self._clamp_tilt(values)
        self.references.set_setpoint(*setpoint)
        self.get_logger().info(f'setpoint accepted: roll {setpoint[0]:.6f} pitch '
                               f'{setpoint[1]:.6f} yaw {setpoint[2]:.6f} rad',
                               throttle_duration_sec=1.0)

    @stops_quietly
    def _on_trajectory(self, message: JointTrajectory) -> None:
        """Follow a roll/pitch/yaw JointTrajectory from its stamp (zero stamp: now)."""
        try:
            trajectory = trajectory_from_message(message, self.max_tilt)
        except InputError as error:
            self._reject('trajectory', str(error), error.kind)
            return
        self.pending_trajectory = (trajectory, stamp_nanoseconds(message.header.stamp))
        self.get_logger().info(f'trajectory accepted: {len(trajectory.times)} points over '
                               f'{trajectory.duration:g} s on {", ".join(trajectory.axes)}')

    @staticmethod
    def _state(stamp_ns: int, quaternion: tuple, rates: tuple):  # noqa: ANN205 - AttitudeState
        """Validate an IMU reading and return the attitude state (raises InputError)."""
        if not STAMP_MIN_NS <= stamp_ns <= STAMP_MAX_NS:
            # sec is an int32; a nanosec field beyond 1e9 can carry a stamp past its end,
            # and the command must echo the stamp as builtin_interfaces/Time.
            raise InputError('stamp', f'stamp {stamp_ns} ns: beyond builtin_interfaces/Time '
                             f'(int32 seconds)')
        if not _all_finite(quaternion + rates):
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
            raise InputError('quaternion', str(error)) from None

    @stops_quietly
    def _on_imu_raw(self, data: bytes) -> None:
        """Read a serialized Imu directly (see quad_msgs_util.cdr_codec) and control."""
        try:
            reading = read_raw(data, decode_imu, Imu)
        except MalformedMessage as error:
            self._reject('imu', f'{error}: dropped', 'malformed')
            return
        if isinstance(reading, Imu):
            self._on_imu(reading)
        else:
            self._control(reading.stamp_ns, reading.orientation, reading.angular_velocity)

    @stops_quietly
    def _on_imu(self, message: Imu) -> None:
        """One control update per valid IMU message."""
        o, w = message.orientation, message.angular_velocity
        self._control(stamp_nanoseconds(message.header.stamp), (o.x, o.y, o.z, o.w),
                      (w.x, w.y, w.z))

    def _control(self, stamp_ns: int, quaternion: tuple, rates: tuple) -> None:
        """Validate the reading, update the law, publish the command stamped like the state."""
        try:
            state = self._state(stamp_ns, quaternion, rates)
        except InputError as error:
            self._reject('imu', str(error), error.kind)
            return
        self.last_state_wall = time.monotonic()
        self.last_state_ns = stamp_ns
        if self.stale:
            self.stale = False
            self.get_logger().info('state is back: commanding again')
            self._publish_diagnostics()
        if self.pending_trajectory is not None:
            trajectory, start_ns = self.pending_trajectory
            self.pending_trajectory = None
            self.references.set_trajectory(trajectory, (start_ns or stamp_ns) * 1e-9)
        if self.pending_law is not None:
            self.controller.switch(self.pending_law, state.time)
            self.get_logger().info(f'law switched to {self.pending_law} at t={state.time:.3f} s, '
                                   f'cross-fade {self.controller.blend_time:g} s')
            self.pending_law = None
        reference = self.references.sample(state.time)
        try:
            output = self.controller.update(state, reference)
        except (ArithmeticError, ValueError) as error:
            self._reject('imu', f'control law failed for state {state}: '
                         f'{type(error).__name__}: {error}: command dropped', 'output')
            return
        numbers = (reference.angles + (output.thrust,) + tuple(output.torque)
                   + tuple(output.rotor_speeds) + tuple(output.voltages)
                   + tuple(output.lyapunov) + tuple(output.lyapunov_rate))
        if not _all_finite(numbers):
            # Never publish NaN/Inf: the plant keeps the last good command (and goes into its
            # failsafe if no good one follows). The input checks above should make this
            # unreachable; forget the Lyapunov history so one bad update cannot poison the
            # next dV/dt.
            self.controller._last_lyapunov = None  # noqa: SLF001 - no public reset yet
            self._reject('imu', f'control output not finite for state {state} and reference '
                         f'{reference}: command dropped', 'output')
            return
        self.updates += 1
        self.commands_published += 1
        self.saturated_updates += output.saturated
        self.saturated = output.saturated
        self.command_pub.publish(self.command_encoder.encode(stamp_ns, output.rotor_speeds,
                                                             output.voltages))
        self._publish_monitoring(stamp_ns, reference.angles, output)

    def _publish_monitoring(self, stamp_ns: int, angles: tuple, output) -> None:  # noqa: ANN001
        """Publish reference, effort, V and dV/dt, each only while someone subscribes (lazy)."""
        wanted = {publisher for publisher in self.monitoring_pubs
                  if publisher.get_subscription_count()}
        if not wanted:
            return
        stamp = time_from_nanoseconds(stamp_ns)
        if self.reference_pub in wanted:
            self.reference_pub.publish(vector3_stamped(stamp, self.frame_id, angles))
        if self.effort_pub in wanted:
            self.effort_pub.publish(wrench_stamped(stamp, self.frame_id, output.thrust,
                                                   output.torque))
        if self.lyapunov_pub in wanted:
            self.lyapunov_pub.publish(vector3_stamped(stamp, self.frame_id, output.lyapunov))
        if self.lyapunov_rate_pub in wanted:
            self.lyapunov_rate_pub.publish(vector3_stamped(stamp, self.frame_id,
                                                           output.lyapunov_rate))

    # -- health -----------------------------------------------------------------------
    @stops_quietly
    def _check_stale(self) -> None:
        """Stop commanding (nothing to answer) and report when the state goes stale."""
        if self.last_state_ns is None or self.stale:
            return
        if time.monotonic() - self.last_state_wall > self.state_timeout:
            self.stale = True
            self.stale_entries += 1
            self.last_error = (f'no IMU for more than state_timeout {self.state_timeout:g} s: '
                               'not commanding')
            self.get_logger().warning(self.last_error)
            self._publish_diagnostics()

    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish status and counters on /diagnostics."""
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: controller'
        status.hardware_id = self.vehicle.name
        if self.stale:
            status.level, status.message = DiagnosticStatus.WARN, 'state stale: not commanding'
        elif self.last_state_ns is None:
            status.level, status.message = DiagnosticStatus.OK, 'waiting for imu'
        else:
            status.level = DiagnosticStatus.OK
            status.message = f'{self.controller.law_name}: running'
        values = {'controller': self.controller.law_name, 'updates': str(self.updates),
                  'saturated': 'true' if self.saturated else 'false',
                  'saturated_updates': str(self.saturated_updates),
                  'clamped_setpoints': str(self.clamped_setpoints),
                  'stale_entries': str(self.stale_entries), 'last_error': self.last_error,
                  'stale': 'true' if self.stale else 'false',
                  'state_age_s': ('' if self.last_state_ns is None
                                  else f'{time.monotonic() - self.last_state_wall:.3f}'),
                  'commands_published': str(self.commands_published),
                  'wrapped_setpoints': str(self.wrapped_setpoints)}
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected.items()})
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected_kinds.items()})
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self.diagnostics_pub.publish(array)


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_control controller_node``."""
    return run_node(_make_node, args)


def _make_node(**node_options) -> ControllerNode:
    """Build the node, turning a bad vehicle file or parameter into a one-line error."""
    try:
        return ControllerNode(**node_options)
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {error}') from None
    except ParameterException as error:
        raise ValueError(parameter_error_line(error)) from None


make_controller = _make_node


if __name__ == '__main__':
    raise SystemExit(main())
