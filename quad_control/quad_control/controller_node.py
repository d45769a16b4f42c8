"""ROS 2 node around :class:`quad_control.attitude_controller.AttitudeController`.

Answers every IMU message with a motor command stamped like that message, so it
runs as fast as the plant publishes, in real time and in lockstep alike. The law
(``controller`` = lyapunov or fuzzy) can be switched at run time with
``ros2 param set``; the switch cross-fades the torques over ``blend_time``.
"""

from __future__ import annotations

import math
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from quad_control.attitude_controller import AttitudeController, LAWS
from quad_control.fuzzy import FuzzySystemError
from quad_control.lyapunov import check_gains, DEFAULT_GAINS
from quad_control.reference import ReferenceGenerator, SampledTrajectory
from quad_control.state import state_from_imu
from quad_msgs_util import topics
from quad_msgs_util.conversions import (rotor_joint_state, stamp_nanoseconds,
                                        vector3_stamped, vector3_values, wrench_stamped)
from quad_msgs_util.node_runtime import run_node
from quad_plant.vehicle import default_vehicle_file, load_vehicle, VehicleFileError


def _descriptor(description: str, low: Optional[float] = None,
                high: Optional[float] = None, read_only: bool = False) -> ParameterDescriptor:
    """Parameter descriptor with an optional floating-point range."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    return descriptor


def trajectory_from_message(message: JointTrajectory) -> SampledTrajectory:
    """Validate a JointTrajectory of roll/pitch/yaw and turn it into a trajectory."""
    times = [point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
             for point in message.points]
    positions = [list(point.positions) for point in message.points]
    with_rates = all(len(point.velocities) for point in message.points) and message.points
    velocities = [list(point.velocities) for point in message.points] if with_rates else None
    return SampledTrajectory(times, positions, velocities, list(message.joint_names))


class ControllerNode(Node):
    """The attitude controller."""

    def __init__(self) -> None:
        super().__init__('controller')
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
            'setpoints and trajectory points with |roll| or |pitch| above this are clamped '
            '[rad]', 0.0, 1.5))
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
        inputs = topics.input_qos()
        self.create_subscription(Imu, topics.IMU, self._on_imu, inputs)
        self.create_subscription(Vector3Stamped, topics.ATTITUDE_SETPOINT, self._on_setpoint,
                                 inputs)
        self.create_subscription(JointTrajectory, topics.ATTITUDE_TRAJECTORY,
                                 self._on_trajectory, inputs)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.updates = 0
        self.rejected = {'imu': 0, 'setpoint': 0, 'trajectory': 0}
        self.clamped_setpoints = 0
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
        if 'tilt_compensation' in updates:
            self.controller.tilt_compensation = updates['tilt_compensation']
        if 'max_tilt' in updates:
            self.max_tilt = updates['max_tilt']
        if 'state_timeout' in updates:
            self.state_timeout = updates['state_timeout']
        return SetParametersResult(successful=True)

    # -- inputs -----------------------------------------------------------------------
    def _clamp_tilt(self, values: list[float]) -> list[float]:
        """Clamp roll and pitch to +-max_tilt; count it."""
        clamped = [max(-self.max_tilt, min(self.max_tilt, v)) for v in values[:2]]
        if clamped != values[:2]:
            self.clamped_setpoints += 1
            self.get_logger().warning(
                f'setpoint roll/pitch {values[:2]} beyond max_tilt {self.max_tilt:g} rad: '
                f'clamped to {clamped}', throttle_duration_sec=2.0)
        return clamped + values[2:]

    def _reject(self, kind: str, reason: str) -> None:
        """Count and log a rejected input."""
        self.rejected[kind] += 1
        self.last_error = f'rejected {kind}: {reason}'
        self.get_logger().warning(self.last_error, throttle_duration_sec=2.0)

    def _on_setpoint(self, message: Vector3Stamped) -> None:
        """Hold a new attitude setpoint (cancels a trajectory)."""
        values = list(vector3_values(message))
        if not all(math.isfinite(v) for v in values):
            self._reject('setpoint', f'{values}: roll, pitch, yaw must be finite (rad)')
            return
        self.pending_trajectory = None
        setpoint = self._clamp_tilt(values)
        self.references.set_setpoint(*setpoint)
        self.get_logger().info(f'setpoint accepted: roll {setpoint[0]:.6f} pitch '
                               f'{setpoint[1]:.6f} yaw {setpoint[2]:.6f} rad',
                               throttle_duration_sec=1.0)

    def _on_trajectory(self, message: JointTrajectory) -> None:
        """Follow a roll/pitch/yaw JointTrajectory from its stamp (zero stamp: now)."""
        try:
            trajectory = trajectory_from_message(message)
        except ValueError as error:
            self._reject('trajectory', str(error))
            return
        for axis in ('roll', 'pitch'):
            if axis in trajectory.axes:
                column = trajectory.axes.index(axis)
                for row in trajectory.positions:
                    if abs(row[column]) > self.max_tilt:
                        self._reject('trajectory', f'{axis} {row[column]:.3f} rad beyond '
                                     f'max_tilt {self.max_tilt:g} rad')
                        return
        self.pending_trajectory = (trajectory, stamp_nanoseconds(message.header.stamp))
        self.get_logger().info(f'trajectory accepted: {len(trajectory.times)} points over '
                               f'{trajectory.duration:g} s on {", ".join(trajectory.axes)}')

    def _on_imu(self, message: Imu) -> None:
        """One control update per IMU message."""
        o, w = message.orientation, message.angular_velocity
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        try:
            values = (o.x, o.y, o.z, o.w, w.x, w.y, w.z)
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f'non-finite orientation or rates {values}')
            state = state_from_imu(stamp_ns, (o.x, o.y, o.z, o.w), (w.x, w.y, w.z))
        except ValueError as error:
            self._reject('imu', str(error))
            return
        self.last_state_wall = time.monotonic()
        self.last_state_ns = stamp_ns
        if self.stale:
            self.stale = False
            self.get_logger().info('state is back: commanding again')
        if self.pending_trajectory is not None:
            trajectory, start_ns = self.pending_trajectory
            self.pending_trajectory = None
            self.references.set_trajectory(trajectory, (start_ns or stamp_ns) * 1e-9)
        if self.pending_law is not None:
            self.controller.switch(self.pending_law, state.time)
            self.pending_law = None
        reference = self.references.sample(state.time)
        output = self.controller.update(state, reference)
        self.updates += 1
        self.saturated_updates += output.saturated
        self.saturated = output.saturated
        stamp = message.header.stamp
        self.command_pub.publish(rotor_joint_state(stamp, output.rotor_speeds,
                                                   output.voltages))
        self.reference_pub.publish(vector3_stamped(stamp, self.frame_id, reference.angles))
        self.effort_pub.publish(wrench_stamped(stamp, self.frame_id, output.thrust,
                                               output.torque))
        self.lyapunov_pub.publish(vector3_stamped(stamp, self.frame_id, output.lyapunov))
        self.lyapunov_rate_pub.publish(vector3_stamped(stamp, self.frame_id,
                                                       output.lyapunov_rate))

    # -- health -----------------------------------------------------------------------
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
                  'stale_entries': str(self.stale_entries), 'last_error': self.last_error}
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected.items()})
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self.diagnostics_pub.publish(array)


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_control controller_node``."""
    return run_node(_make_node, args)


def _make_node() -> ControllerNode:
    """Build the node, turning a bad vehicle file into a one-line start-up error."""
    try:
        return ControllerNode()
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {error}') from None


if __name__ == '__main__':
    raise SystemExit(main())
