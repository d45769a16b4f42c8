"""
ROS 2 node around :class:`quad_plant.simulation.Simulation`.

Publishes what the vehicle's sensors would measure and applies the motor voltages it
is commanded. Two time modes:

* ``realtime``: a wall-clock timer advances the physics; the last command is held
  (zero-order hold) and a failsafe takes over when commands go stale.
* ``lockstep``: the plant owns simulated time. It publishes the state stamped
  with simulated time (and ``/clock``), then waits for the command that answers
  that stamp before stepping, so a run is deterministic and as fast as the
  controller answers. A watchdog re-publishes the state when no answer comes.

Reliability (each behaviour is injected by a test, tests/test_reliability_*.py):

* Failsafe (realtime): when the last valid motor command is older than
  ``command_timeout`` (wall time) the plant applies ``failsafe``: ``hover`` = the hover
  voltage on all four motors (thrust = weight, no torque) or ``off`` = every motor at
  ``voltage_min``. /diagnostics goes WARN at once (``failsafe: true``); the first valid
  command afterwards releases it (OK again) without a restart.
* Bad motor commands (unknown or duplicate joint names, wrong lengths, NaN/Inf, bytes that
  are no JointState) are rejected: the last good command stays in force (and goes stale
  into the failsafe if nothing good follows). Finite voltages outside
  [voltage_min, voltage_max] are clamped (as the supply would) and counted. Each kind has
  a counter in /diagnostics (``rejected_<kind>``, ``clamped_commands``); ``last_error``
  holds the latest reason and the log repeats it, throttled.
* Start-up parameter errors are one line on stderr and exit code 2 (no traceback); run-time
  changes are validated and a rejected value keeps the old one.
* /diagnostics is published every second and at once on a failsafe transition;
  ``states_published`` counts the state (imu) messages sent, for loss checks.
"""

from __future__ import annotations

import math
import time
from typing import Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from quad_msgs_util import topics
from quad_msgs_util.cdr_codec import decode_joint_state, ImuEncoder, JointStateEncoder
from quad_msgs_util.conversions import (stamp_nanoseconds, time_from_nanoseconds,
                                        vector3_stamped)
from quad_msgs_util.latency_histogram import LatencyHistogram
from quad_msgs_util.node_runtime import (parameter_error_line, run_node, stops_quietly,
                                         ThrottledWarnings)
from quad_msgs_util.raw_input import MalformedMessage, read_raw
from quad_plant.attitude import rotation_matrix
from quad_plant.disturbance import DisturbanceSchedule, TorquePulse
from quad_plant.simulation import MODES, Simulation
from quad_plant.vehicle import default_vehicle_file, load_vehicle, VehicleFileError
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import Imu, JointState

TIME_MODES = ('realtime', 'lockstep')
FAILSAFES = ('hover', 'off')
#: Kinds of rejected motor commands, each counted in /diagnostics as ``rejected_<kind>``.
COMMAND_ERRORS = ('unknown_name', 'names', 'length', 'non_finite', 'malformed')
#: Latencies outside [0, this] s come from a clock far off (or a forged stamp): not recorded.
MAX_PLAUSIBLE_LATENCY = 60.0
LOG_THROTTLE = 2.0  # s between two log lines about the same kind of bad input


class CommandError(ValueError):
    """A motor command that cannot be applied; ``kind`` is one of COMMAND_ERRORS."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def command_voltages(names: Sequence[str], efforts: Sequence[float]) -> list[float]:
    """
    Return the motor voltages of a rotor JointState's names and efforts, ordered rotor_1..4.

    Names, when given, must be rotor_1..rotor_4 in any order, each once, with one effort
    each; without names there must be exactly four efforts (rotor order). Raises
    :class:`CommandError` (one line, with its kind) otherwise or for NaN/Inf efforts.
    """
    names = list(names)
    efforts = list(efforts)
    rotors = topics.ROTOR_NAMES
    if names:
        unknown = [n for n in names if n not in rotors]
        if unknown:
            raise CommandError('unknown_name', f'motor command joint names {unknown[:4]} '
                               f'unknown: must be {", ".join(rotors)}')
        if sorted(names) != sorted(rotors):
            raise CommandError('names', f'motor command names {names[:8]}: must be '
                               f'{", ".join(rotors)}, each once')
        if len(efforts) != len(names):
            raise CommandError('length', f'motor command with {len(names)} names and '
                               f'{len(efforts)} efforts: must have one effort per name')
        by_name = dict(zip(names, efforts))
        efforts = [by_name[name] for name in rotors]
    elif len(efforts) != len(rotors):
        raise CommandError('length', f'motor command with {len(efforts)} efforts and no '
                           f'names: must have {len(rotors)} (rotor_1..rotor_4 order)')
    if not all(math.isfinite(v) for v in efforts):
        raise CommandError('non_finite', f'motor command efforts {efforts}: must be finite '
                           'volts')
    return [float(v) for v in efforts]


def _descriptor(description: str, read_only: bool = False,
                low: Optional[float] = None, high: Optional[float] = None,
                integer: bool = False) -> ParameterDescriptor:
    """Parameter descriptor with an optional range."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if integer:
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                                     step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=low,
                                                                  to_value=high)]
    return descriptor


class PlantNode(Node):
    """The simulated quadrotor."""

    def __init__(self, **node_options) -> None:
        """Declare and check the parameters, build the simulation; options go to Node."""
        super().__init__('plant', **node_options)
        declare = self.declare_parameter
        declare('vehicle_file', '', _descriptor(
            'vehicle YAML; empty = share/quad_plant/config/os4.yaml', read_only=True))
        declare('mode', 'attitude', _descriptor(
            'attitude (test stand, translation locked) or free_flight', read_only=True))
        declare('time_mode', 'realtime', _descriptor(
            'realtime (wall-clock timer) or lockstep (waits for each command)',
            read_only=True))
        declare('physics_step', 0.001, _descriptor('RK4 step [s]', True, 1e-4, 1e-2))
        declare('publish_rate', 500.0, _descriptor(
            'state publish (= control) rate [Hz]; 1/rate must be a multiple of physics_step',
            True, 1.0, 2000.0))
        declare('initial_attitude', [0.0, 0.0, 0.0], _descriptor(
            'initial roll, pitch, yaw [rad]', read_only=True))
        declare('max_sim_time', 0.0, _descriptor(
            'stop stepping at this simulated time [s]; 0 = run forever', True, 0.0, 1e6))
        declare('exit_when_done', False, _descriptor(
            'exit the process when max_sim_time is reached', read_only=True))
        declare('min_subscribers', 1, _descriptor(
            'lockstep: wait for this many imu subscribers before the first step', True,
            0, 100, integer=True))
        declare('clock_rate', 100.0, _descriptor(
            'lockstep: /clock publish rate in simulated time [Hz] (every state at most); '
            'each /clock message wakes every use_sim_time node', True, 1.0, 10000.0))
        declare('lockstep_timeout', 0.5, _descriptor(
            'lockstep: re-publish the state after this wall time without an answer [s]',
            False, 0.01, 60.0))
        declare('command_timeout', 0.1, _descriptor(
            'realtime: a command older than this is stale and the failsafe applies [s]',
            False, 0.001, 60.0))
        declare('failsafe', 'hover', _descriptor(
            'realtime, stale command: hover (hover voltage on all motors, no torque) or off '
            '(all motors at voltage_min)'))
        declare('frame_id', 'base_link', _descriptor('body frame (FLU)', read_only=True))
        declare('world_frame_id', 'odom', _descriptor('world frame (ENU)', read_only=True))
        declare('disturbance_start', 0.0, _descriptor(
            'torque pulse start [s]', True, 0.0, 1e6))
        declare('disturbance_duration', 0.0, _descriptor(
            'torque pulse duration [s]; 0 = no pulse', True, 0.0, 1e6))
        declare('disturbance_torque', [0.0, 0.0, 0.0], _descriptor(
            'torque pulse, body FLU [N m]', read_only=True))

        get = self.get_parameter
        self.time_mode = get('time_mode').value
        if self.time_mode not in TIME_MODES:
            raise ValueError(f'parameter time_mode = {self.time_mode!r}: must be one of '
                             f'{", ".join(TIME_MODES)}')
        mode = get('mode').value
        if mode not in MODES:
            raise ValueError(f'parameter mode = {mode!r}: must be one of {", ".join(MODES)}')
        self._check_failsafe(get('failsafe').value)
        vehicle_file = get('vehicle_file').value or default_vehicle_file()
        self.vehicle = load_vehicle(vehicle_file)
        self.sim = Simulation(self.vehicle, mode, get('physics_step').value,
                              initial_attitude=list(get('initial_attitude').value))
        period = 1.0 / get('publish_rate').value
        self.steps_per_period = self.sim.steps_for(round(period / self.sim.physics_step)
                                                   * self.sim.physics_step)
        if abs(self.steps_per_period * self.sim.physics_step - period) > 1e-9:
            raise ValueError(f'parameter publish_rate = {get("publish_rate").value}: 1/rate '
                             f'must be a multiple of physics_step {self.sim.physics_step}')
        if get('disturbance_duration').value > 0.0:
            self.sim.disturbances = DisturbanceSchedule([TorquePulse(
                get('disturbance_start').value, get('disturbance_duration').value,
                tuple(get('disturbance_torque').value))])
        self.max_sim_time_ns = round(get('max_sim_time').value * 1e9)
        self.clock_period_ns = round(1e9 / get('clock_rate').value)
        self.next_clock_ns = 0
        self.next_progress_ns = self.max_sim_time_ns // 10
        self.exit_when_done = get('exit_when_done').value
        self.frame_id = get('frame_id').value
        self.world_frame_id = get('world_frame_id').value
        self.lockstep_timeout = get('lockstep_timeout').value
        self.command_timeout = get('command_timeout').value
        self.failsafe = get('failsafe').value
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos = topics.state_qos()
        self.imu_pub = self.create_publisher(Imu, topics.IMU, qos)
        self.attitude_pub = self.create_publisher(Vector3Stamped, topics.ATTITUDE, qos)
        self.rotor_pub = self.create_publisher(JointState, topics.ROTOR_SPEEDS, qos)
        self.odom_pub = (self.create_publisher(Odometry, topics.ODOM, qos)
                         if self.sim.free_flight else None)
        self.clock_pub = (self.create_publisher(ClockMessage, topics.CLOCK, qos)
                          if self.time_mode == 'lockstep' else None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        # Taken raw and read by quad_msgs_util.cdr_codec, like the imu it sends.
        self.create_subscription(JointState, topics.MOTOR_COMMAND, self._on_command_raw,
                                 topics.command_qos(), raw=True)
        self.imu_encoder = ImuEncoder(self.frame_id)
        self.rotor_encoder = JointStateEncoder(topics.ROTOR_NAMES)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.commands_received = 0
        self.states_published = 0
        self.bad_commands = 0
        self.rejected = dict.fromkeys(COMMAND_ERRORS, 0)
        self.clamped_commands = 0
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.stale_commands = 0
        self.lockstep_timeouts = 0
        self.failsafe_entries = 0
        self.failsafe_active = False
        self.done = False
        self.last_error = ''
        self.latencies = LatencyHistogram()
        self.voltages = [self.sim.hover_voltage] * 4
        self.last_command_wall = time.monotonic()
        self.awaiting_ns: Optional[int] = None
        self.published_wall = 0.0
        self.started = False
        if self.time_mode == 'lockstep':
            self.watchdog = self.create_timer(0.01, self._lockstep_watchdog, clock=self.steady)
        else:
            self.realtime_origin: Optional[float] = None
            self.create_timer(period, self._realtime_tick)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.get_logger().info(
            f'vehicle {self.vehicle.name} ({vehicle_file}), mode {mode}, {self.time_mode}, '
            f'physics {self.sim.physics_step * 1e3:g} ms, publish {1.0 / period:g} Hz, '
            f'hover {self.vehicle.hover_rotor_speed:.1f} rad/s at {self.sim.hover_voltage:.3f} V')

    # -- parameters -------------------------------------------------------------------
    @staticmethod
    def _check_failsafe(value: str) -> None:
        """Reject unknown failsafe names."""
        if value not in FAILSAFES:
            raise ValueError(f'parameter failsafe = {value!r}: must be one of '
                             f'{", ".join(FAILSAFES)}')

    def _on_set_parameters(self, parameters: list) -> SetParametersResult:
        """Validate run-time changes; a rejected value keeps the old one."""
        for parameter in parameters:
            if parameter.name == 'failsafe':
                if parameter.value not in FAILSAFES:
                    return SetParametersResult(
                        successful=False,
                        reason=f'failsafe = {parameter.value!r}: must be one of '
                               f'{", ".join(FAILSAFES)}')
            elif parameter.name in ('command_timeout', 'lockstep_timeout'):
                if not (isinstance(parameter.value, float) and math.isfinite(parameter.value)
                        and parameter.value > 0.0):
                    return SetParametersResult(
                        successful=False,
                        reason=f'{parameter.name} = {parameter.value!r}: must be a finite '
                               'number of seconds > 0')
        for parameter in parameters:
            if parameter.name == 'failsafe':
                self.failsafe = parameter.value
            elif parameter.name == 'command_timeout':
                self.command_timeout = parameter.value
            elif parameter.name == 'lockstep_timeout':
                self.lockstep_timeout = parameter.value
        return SetParametersResult(successful=True)

    # -- publishing -------------------------------------------------------------------
    def _publish_state(self, stamp_ns: int) -> None:
        """
        Publish every sensor topic with one stamp; imu first, since the controller answers it.

        attitude, rotor_speeds and odom are built only while someone subscribes to them
        (lazy publishing): at 500 Hz that saves a third of the plant's publishing cost when
        nothing records or plots them. imu and /clock are always published.
        """
        snapshot = self.sim.snapshot()
        self.imu_pub.publish(self.imu_encoder.encode(
            stamp_ns, snapshot.orientation, snapshot.angular_velocity, snapshot.specific_force))
        self.states_published += 1
        stamp = time_from_nanoseconds(stamp_ns)
        if self.clock_pub is not None and stamp_ns >= self.next_clock_ns:
            self.clock_pub.publish(ClockMessage(clock=stamp))
            self.next_clock_ns = stamp_ns + self.clock_period_ns
        if self.attitude_pub.get_subscription_count():
            self.attitude_pub.publish(vector3_stamped(
                stamp, self.frame_id, (snapshot.roll, snapshot.pitch, snapshot.yaw)))
        if self.rotor_pub.get_subscription_count():
            self.rotor_pub.publish(self.rotor_encoder.encode(stamp_ns, snapshot.rotor_speeds,
                                                             snapshot.voltages))
        if self.odom_pub is not None and self.odom_pub.get_subscription_count():
            self.odom_pub.publish(self._odometry(stamp, snapshot))

    def _odometry(self, stamp, snapshot) -> Odometry:  # noqa: ANN001 - Time, PlantState
        """Pose in the world frame (ENU), twist in the body frame (FLU, REP-105)."""
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.world_frame_id
        odom.child_frame_id = self.frame_id
        pose = odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = snapshot.position
        o = pose.orientation
        o.x, o.y, o.z, o.w = snapshot.orientation
        rot = rotation_matrix(snapshot.roll, snapshot.pitch, snapshot.yaw)
        vx, vy, vz = snapshot.velocity
        body = [rot[0][i] * vx + rot[1][i] * vy + rot[2][i] * vz for i in range(3)]
        twist = odom.twist.twist
        twist.linear.x, twist.linear.y, twist.linear.z = body
        twist.angular.x, twist.angular.y, twist.angular.z = snapshot.angular_velocity
        return odom

    def _finished(self) -> bool:
        """Tell whether max_sim_time is reached; stop the plant (and the process if asked)."""
        if self.max_sim_time_ns and self.sim.time_ns >= self.next_progress_ns:
            self.get_logger().info(f'sim time {self.sim.time:.3f} s of '
                                   f'{self.max_sim_time_ns * 1e-9:g} s')
            self.next_progress_ns += self.max_sim_time_ns // 10
        if self.max_sim_time_ns and self.sim.time_ns >= self.max_sim_time_ns:
            if not self.done:
                self.done = True
                self.get_logger().info(f'reached max_sim_time {self.sim.time:g} s after '
                                       f'{self.commands_received} commands')
                if self.exit_when_done:
                    raise SystemExit(0)
            return True
        return False

    # -- lockstep ---------------------------------------------------------------------
    def _lockstep_publish(self) -> None:
        """Publish the current state and wait for its answer."""
        self.awaiting_ns = self.sim.time_ns
        self.published_wall = time.monotonic()
        self._publish_state(self.awaiting_ns)

    @stops_quietly
    def _lockstep_watchdog(self) -> None:
        """Start when subscribers are there; re-publish a state nobody answered."""
        if self.done:
            return
        if not self.started:
            wanted = self.get_parameter('min_subscribers').value
            if self.imu_pub.get_subscription_count() >= wanted:
                self.started = True
                self._lockstep_publish()
            return
        if time.monotonic() - self.published_wall > self.lockstep_timeout:
            self.lockstep_timeouts += 1
            self.last_error = (f'no command for the state at t={self.sim.time:.3f} s '
                               f'within {self.lockstep_timeout:g} s; re-published')
            self.get_logger().warning(self.last_error, throttle_duration_sec=5.0)
            self._lockstep_publish()

    # -- realtime ---------------------------------------------------------------------
    @stops_quietly
    def _realtime_tick(self) -> None:
        """Catch simulated time up with the wall clock and publish."""
        if self._finished():
            return
        now = time.monotonic()
        if self.realtime_origin is None:
            self.realtime_origin = now
        due = int((now - self.realtime_origin) / self.sim.physics_step) - self.sim.steps
        stale = now - self.last_command_wall > self.command_timeout
        if stale and not self.failsafe_active:
            self.failsafe_active = True
            self.failsafe_entries += 1
            self.last_error = (f'no motor command for {now - self.last_command_wall:.3f} s '
                               f'(> command_timeout {self.command_timeout:g} s): failsafe '
                               f'{self.failsafe}')
            self.get_logger().warning(self.last_error)
            self._publish_diagnostics()
        elif not stale and self.failsafe_active:
            self.failsafe_active = False
            self.get_logger().info('motor commands are back: failsafe released')
            self._publish_diagnostics()
        voltages = self._failsafe_voltages() if self.failsafe_active else self.voltages
        if due > 0:
            self.sim.advance_steps(voltages, min(due, 10 * self.steps_per_period))
        self._publish_state(self.get_clock().now().nanoseconds)

    def _failsafe_voltages(self) -> list[float]:
        """Voltages of the documented safe behaviour."""
        if self.failsafe == 'hover':
            return [self.sim.hover_voltage] * 4
        return [self.vehicle.motor.voltage_min] * 4

    # -- commands ---------------------------------------------------------------------
    def _reject_command(self, error: CommandError) -> None:
        """Count, remember and log (throttled per kind) a rejected motor command."""
        self.bad_commands += 1
        self.rejected[error.kind] += 1
        self.last_error = f'rejected motor command ({error.kind}): {error}'
        self.warnings.warn(error.kind, self.last_error)

    def _clamp_command(self, voltages: list[float]) -> list[float]:
        """Clamp finite voltages to the motor's supply range; count and log it."""
        motor = self.vehicle.motor
        clamped = [min(max(v, motor.voltage_min), motor.voltage_max) for v in voltages]
        if clamped != voltages:
            self.clamped_commands += 1
            self.last_error = (f'motor command voltages {voltages} outside [{motor.voltage_min:g}'
                               f', {motor.voltage_max:g}] V: clamped')
            self.warnings.warn('clamped', self.last_error)
        return clamped

    @stops_quietly
    def _on_command_raw(self, data: bytes) -> None:
        """Read a serialized JointState directly (see quad_msgs_util.cdr_codec) and apply it."""
        try:
            reading = read_raw(data, decode_joint_state, JointState)
        except MalformedMessage as error:
            self._reject_command(CommandError('malformed', str(error)))
            return
        if isinstance(reading, JointState):
            self._on_command(reading)
        else:
            self._apply_command(reading.stamp_ns, reading.name, reading.effort)

    @stops_quietly
    def _on_command(self, message: JointState) -> None:
        """Take a motor command message (see :meth:`_apply_command`)."""
        self._apply_command(stamp_nanoseconds(message.header.stamp), message.name,
                            message.effort)

    def _apply_command(self, stamp_ns: int, names: Sequence[str],
                       efforts: Sequence[float]) -> None:
        """Take a motor command; in lockstep, step when it answers the awaited state."""
        try:
            voltages = self._clamp_command(command_voltages(names, efforts))
        except CommandError as error:
            self._reject_command(error)
            return
        self.commands_received += 1
        if self.commands_received == 1:
            self.get_logger().info(f'first motor command at t={self.sim.time:.3f} s')
        if self.time_mode == 'realtime':
            self.voltages = voltages
            self.last_command_wall = time.monotonic()
            now_ns = self.get_clock().now().nanoseconds
            latency = (now_ns - stamp_ns) * 1e-9
            if stamp_ns > 0 and 0.0 <= latency <= MAX_PLAUSIBLE_LATENCY:
                self.latencies.append(latency)
            return
        if self.awaiting_ns is None or stamp_ns != self.awaiting_ns or self.done:
            self.stale_commands += 1
            return
        self.latencies.append(time.monotonic() - self.published_wall)
        self.voltages = voltages
        self.awaiting_ns = None
        self.sim.advance_steps(voltages, self.steps_per_period)
        if self._finished():
            self._publish_state(self.sim.time_ns)
            return
        self._lockstep_publish()

    # -- diagnostics ------------------------------------------------------------------
    def latency_percentiles(self) -> tuple[float, float, float]:
        """p50, p99 and max of the command latencies since the start [s] (to 0.01 ms)."""
        return self.latencies.percentiles(0.5, 0.99, 1.0)

    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish status, counters and faults on /diagnostics."""
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: plant'
        status.hardware_id = self.vehicle.name
        faults = self.failsafe_active or (
            self.time_mode == 'lockstep' and self.started and not self.done
            and time.monotonic() - self.published_wall > self.lockstep_timeout)
        status.level = DiagnosticStatus.WARN if faults else DiagnosticStatus.OK
        if self.failsafe_active:
            status.message = f'failsafe {self.failsafe}: motor commands stale'
        elif faults:
            status.message = 'lockstep: waiting for a command'
        elif self.done:
            status.message = 'finished (max_sim_time reached)'
        else:
            status.message = 'running' if self.commands_received else 'waiting for commands'
        p50, p99, worst = self.latency_percentiles()
        values = {
            'sim_time': f'{self.sim.time:.6f}', 'time_mode': self.time_mode,
            'commands_received': str(self.commands_received),
            'states_published': str(self.states_published),
            'failsafe': 'true' if self.failsafe_active else 'false',
            'failsafe_mode': self.failsafe,
            'command_age_s': f'{time.monotonic() - self.last_command_wall:.3f}',
            'bad_commands': str(self.bad_commands),
            'stale_commands': str(self.stale_commands),
            'lockstep_timeouts': str(self.lockstep_timeouts),
            'failsafe_entries': str(self.failsafe_entries),
            'latency_p50_ms': f'{p50 * 1e3:.3f}', 'latency_p99_ms': f'{p99 * 1e3:.3f}',
            'latency_max_ms': f'{worst * 1e3:.3f}', 'last_error': self.last_error,
            'clamped_commands': str(self.clamped_commands),
        }
        values.update({f'rejected_{kind}': str(n) for kind, n in self.rejected.items()})
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self.diagnostics_pub.publish(array)

    def summary(self) -> str:
        """One line for the log at shutdown."""
        p50, p99, worst = self.latency_percentiles()
        return (f'plant stopped at t={self.sim.time:.3f} s: {self.commands_received} commands, '
                f'{self.bad_commands} bad, {self.stale_commands} stale, '
                f'{self.lockstep_timeouts} lockstep timeouts, {self.failsafe_entries} '
                f'failsafe entries; latency p50 {p50 * 1e3:.3f} ms p99 {p99 * 1e3:.3f} ms '
                f'max {worst * 1e3:.3f} ms')


def make_plant(**node_options) -> PlantNode:
    """Build the node; an invalid parameter (value, type, range) becomes a one-line error."""
    try:
        return PlantNode(**node_options)
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {error}') from None
    except ParameterException as error:
        raise ValueError(parameter_error_line(error)) from None


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_plant plant_node``."""
    return run_node(make_plant, args, farewell=PlantNode.summary)


if __name__ == '__main__':
    raise SystemExit(main())
