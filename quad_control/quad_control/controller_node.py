"""
ROS 2 node around :class:`quad_control.attitude_controller.AttitudeController`.

Answers every IMU message with a motor command stamped like that message, so it
runs as fast as the plant publishes, in real time and in lockstep alike. The law
(``controller``) can be switched at run time with ``ros2 param set``; the switch
cross-fades the torques over ``blend_time``.

This node is an adapter: it declares the parameters (from
:data:`quad_control.controller_parameters.CONTROLLER_PARAMETERS`, each override checked
before it is declared), decodes the messages, asks :class:`quad_control.input_guard.InputGuard`
what to accept, runs the law and publishes. What is accepted, refused, counted and reported
(stale state, the per-kind rejections ``rejected_<input>_<kind>`` of imu, attitude_setpoint
and attitude_trajectory, the stamp and trajectory-size bounds, the capped reasons) is the
guard's, documented and unit-tested there. ``last_error`` holds the latest reason and the log
repeats it, throttled per kind.

* The imu and attitude_trajectory subscriptions are raw: the IMU is read by
  quad_msgs_util.ros.cdr_codec, the trajectory by quad_control.trajectory_cdr, whose point count
  is checked against ``max_trajectory_points`` before anything else of it is read.
* A trajectory stamped ahead of the states waits for its start: /diagnostics says so
  (``trajectory: scheduled``, its start and the status message), as does the log line.
* The gains of the table laws (``pid.*``, ``lqr.*``, ``geometric.*``, quad_control.laws) are
  declared from their tables too, checked with them and applied all or nothing.
* Issue #13: every law of quad_control.attitude_controller.LAWS behind ``controller``, its
  gains in the start-up and switch log lines. ``lyapunov``/``lyapunov_rate`` carry V as the
  law lays it out (``ControlOutput.lyapunov_layout``: per axis, or the total in x); under a law
  without one (PID) nothing is published there and /diagnostics (key ``lyapunov``) says why.
  Under the fuzzy law an axis no rule acts on is reported (quad_control.fuzzy.idle_rules, with
  the from-rest rule base as the remedy) and, while subscribed, ``fuzzy_rule_strengths``
  (sensor_msgs/JointState: ``<axis>/rule_<k>``, position = firing strength) is published.
* Issue #16, the standard setpoint interfaces (quad_msgs_util.interface; README "Why these
  message types"): ``attitude_setpoint_quaternion`` (QuaternionStamped) is decoded to
  roll, pitch, yaw and held exactly as an ``attitude_setpoint``; ``thrust_setpoint``
  (WrenchStamped, force.z) replaces the hover feed-forward for ``thrust_timeout`` after each
  message; ``rate_setpoint`` (Vector3Stamped, body rates) is tracked for ``rate_timeout``
  under the laws that take body rates (pid, geometric), refused under the others with one
  WARN per law and the counter ``rejected_rate_setpoint_unsupported``. What is refused and
  counted is the guard's, the freshness and the expiries quad_control.reference's; each
  expiry is one WARN line and a /diagnostics update. While subscribed,
  ``attitude_reference_marker`` shows the reference as a ghost axes triad at the vehicle
  (10 Hz at most, wall time).
* Parameters: a bad value at start-up is one line on stderr and exit code 2 (no traceback);
  at run time it is refused with the reason and the old value kept (``vehicle_file`` is
  read-only; a refused ``fuzzy_file`` keeps the loaded system). Changes are checked in the
  on-set callback and applied in the post-set one. Fuzzy files are read by
  quad_msgs_util.yaml_reader: bounded in size, depth and time, never quoted back.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from quad_control.attitude_controller import (AttitudeController, LYAPUNOV_LAYOUTS,
                                              parameter_specs, TABLE_LAWS)
from quad_control.controller_parameters import (check_value, CONTROLLER_PARAMETERS,
                                                GUARD_PARAMETERS, SPECS)
from quad_control.fuzzy import default_fuzzy_file, FuzzySystemError
from quad_control.fuzzy.idle_rules import IdleRuleDetector
from quad_control.input_guard import (cap, Decision, GuardSettings, InputGuard,
                                      trajectory_from_message)
from quad_control.laws.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.laws.lyapunov import check_gains
from quad_control.laws.parameters import validated
from quad_control.reference import ghost_triad, ReferenceGenerator
from quad_msgs_util.attitude_math import quaternion_from_euler
from quad_msgs_util.interface import (ATTITUDE_REFERENCE_MARKER, ATTITUDE_SETPOINT_QUATERNION,
                                      frame_prefix, RATE_SETPOINT, THRUST_SETPOINT)
from quad_msgs_util.parameter_table import resolving_file
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.cdr_codec import decode_imu, JointStateEncoder
from quad_msgs_util.ros.conversions import (stamp_nanoseconds, time_from_nanoseconds,
                                            vector3_stamped, vector3_values, wrench_stamped)
from quad_msgs_util.ros.node_runtime import run_node, stops_quietly, ThrottledWarnings
from quad_msgs_util.ros.parameter_declaration import as_given, declare_checked, leniently
from quad_msgs_util.ros.serialized_input import MalformedMessage, read_raw
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle, VehicleFileError
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

LOG_THROTTLE = 2.0  # s between two log lines about the same kind of bad input
GAINS = ('k1', 'k2', 'k3')
#: The gains of the table laws (pid.*, lqr.*, geometric.*: quad_control.laws), declared too.
LAW_SPECS = {spec.name: spec for spec in parameter_specs()}
_LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN}
#: Per-rule firing strengths of the fuzzy law (sensor_msgs/JointState, lazy; README).
FUZZY_RULE_STRENGTHS = 'fuzzy_rule_strengths'
#: The rule base that moves from rest (ours), named as the remedy when the paper's is stuck.
FROM_REST_FILE = 'fuzzy_lyapunov_from_rest.yaml'
#: Least wall time between two reference markers [s]: RViz needs no more than 10 Hz.
MARKER_PERIOD = 0.1
#: Colours (r, g, b) of the ghost triad's x, y, z arrows; translucent, so the vehicle shows.
MARKER_COLOURS = ((1.0, 0.3, 0.3), (0.3, 1.0, 0.3), (0.3, 0.5, 1.0))

__all__ = ['ControllerNode', 'main', 'make_controller', 'trajectory_from_message']


class ControllerNode(Node):
    """The attitude controller."""

    def __init__(self, **node_options: Any) -> None:
        """Check and declare the parameters, build the controller; options go to Node."""
        # Overrides are declared as given (no descriptor, so nothing can fail), read, checked
        # against the table, and only then declared with their descriptors.
        super().__init__('controller', automatically_declare_parameters_from_overrides=True,
                         **node_options)
        self._declare_checked()
        get = self.get_parameter
        law = get('controller').value
        vehicle_file = get('vehicle_file').value or default_vehicle_file()
        self.vehicle = load_vehicle(vehicle_file)
        gains = check_gains([get(name).value for name in GAINS])
        try:
            self.controller = AttitudeController(
                self.vehicle, law, gains, fuzzy_file=get('fuzzy_file').value or None,
                blend_time=get('blend_time').value,
                tilt_compensation=get('tilt_compensation').value,
                law_parameters={name: get(name).value for name in LAW_SPECS})
        except (FuzzySystemError, OSError) as error:
            raise ValueError(f'parameter fuzzy_file: {cap(str(error))}') from None
        self.frame_id = get('frame_id').value
        try:
            self.marker_frame = frame_prefix(get('frame_prefix').value,
                                             self.get_namespace()) + self.frame_id
        except ValueError as error:
            raise ValueError(cap(str(error))) from None
        self.hardware_id = cap(self.vehicle.name, 64)
        self.guard = InputGuard(GuardSettings(
            **{name: get(name).value for name in GUARD_PARAMETERS},
            max_thrust=self.controller.max_thrust))
        self.references = ReferenceGenerator(thrust_timeout=get('thrust_timeout').value,
                                             rate_timeout=get('rate_timeout').value)
        self._rates_refused_for = ''  # the law the one "takes no body rates" WARN was for
        self.pending_law: Optional[str] = None
        self._fuzzy_loaded: Optional[tuple[str, FuzzyLyapunovLaw]] = None
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        qos = topics.state_qos()
        self.command_pub = self.create_publisher(JointState, topics.MOTOR_COMMAND, qos)
        self.reference_pub = self.create_publisher(Vector3Stamped, topics.ATTITUDE_REFERENCE,
                                                   qos)
        self.effort_pub = self.create_publisher(WrenchStamped, topics.CONTROL_EFFORT, qos)
        self.lyapunov_pub = self.create_publisher(Vector3Stamped, topics.LYAPUNOV, qos)
        self.lyapunov_rate_pub = self.create_publisher(Vector3Stamped, topics.LYAPUNOV_RATE,
                                                       qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        self.rule_strengths_pub = self.create_publisher(JointState, FUZZY_RULE_STRENGTHS, qos)
        self.marker_pub = self.create_publisher(MarkerArray, ATTITUDE_REFERENCE_MARKER, qos)
        self._marker_wall = -math.inf
        self.idle_rules = IdleRuleDetector(remedy=self.from_rest_remedy())
        self._rule_names: tuple[Any, list[str]] = (None, [])
        self.monitoring_pubs = (self.reference_pub, self.effort_pub, self.lyapunov_pub,
                                self.lyapunov_rate_pub)
        self.command_encoder = JointStateEncoder(topics.ROTOR_NAMES)
        inputs = topics.input_qos()
        # Taken raw: the imu read by quad_msgs_util.ros.cdr_codec (a fifth of the cycle's CPU
        # saved), the trajectory by quad_control.trajectory_cdr (its size checked first).
        self.create_subscription(Imu, topics.IMU, self._on_imu_raw, inputs, raw=True)
        self.create_subscription(Vector3Stamped, topics.ATTITUDE_SETPOINT, self._on_setpoint,
                                 inputs)
        self.create_subscription(JointTrajectory, topics.ATTITUDE_TRAJECTORY,
                                 self._on_trajectory_raw, inputs, raw=True)
        self.create_subscription(QuaternionStamped, ATTITUDE_SETPOINT_QUATERNION,
                                 self._on_setpoint_quaternion, inputs)
        self.create_subscription(WrenchStamped, THRUST_SETPOINT, self._on_thrust_setpoint,
                                 inputs)
        self.create_subscription(Vector3Stamped, RATE_SETPOINT, self._on_rate_setpoint, inputs)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.updates = 0
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.commands_published = 0
        self.saturated_updates = 0
        self.saturated = False
        self.create_timer(0.05, self._check_stale, clock=self.steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.get_logger().info(f'controller {law}, vehicle {self.hardware_id}, '
                               f'{self.law_settings(law)}')

    # -- parameters -------------------------------------------------------------------
    def law_settings(self, law: str) -> str:
        """Say what parametrises ``law`` (its gains, or the fuzzy file), for the log."""
        if law == 'lyapunov':
            gains = self.controller.laws['lyapunov'].gains  # type: ignore[union-attr]
            return 'gains ' + ', '.join(f'{name}={value:g}' for name, value in zip(GAINS, gains))
        if law == 'fuzzy':
            path = self.get_parameter('fuzzy_file').value
            if path == self._default_fuzzy_file:
                path = "the default (the paper's)"
            fuzzy = self.controller.laws['fuzzy']
            rules = ', '.join(f'{axis} {len(getattr(fuzzy, axis + "_system").rules)}'
                              for axis in ('roll', 'pitch', 'yaw'))
            return f'fuzzy_file {path} (rules: {rules})'
        if law in TABLE_LAWS:
            values = self.controller.laws[law].parameters  # type: ignore[union-attr]
            return 'gains ' + ', '.join(f'{name}={value:g}' for name, value in values.items())
        return ''

    def _declare_checked(self) -> None:
        """
        Check every override against the table, then declare the table's parameters.

        The controller's own parameters are checked strictly, the table laws' gains as a file
        is (an integer for a float gain is taken as that float); rclpy's own are not checked.
        """
        checks = {name: as_given(spec) for name, spec in SPECS.items()}
        checks.update((name, leniently(spec, cap)) for name, spec in LAW_SPECS.items())
        # Declared as the files read (full paths), so that a dump reloads to the same.
        for name, default_file in (('vehicle_file', default_vehicle_file),
                                   ('fuzzy_file', default_fuzzy_file)):
            checks[name] = resolving_file(name, checks[name], default_file)
            if not self.has_parameter(name):
                self.declare_parameter(name, '')  # so that the default is resolved too
        self._default_fuzzy_file = ''  # declared as its path: the log says "the default"
        with contextlib.suppress(OSError):
            self._default_fuzzy_file = default_fuzzy_file()
        declare_checked(self, CONTROLLER_PARAMETERS + tuple(LAW_SPECS.values()), checks)

    def _check_parameters(self, parameters: list) -> SetParametersResult:
        """Check run-time changes (rclpy has checked type, range and read-only before)."""
        updates = {p.name: p.value for p in parameters}
        for name, value in updates.items():
            spec = SPECS.get(name)
            reason = check_value(spec, value) if spec else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        gains = [updates.get(name, self.get_parameter(name).value) for name in GAINS]
        law_updates = {name: value for name, value in updates.items() if name in LAW_SPECS}
        try:
            check_gains(gains)
            if law_updates:
                validated(tuple(LAW_SPECS.values()), self.controller.law_parameters(),
                          law_updates)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=cap(str(error)))
        if 'fuzzy_file' in updates:
            # Loaded here, so that a bad file is refused with its reason; installed by
            # _apply_parameters once every check has passed.
            path = updates['fuzzy_file']
            try:
                law = FuzzyLyapunovLaw(self.vehicle, fuzzy_file=path or None)
            except (FuzzySystemError, OSError, ValueError) as error:
                return SetParametersResult(successful=False,
                                           reason=f'parameter fuzzy_file: {cap(str(error))}')
            self._fuzzy_loaded = (path, law)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list) -> None:
        """Apply accepted run-time changes (after rclpy has stored them)."""
        for parameter in parameters:
            name, value = parameter.name, parameter.value
            if name in GUARD_PARAMETERS:
                setattr(self.guard.settings, name, value)
            elif name == 'controller':
                self.pending_law = value  # switched at the next state: the fade needs its time
            elif name == 'blend_time':
                self.controller.blend_time = value
                if value == 0.0:
                    # update() divides by blend_time while a cross-fade is in progress.
                    self.controller.reset_transients()
            elif name == 'tilt_compensation':
                self.controller.tilt_compensation = value
            elif name == 'thrust_timeout':
                self.references.thrust.timeout = value
            elif name == 'rate_timeout':
                self.references.rates.timeout = value
            elif name == 'fuzzy_file' and self._fuzzy_loaded is not None:
                path, law = self._fuzzy_loaded
                self._fuzzy_loaded = None
                if path == value:
                    self.controller.laws['fuzzy'] = law
        if any(parameter.name in GAINS for parameter in parameters):
            self.controller.set_gains([self.get_parameter(name).value for name in GAINS])
        law_updates = {p.name: p.value for p in parameters if p.name in LAW_SPECS}
        if law_updates:
            self.controller.set_law_parameters(law_updates)

    # -- inputs -----------------------------------------------------------------------
    def _log(self, decision: Decision) -> bool:
        """Log what the guard decided (throttled per kind); return whether it accepted."""
        for key, text in decision.notes:
            self.warnings.warn(key, text)
        if decision.rejection:
            self.warnings.warn(decision.key, decision.rejection)
            return False
        return True

    @stops_quietly
    def _on_setpoint(self, message: Vector3Stamped) -> None:
        """Hold a new attitude setpoint (cancels a trajectory and body rates)."""
        self._hold(self.guard.setpoint(vector3_values(message)), 'setpoint')

    @stops_quietly
    def _on_setpoint_quaternion(self, message: QuaternionStamped) -> None:
        """Hold a new attitude setpoint given as a quaternion (decoded, then as Euler's)."""
        q = message.quaternion
        self._hold(self.guard.quaternion_setpoint((q.x, q.y, q.z, q.w)),
                   'quaternion setpoint')

    def _hold(self, decision: Decision, what: str) -> None:
        """Hold an accepted attitude setpoint: the one path of both setpoint topics."""
        if not self._log(decision):
            return
        setpoint = decision.value
        self.references.set_setpoint(*setpoint)
        self.get_logger().info(f'{what} accepted: roll {setpoint[0]:.6f} pitch '
                               f'{setpoint[1]:.6f} yaw {setpoint[2]:.6f} rad',
                               throttle_duration_sec=1.0)

    def _state_time(self) -> Optional[float]:
        """Return the latest state's time [s] (the streamed setpoints' clock), if any."""
        last = self.guard.last_state_ns
        return None if last is None else last * 1e-9

    @stops_quietly
    def _on_thrust_setpoint(self, message: WrenchStamped) -> None:
        """Apply a collective thrust instead of the hover feed-forward (for thrust_timeout)."""
        f, t = message.wrench.force, message.wrench.torque
        decision = self.guard.thrust_setpoint((f.x, f.y, f.z), (t.x, t.y, t.z))
        if not self._log(decision):
            return
        starting = self.references.thrust.value is None
        self.references.set_thrust(decision.value, self._state_time())
        if starting:
            self.get_logger().info(
                f'thrust_setpoint {decision.value:.3f} N replaces the hover feed-forward '
                f'(each for thrust_timeout {self.references.thrust.timeout:g} s)')

    @stops_quietly
    def _on_rate_setpoint(self, message: Vector3Stamped) -> None:
        """Track body rates (for rate_timeout) under a law that takes them; else refuse."""
        law = self.pending_law or self.controller.law_name
        unsupported = '' if self.controller.supports_body_rates(law) else law
        decision = self.guard.rate_setpoint(vector3_values(message), unsupported)
        if decision.key == 'rate_setpoint_unsupported':
            if self._rates_refused_for != law:  # once per law: the counter says the rest
                self._rates_refused_for = law
                self.get_logger().warning(decision.rejection)
            return
        if not self._log(decision):
            return
        starting = self.references.rates.value is None
        self.references.set_body_rates(decision.value, self._state_time())
        if starting:
            rates = ', '.join(f'{v:.3f}' for v in decision.value)
            self.get_logger().info(
                f'rate_setpoint accepted: tracking body rates ({rates}) rad/s under {law} '
                f'(each for rate_timeout {self.references.rates.timeout:g} s)')

    @stops_quietly
    def _on_trajectory_raw(self, data: bytes) -> None:
        """Read a serialized JointTrajectory (size first, see trajectory_cdr) and follow it."""
        started = time.perf_counter()
        decision = self.guard.trajectory_bytes(
            data, lambda raw: deserialize_message(raw, JointTrajectory))
        self._follow(decision, time.perf_counter() - started)

    @stops_quietly
    def _on_trajectory(self, message: JointTrajectory) -> None:
        """Follow a JointTrajectory object (tests, and what rclpy read)."""
        self._follow(self.guard.trajectory_message(message))

    def _follow(self, decision: Decision, took: Optional[float] = None) -> None:
        """
        Follow an accepted trajectory from its stamp (zero stamp: the next state).

        ``took`` is how long reading and checking it held the control thread [s], logged
        (tests/benchmarks/bench_trajectory.py reports it).
        """
        if not self._log(decision):
            return
        trajectory, start_ns = decision.value
        self.references.set_trajectory(trajectory, start_ns * 1e-9 if start_ns else None)
        when = ''
        if start_ns:
            when = f'; starts at t={start_ns * 1e-9:.3f} s'
            if self.guard.last_state_ns is not None:
                when += f' (in {(start_ns - self.guard.last_state_ns) * 1e-9:.3f} s)'
        cost = f' (read and checked in {took * 1e3:.1f} ms)' if took is not None else ''
        self.get_logger().info(f'trajectory accepted: {len(trajectory.times)} points over '
                               f'{trajectory.duration:g} s on {", ".join(trajectory.axes)}'
                               f'{when}{cost}')

    @stops_quietly
    def _on_imu_raw(self, data: bytes) -> None:
        """Read a serialized Imu directly (see quad_msgs_util.ros.cdr_codec) and control."""
        try:
            reading = read_raw(data, decode_imu, Imu)
        except MalformedMessage as error:
            self._log(self.guard.reject('imu', 'malformed', f'{error}: dropped'))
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
        decision = self.guard.imu(stamp_ns, quaternion, rates,
                                  self.get_clock().now().nanoseconds, time.monotonic())
        if not self._log(decision):
            return
        state = decision.value
        if decision.recovered:
            self.get_logger().info('state is back: commanding again')
            self._publish_diagnostics()
        if self.pending_law is not None:
            self._switch(state)
        reference = self.references.sample(state.time, state.angles)
        if self.references.events:
            for event in self.references.events:
                self.get_logger().warning(event)
            self.references.events.clear()
            self._publish_diagnostics()
        try:
            output = self.controller.update(state, reference)
        except (ArithmeticError, ValueError) as error:
            self._log(self.guard.reject('imu', 'output', f'control law failed for state {state}'
                                        f': {type(error).__name__}: {error}: command dropped'))
            return
        numbers = (reference.angles + (output.thrust,) + tuple(output.torque)
                   + tuple(output.rotor_speeds) + tuple(output.voltages)
                   + tuple(output.lyapunov) + tuple(output.lyapunov_rate))
        if not all(math.isfinite(v) for v in numbers):
            # Never publish NaN/Inf: the plant keeps the last good command (and goes into its
            # failsafe if no good one follows). The input checks should make this
            # unreachable; forget the Lyapunov history so one bad update cannot poison the
            # next dV/dt.
            self.controller.reset_transients()
            self._log(self.guard.reject('imu', 'output', f'control output not finite for state '
                                        f'{state} and reference {reference}: command dropped'))
            return
        self.updates += 1
        self.commands_published += 1
        self.saturated_updates += output.saturated
        self.saturated = output.saturated
        self.command_pub.publish(self.command_encoder.encode(stamp_ns, output.rotor_speeds,
                                                             output.voltages))
        self._publish_monitoring(stamp_ns, reference.angles, output)
        self._publish_marker(stamp_ns, state, reference)
        self._watch_fuzzy(stamp_ns, state, reference)

    def _switch(self, state: Any) -> None:
        """Switch to the pending law; a law without body rates ends rate tracking (level)."""
        law = self.pending_law
        self.controller.switch(law, state.time)
        self.get_logger().info(f'law switched to {law} at t={state.time:.3f} s, '
                               f'cross-fade {self.controller.blend_time:g} s; '
                               f'{self.law_settings(law)}')
        self.pending_law = None
        self._rates_refused_for = ''
        if not self.controller.supports_body_rates(law) and \
                self.references.end_body_rates(state.yaw):
            self.get_logger().warning(f'rate_setpoint: {law} takes no body rates: rate '
                                      f'tracking ended, levelled at yaw {state.yaw:.3f} rad')

    def _publish_marker(self, stamp_ns: int, state: Any, reference: Any) -> None:
        """
        Publish the reference as a ghost axes triad, while subscribed, 10 Hz at most.

        Three translucent arrows (x red, y green, z blue) in the body frame
        ``<frame_prefix><frame_id>`` (the plant's TF name of the body) at its origin, turned
        by the reference relative to the body (conj(q) q_ref): drawn through TF they stand at
        the vehicle with the reference's world attitude. The controller knows no position, so
        the body frame is the one that puts them there.
        """
        if not self.marker_pub.get_subscription_count():
            return
        wall = time.monotonic()
        if wall - self._marker_wall < MARKER_PERIOD:
            return
        self._marker_wall = wall
        orientation = state.orientation or quaternion_from_euler(*state.angles)
        stamp = time_from_nanoseconds(stamp_ns)
        length = 2.0 * self.vehicle.arm_length
        markers = MarkerArray()
        for index, (rotation, colour) in enumerate(zip(ghost_triad(orientation,
                                                                   reference.angles),
                                                       MARKER_COLOURS)):
            marker = Marker()
            marker.header.stamp = stamp
            marker.header.frame_id = self.marker_frame
            marker.ns = 'attitude_reference'
            marker.id = index
            marker.type = Marker.ARROW
            marker.action = Marker.ADD
            (marker.pose.orientation.x, marker.pose.orientation.y,
             marker.pose.orientation.z, marker.pose.orientation.w) = rotation
            marker.scale.x, marker.scale.y, marker.scale.z = length, 0.1 * length, 0.2 * length
            marker.color.r, marker.color.g, marker.color.b = colour
            marker.color.a = 0.5
            marker.lifetime.nanosec = 500_000_000  # gone half a second after the controller
            markers.markers.append(marker)
        self.marker_pub.publish(markers)

    def _publish_monitoring(self, stamp_ns: int, angles: tuple, output: Any) -> None:
        """
        Publish reference, effort, V and dV/dt, each only while someone subscribes (lazy).

        V as the law gives it (``output.lyapunov_layout``: per axis or the total in x); a law
        without one (PID, layout ``none``) publishes nothing on ``lyapunov`` and
        ``lyapunov_rate`` rather than zeros that would read as "converged" (/diagnostics says
        so under the key ``lyapunov``).
        """
        wanted = {publisher for publisher in self.monitoring_pubs
                  if publisher.get_subscription_count()}
        if output.lyapunov_layout == 'none':
            wanted -= {self.lyapunov_pub, self.lyapunov_rate_pub}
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

    def _watch_fuzzy(self, stamp_ns: int, state: Any, reference: Any) -> None:
        """
        While the fuzzy law is active: warn of axes no rule acts on, publish rule strengths.

        The paper's rule base gives U = 0 wherever e_dot = 0 (no rule fires), so from rest the
        vehicle never moves toward a new setpoint. quad_control.fuzzy.idle_rules says when an
        axis' error has been above 2 deg with no rule fired for 1 s of the states' time
        (simulated time in lockstep): once, with the remedy, in the log (WARN) and in
        /diagnostics (WARN), and again when it clears. The strengths come from the engine
        (``FuzzySystem.rule_strengths``, no centroid) at the law's own e and e_dot; they are
        published only while ``fuzzy_rule_strengths`` has a subscriber.
        """
        active = self.controller.law_name == 'fuzzy'
        if not active and not self.idle_rules.warning_axes:
            return
        law = self.controller.laws['fuzzy']
        errors, rates = law.errors(state, reference)  # type: ignore[union-attr]
        systems = (law.roll_system, law.pitch_system, law.yaw_system)  # type: ignore
        if active:  # written out: this runs at every update of the fuzzy law (about 5 us)
            strengths = (systems[0].rule_strengths(errors[0], rates[0]),
                         systems[1].rule_strengths(errors[1], rates[1]),
                         systems[2].rule_strengths(errors[2], rates[2]))
            strongest = (max(strengths[0], default=0.0), max(strengths[1], default=0.0),
                         max(strengths[2], default=0.0))
        else:
            strengths, strongest = ((), (), ()), (0.0, 0.0, 0.0)
        events = self.idle_rules.update(state.time, errors, strongest, active)
        for event in events:
            if event.kind == 'started':
                self.get_logger().warning(f'fuzzy: {event.message}')
            else:
                self.get_logger().info(f'fuzzy: {event.message}: warning cleared')
        if events:
            self._publish_diagnostics()
        if active and self.rule_strengths_pub.get_subscription_count():
            if self._rule_names[0] is not law:
                self._rule_names = (law, [f'{axis}/rule_{k}' for axis, system
                                          in zip(topics.AXIS_NAMES, systems)
                                          for k in range(len(system.rules))])
            message = JointState(name=self._rule_names[1],
                                 position=[value for axis in strengths for value in axis])
            message.header.stamp = time_from_nanoseconds(stamp_ns)
            self.rule_strengths_pub.publish(message)

    @staticmethod
    def from_rest_remedy() -> str:
        """Say what to do when the fuzzy rules leave an error alone (the from-rest file)."""
        try:
            path = os.path.join(os.path.dirname(default_fuzzy_file()), FROM_REST_FILE)
        except OSError:  # no paper file found either: name it as installed
            path = f'share/quad_control/config/{FROM_REST_FILE}'
        return ("the rule base gives U = 0 here (the paper's rules do not act at e_dot = 0); "
                f'remedy: set fuzzy_file to {path} (our rule base that moves from rest, not '
                "the paper's; docs/CONTROLLERS.md)")

    # -- health -----------------------------------------------------------------------
    @stops_quietly
    def _check_stale(self) -> None:
        """Stop commanding (nothing to answer) and report when the state goes stale."""
        warning = self.guard.check_stale(time.monotonic())
        if warning:
            self.get_logger().warning(warning)
            self._publish_diagnostics()

    def trajectory_values(self) -> tuple[dict[str, str], str]:
        """Return the trajectory's /diagnostics values and a note for the status message."""
        trajectory, start = self.references.trajectory, self.references.start_time
        if trajectory is None:
            return {'trajectory': 'none'}, ''
        values = {'trajectory_points': str(len(trajectory.times)),
                  'trajectory_duration_s': f'{trajectory.duration:g}'}
        if start is None:
            return {'trajectory': 'starting', **values}, ''
        now_ns = self.guard.last_state_ns
        values.update({'trajectory_start_s': f'{start:.3f}',
                       'trajectory_end_s': f'{start + trajectory.duration:.3f}'})
        if now_ns is not None and start > now_ns * 1e-9:
            wait = start - now_ns * 1e-9
            return ({'trajectory': 'scheduled', **values, 'trajectory_starts_in_s':
                     f'{wait:.3f}'},
                    f'; trajectory of {len(trajectory.times)} points scheduled at '
                    f't={start:.3f} s (in {wait:.3f} s)')
        return {'trajectory': 'active', **values}, ''

    def streamed_values(self) -> dict[str, str]:
        """Return the thrust and rate setpoints' /diagnostics values (source, age, expiries)."""
        now = self._state_time()
        thrust, rates = self.references.thrust, self.references.rates
        law = self.pending_law or self.controller.law_name
        age = thrust.age(now)
        values = {'thrust': ('hover feed-forward' if thrust.value is None
                             else f'thrust_setpoint {thrust.value:.3f} N'),
                  'thrust_setpoint_age_s': '' if age is None else f'{age:.3f}',
                  'thrust_setpoint_expiries': str(thrust.expiries)}
        age = rates.age(now)
        if rates.value is not None:
            values['rate_setpoint'] = 'tracking ' + ', '.join(f'{v:.3f}' for v in rates.value)
        elif self.controller.supports_body_rates(law):
            values['rate_setpoint'] = 'none'
        else:
            values['rate_setpoint'] = f'none: {law} takes no body rates (pid, geometric do)'
        values.update({'rate_setpoint_age_s': '' if age is None else f'{age:.3f}',
                       'rate_setpoint_expiries': str(rates.expiries)})
        return values

    def lyapunov_layout_text(self) -> str:
        """Say what ``lyapunov`` holds under the active law (/diagnostics key ``lyapunov``)."""
        layout = self.controller.law.lyapunov_layout
        if layout == 'none':
            return (f'none: {self.controller.law_name} has no Lyapunov function; nothing is '
                    'published on lyapunov and lyapunov_rate')
        return f'{layout}: {LYAPUNOV_LAYOUTS[layout]}'

    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish status and counters on /diagnostics."""
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: controller'
        status.hardware_id = self.hardware_id
        trajectory, note = self.trajectory_values()
        health = self.guard.status()
        idle = self.idle_rules.warning_axes
        if health is not None:
            status.level, status.message = _LEVELS[health[0]], health[1]
        elif idle:
            status.level = DiagnosticStatus.WARN
            status.message = (f'fuzzy: no rule fires on {", ".join(idle)} with an error above '
                              f'{math.degrees(self.idle_rules.error_threshold):g} deg for '
                              f'{self.idle_rules.hold_time:g} s: {self.idle_rules.remedy}')
        else:
            status.level = DiagnosticStatus.OK
            status.message = f'{self.controller.law_name}: running{note}'
        values = {'controller': self.controller.law_name, 'updates': str(self.updates),
                  'saturated': 'true' if self.saturated else 'false',
                  'saturated_updates': str(self.saturated_updates),
                  'commands_published': str(self.commands_published),
                  'lyapunov': self.lyapunov_layout_text(),
                  'fuzzy_idle_axes': ', '.join(idle) or 'none'}
        values.update(self.guard.values(time.monotonic()))
        values.update(trajectory)
        values.update(self.streamed_values())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self.diagnostics_pub.publish(array)


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_control controller_node``."""
    return run_node(make_controller, args)


def make_controller(**node_options: Any) -> ControllerNode:
    """Build the node, turning a bad vehicle file into a one-line error."""
    try:
        return ControllerNode(**node_options)
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {cap(str(error))}') from None


if __name__ == '__main__':
    raise SystemExit(main())
