"""
Example of a larger stack built on ours: a position controller that flies waypoints.

Not part of the attitude controller: a separate node (``example_position_controller``) that
talks to it only through its public topics, the way a flight stack's outer loop would. It
reads ``odom`` (nav_msgs/Odometry of the free-flight plant: pose in the world frame ENU, twist
in the body frame FLU) and sends, at ``control_rate`` in the time of the odom stamps,

* ``attitude_setpoint_quaternion`` (geometry_msgs/QuaternionStamped, body FLU -> world ENU,
  frame_id the odom's world frame) and
* ``thrust_setpoint`` (geometry_msgs/WrenchStamped, force.z the collective thrust [N] along
  body +z, frame_id the odom's body frame, every other component 0),

both stamped with the odom stamp they answer. The law and the waypoint sequencing are the pure
:mod:`quad_control.examples.position_law`; this node declares, decodes, calls it and publishes.

A waypoint reached (inside ``arrival_radius``, slower than ``arrival_speed``, for ``dwell``
seconds) is logged, published on ``waypoint_reached`` (geometry_msgs/PoseStamped: the waypoint,
stamped with the time it was reached; reliable, transient local, so a late subscriber gets the
arrivals so far) and reported at once on /diagnostics (``waypoints_reached``,
``last_arrival_error_m``, ...). After the last one the vehicle holds it.

Bad input never stops the node: an odom with a non-finite or zero-norm value is refused (counted,
logged throttled), a bad parameter is a one-line error at start-up (exit 2) and refused with
its reason at run time (the old value kept).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, QuaternionStamped, WrenchStamped
from nav_msgs.msg import Odometry
from quad_control.examples.position_law import (Arrival, PositionCommand, PositionLaw,
                                                WaypointSequencer, world_velocity)
from quad_control.examples.position_parameters import (check_parameter, LAW_NAMES,
                                                       POSITION_PARAMETERS, PositionSettings,
                                                       SEQUENCER_NAMES, settings_from_values,
                                                       SPECS, VehicleNumbers)
from quad_control.mixer import Mixer
from quad_msgs_util.interface import ATTITUDE_SETPOINT_QUATERNION, Qos, THRUST_SETPOINT
from quad_msgs_util.parameter_table import quoted, resolving_file
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.conversions import stamp_nanoseconds, time_from_nanoseconds
from quad_msgs_util.ros.node_runtime import run_node, stops_quietly, ThrottledWarnings
from quad_msgs_util.ros.parameter_declaration import as_given, declare_checked
from quad_msgs_util.vehicle_parameters import (default_vehicle_file, load_vehicle,
                                               VehicleFileError)
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Arrivals, one geometry_msgs/PoseStamped each.
WAYPOINT_REACHED = 'waypoint_reached'
#: Kept for late subscribers (transient local): more arrivals than this are not replayed.
ARRIVALS_KEPT = 100
LOG_THROTTLE = 2.0  # s between two log lines about the same kind of bad input
ODOM_TIMEOUT = 1.0  # s (wall) without odom before /diagnostics says WARN
USAGE = """usage: example_position_controller [--ros-args -p "waypoints:=[x, y, z, yaw, ...]" ...]

An example of a stack built on ours: flies the free-flight vehicle through waypoints by
sending attitude_setpoint_quaternion and thrust_setpoint to controller_node (same namespace);
reads odom (plant_node -p mode:=free_flight). Arrivals: log, waypoint_reached, /diagnostics.

parameters:
"""


Triple = tuple[float, ...]


def odom_values(message: Odometry) -> tuple[Triple, Triple, Triple]:
    """Return position, orientation (x, y, z, w) and body velocity; ValueError if not finite."""
    pose, twist = message.pose.pose, message.twist.twist
    position = (pose.position.x, pose.position.y, pose.position.z)
    o = pose.orientation
    orientation = (o.x, o.y, o.z, o.w)
    velocity = (twist.linear.x, twist.linear.y, twist.linear.z)
    values = position + orientation + velocity
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f'odom with a non-finite value (position {quoted(position)}, '
                         f'orientation {quoted(orientation)}, linear velocity '
                         f'{quoted(velocity)}): dropped')
    norm = math.sqrt(sum(v * v for v in orientation))
    if not 0.5 < norm < 1.5:
        raise ValueError(f'odom orientation {quoted(orientation)}: norm {norm:.3g} is not a '
                         'rotation (must be about 1): dropped')
    return position, tuple(v / norm for v in orientation), velocity


class PositionControllerNode(Node):
    """Flies the free-flight vehicle through waypoints by sending attitude and thrust."""

    def __init__(self, **node_options: Any) -> None:
        """Check and declare the parameters, build the law; options go to Node."""
        super().__init__('position_controller',
                         automatically_declare_parameters_from_overrides=True, **node_options)
        self._declare_checked()
        vehicle_file = self.get_parameter('vehicle_file').value
        vehicle = load_vehicle(vehicle_file)
        mixer = Mixer(vehicle)
        self.vehicle_name = vehicle.name[:64]
        self.vehicle = VehicleNumbers(vehicle.mass, vehicle.gravity,
                                      4.0 * mixer.b * mixer.max_speed ** 2)
        self.settings = settings_from_values(self._values(), self.vehicle)
        self.law = PositionLaw(self.settings.limits, self.settings.gains)
        self.sequencer = self._sequencer(self.settings)
        self._pending: Optional[PositionSettings] = None
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        qos = topics.state_qos()
        self.attitude_pub = self.create_publisher(QuaternionStamped,
                                                  ATTITUDE_SETPOINT_QUATERNION, qos)
        self.thrust_pub = self.create_publisher(WrenchStamped, THRUST_SETPOINT, qos)
        self.arrival_pub = self.create_publisher(
            PoseStamped, WAYPOINT_REACHED,
            topics.qos_profile(Qos(durability='transient_local', depth=ARRIVALS_KEPT)))
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        # Best effort, only the newest: when this node falls behind a fast lockstep plant it
        # answers the latest state, not a queue of old ones.
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1,
            reliability=ReliabilityPolicy.BEST_EFFORT))

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.last_stamp_ns: Optional[int] = None
        self.last_update_ns: Optional[int] = None
        self.next_update_ns = 0
        self.last_odom_wall: Optional[float] = None
        self.world_frame = 'odom'
        self.counts = {'odom_received': 0, 'odom_rejected': 0, 'updates': 0,
                       'tilt_limited_updates': 0, 'thrust_limited_updates': 0}
        self.last_command: Optional[PositionCommand] = None
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        limits = self.settings.limits
        self.get_logger().info(
            f'position controller (example): {len(self.settings.waypoints)} waypoints, vehicle '
            f'{self.vehicle_name}, thrust [{limits.thrust_min:.2f}, {limits.thrust_max:.2f}] N '
            f'(weight {limits.mass * limits.gravity:.2f} N, motors '
            f'{self.vehicle.max_thrust:.2f} N), tilt <= '
            f'{math.degrees(self.settings.gains.max_tilt):.1f} deg, outer loop '
            f'{1.0 / self.settings.control_period:g} Hz; sends {ATTITUDE_SETPOINT_QUATERNION} '
            f'and {THRUST_SETPOINT}')

    # -- parameters -------------------------------------------------------------------
    def _declare_checked(self) -> None:
        """Check every override against the table, then declare the table's parameters."""
        checks: dict[str, Any] = {name: self._strict(name) for name in SPECS}
        checks['vehicle_file'] = resolving_file('vehicle_file', checks['vehicle_file'],
                                                default_vehicle_file)
        if not self.has_parameter('vehicle_file'):
            self.declare_parameter('vehicle_file', '')  # so that the default is resolved too
        declare_checked(self, POSITION_PARAMETERS, checks)

    @staticmethod
    def _strict(name: str) -> Any:
        """Return the start-up check of one parameter (the run-time one, raising)."""
        if name != 'waypoints':
            return as_given(SPECS[name])

        def check(value: Any) -> Any:
            reason = check_parameter(name, value)
            if reason:
                raise ValueError(reason)
            return value
        return check

    def _values(self, updates: Optional[dict] = None) -> dict[str, Any]:
        """Return every table parameter's value, ``updates`` applied over them."""
        values = {name: self.get_parameter(name).value for name in SPECS}
        values['waypoints'] = list(values['waypoints'])
        values.update(updates or {})
        return values

    def _check_parameters(self, parameters: list) -> SetParametersResult:
        """Check run-time changes, alone and together; keep what they build for the apply."""
        updates = {}
        for parameter in parameters:
            if parameter.name not in SPECS:
                continue
            reason = check_parameter(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            updates[parameter.name] = parameter.value
        if not updates:
            return SetParametersResult(successful=True)
        try:
            self._pending = settings_from_values(self._values(updates), self.vehicle)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list) -> None:
        """Apply accepted changes: new gains keep the integral, new waypoints restart."""
        names = {parameter.name for parameter in parameters}
        settings, self._pending = self._pending, None
        if settings is None or not names & set(SPECS):
            return
        self.settings = settings
        if names & LAW_NAMES:
            self.law.gains, self.law.limits = settings.gains, settings.limits
        if 'waypoints' in names:
            self.sequencer = self._sequencer(settings)
            self.get_logger().info(f'new waypoints: {len(settings.waypoints)}, flying to the '
                                   'first')
        elif names & SEQUENCER_NAMES:
            sequencer = self.sequencer
            sequencer.arrival_radius = settings.arrival_radius
            sequencer.arrival_speed = settings.arrival_speed
            sequencer.dwell = settings.dwell
        self._publish_diagnostics()

    @staticmethod
    def _sequencer(settings: PositionSettings) -> WaypointSequencer:
        return WaypointSequencer(settings.waypoints, settings.arrival_radius,
                                 settings.arrival_speed, settings.dwell)

    # -- odom -> setpoints ------------------------------------------------------------
    @stops_quietly
    def _on_odom(self, message: Odometry) -> None:
        """Run the outer loop on a valid odom (once per control period of its stamps)."""
        self.counts['odom_received'] += 1
        try:
            position, orientation, body_velocity = odom_values(message)
        except ValueError as error:
            self.counts['odom_rejected'] += 1
            self.warnings.warn('odom', str(error))
            return
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        wall = time.monotonic()
        stale = self.last_odom_wall is not None and wall - self.last_odom_wall > ODOM_TIMEOUT
        self.last_odom_wall = wall
        if stale:
            self.get_logger().info('odom is back: flying again (integral reset)')
            self.law.reset()
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            if stamp_ns == self.last_stamp_ns:
                return  # the same state again (a lockstep plant re-publishes it)
            self.warnings.warn('time', f'odom stamp went back from '
                               f'{self.last_stamp_ns * 1e-9:.3f} s to {stamp_ns * 1e-9:.3f} s '
                               '(plant restarted?): dwell and integral restart')
            self.law.reset()
            self.sequencer.restart_dwell()
            self.last_update_ns, self.next_update_ns = None, stamp_ns
        self.last_stamp_ns = stamp_ns
        if stamp_ns < self.next_update_ns:
            return
        self.world_frame = message.header.frame_id or self.world_frame
        dt = 0.0 if self.last_update_ns is None else (stamp_ns - self.last_update_ns) * 1e-9
        self.last_update_ns = stamp_ns
        self.next_update_ns = stamp_ns + round(self.settings.control_period * 1e9)
        now = stamp_ns * 1e-9
        velocity = world_velocity(orientation, body_velocity)
        arrival = self.sequencer.update(now, position, velocity)
        target = self.sequencer.target
        command = self.law.update(position, velocity, target.position, target.yaw, dt,
                                  orientation)
        self.last_command = command
        self.counts['updates'] += 1
        self.counts['tilt_limited_updates'] += command.tilt_limited
        self.counts['thrust_limited_updates'] += command.thrust_limited
        stamp = message.header.stamp
        attitude = QuaternionStamped()
        attitude.header.stamp = stamp
        attitude.header.frame_id = self.world_frame
        q = attitude.quaternion
        q.x, q.y, q.z, q.w = command.orientation
        self.attitude_pub.publish(attitude)
        thrust = WrenchStamped()
        thrust.header.stamp = stamp
        thrust.header.frame_id = message.child_frame_id or 'base_link'
        thrust.wrench.force.z = float(command.thrust)
        self.thrust_pub.publish(thrust)
        if arrival is not None:
            self._report_arrival(arrival, stamp_ns)

    def _report_arrival(self, arrival: Arrival, stamp_ns: int) -> None:
        """Log an arrival, publish it on waypoint_reached and /diagnostics."""
        total = len(self.sequencer.waypoints)
        w = arrival.waypoint
        self.get_logger().info(
            f'waypoint {arrival.index + 1}/{total} ({w.x:g}, {w.y:g}, {w.z:g}, yaw {w.yaw:g}) '
            f'reached at t={arrival.time:.3f} s: error {arrival.error:.4f} m (at most '
            f'{arrival.max_error:.4f} m during the {self.sequencer.dwell:g} s dwell), leg '
            f'{arrival.leg_time:.2f} s')
        if self.sequencer.finished:
            self.get_logger().info(f'all {total} waypoints reached at t={arrival.time:.3f} s; '
                                   'holding the last')
        pose = PoseStamped()
        pose.header.stamp = time_from_nanoseconds(stamp_ns)
        pose.header.frame_id = self.world_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = w.position
        pose.pose.orientation.z = math.sin(0.5 * w.yaw)
        pose.pose.orientation.w = math.cos(0.5 * w.yaw)
        self.arrival_pub.publish(pose)
        self._publish_diagnostics()

    # -- diagnostics ------------------------------------------------------------------
    def _subscribers(self) -> dict[str, int]:
        """Return how many readers each setpoint topic has matched (the controller's)."""
        return {ATTITUDE_SETPOINT_QUATERNION: self.attitude_pub.get_subscription_count(),
                THRUST_SETPOINT: self.thrust_pub.get_subscription_count()}

    def _status(self, subscribers: dict[str, int]) -> tuple[bytes, str]:
        """Return the level and message of /diagnostics."""
        total = len(self.sequencer.waypoints)
        missing = [name for name, count in subscribers.items() if not count]
        if missing:
            return (DiagnosticStatus.WARN, f'nobody subscribes to {", ".join(missing)}: is the '
                    'controller running in this namespace?')
        if self.last_odom_wall is None:
            return DiagnosticStatus.WARN, f'no {topics.ODOM} yet (a free-flight plant sends it)'
        silent = time.monotonic() - self.last_odom_wall
        if silent > ODOM_TIMEOUT:
            return (DiagnosticStatus.WARN, f'no {topics.ODOM} for {silent:.1f} s: no setpoints '
                    'sent')
        if self.sequencer.finished:
            return DiagnosticStatus.OK, f'all {total} waypoints reached: holding the last'
        w = self.sequencer.target
        return (DiagnosticStatus.OK, f'flying to waypoint {self.sequencer.index + 1}/{total} '
                f'({w.x:g}, {w.y:g}, {w.z:g}, yaw {w.yaw:g})')

    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish status, progress and counters on /diagnostics (stamped like the odom)."""
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: position controller (example)'
        status.hardware_id = self.vehicle_name
        subscribers = self._subscribers()
        status.level, status.message = self._status(subscribers)
        sequencer = self.sequencer
        values = {'waypoints': str(len(sequencer.waypoints)),
                  'waypoints_reached': str(len(sequencer.arrivals)),
                  'finished': 'true' if sequencer.finished else 'false',
                  'target_index': str(min(sequencer.index, len(sequencer.waypoints) - 1))}
        if sequencer.arrivals:
            last = sequencer.arrivals[-1]
            values.update({'last_arrival_index': str(last.index),
                           'last_arrival_time_s': f'{last.time:.3f}',
                           'last_arrival_error_m': f'{last.error:.4f}',
                           'last_arrival_max_error_m': f'{last.max_error:.4f}'})
        if self.last_command is not None:
            values['thrust_n'] = f'{self.last_command.thrust:.3f}'
        values.update({name: str(count) for name, count in self.counts.items()})
        values.update({f'{name}_subscribers': str(count) for name, count in subscribers.items()})
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = (time_from_nanoseconds(self.last_stamp_ns)
                              if self.last_stamp_ns is not None
                              else self.get_clock().now().to_msg())
        array.status = [status]
        self.diagnostics_pub.publish(array)


def make_position_controller(**node_options: Any) -> PositionControllerNode:
    """Build the node; a bad vehicle file is a one-line error naming the parameter."""
    try:
        return PositionControllerNode(**node_options)
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {str(error)[:200]}') from None


def usage() -> str:
    """Return the --help text: what the example reads and sends, and its parameters."""
    lines = [f'  {spec.name} (default {spec.default!r}{", read-only" if spec.read_only else ""})'
             f': {spec.description}{f" [{spec.unit}]" if spec.unit else ""}'
             for spec in POSITION_PARAMETERS]
    return USAGE + '\n'.join(lines)


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_control example_position_controller``."""
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if '--help' in own or '-h' in own:
        print(usage())
        return 0
    return run_node(make_position_controller, args)


if __name__ == '__main__':
    raise SystemExit(main())
