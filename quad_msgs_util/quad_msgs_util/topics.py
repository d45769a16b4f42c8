"""
Topic names, message types and QoS of the system: the one table nodes and tools share.

Names are relative so that a node's namespace moves all of them, except the ROS-wide
``/clock`` and ``/diagnostics``. Publishers are reliable so that both reliable and
best-effort subscribers receive them; user-facing inputs are subscribed best-effort
so that both ``ros2 topic pub`` (reliable) and sensor-data publishers reach them.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

IMU = 'imu'
ATTITUDE = 'attitude'
ROTOR_SPEEDS = 'rotor_speeds'
ODOM = 'odom'
CLOCK = '/clock'
MOTOR_COMMAND = 'motor_command'
ATTITUDE_SETPOINT = 'attitude_setpoint'
ATTITUDE_TRAJECTORY = 'attitude_trajectory'
ATTITUDE_REFERENCE = 'attitude_reference'
CONTROL_EFFORT = 'control_effort'
LYAPUNOV = 'lyapunov'
LYAPUNOV_RATE = 'lyapunov_rate'
DIAGNOSTICS = '/diagnostics'

ROTOR_NAMES = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
AXIS_NAMES = ('roll', 'pitch', 'yaw')


@dataclass(frozen=True)
class TopicSpec:
    """One row of the topic table."""

    name: str
    msgtype: str
    publisher: str
    description: str


TOPICS = (
    TopicSpec(IMU, 'sensor_msgs/msg/Imu', 'plant',
              'orientation body->world, body rates [rad/s], specific force [m/s^2]'),
    TopicSpec(ATTITUDE, 'geometry_msgs/msg/Vector3Stamped', 'plant',
              'x roll, y pitch, z yaw [rad], ZYX Euler'),
    TopicSpec(ROTOR_SPEEDS, 'sensor_msgs/msg/JointState', 'plant',
              'velocity: propeller speed [rad/s]; effort: applied voltage [V]'),
    TopicSpec(ODOM, 'nav_msgs/msg/Odometry', 'plant',
              'free flight only: ENU pose and body twist'),
    TopicSpec(CLOCK, 'rosgraph_msgs/msg/Clock', 'plant', 'simulated time (lockstep)'),
    TopicSpec(MOTOR_COMMAND, 'sensor_msgs/msg/JointState', 'controller',
              'effort: motor voltage [V]; velocity: rotor speed aimed at [rad/s]'),
    TopicSpec(ATTITUDE_SETPOINT, 'geometry_msgs/msg/Vector3Stamped', 'user',
              'x roll, y pitch, z yaw [rad]'),
    TopicSpec(ATTITUDE_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory', 'user',
              'joints roll/pitch/yaw; positions [rad], velocities [rad/s]'),
    TopicSpec(ATTITUDE_REFERENCE, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'reference tracked at that stamp [rad]'),
    TopicSpec(CONTROL_EFFORT, 'geometry_msgs/msg/WrenchStamped', 'controller',
              'force.z thrust [N]; torque: body torques [N m]'),
    TopicSpec(LYAPUNOV, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'Lyapunov function per axis'),
    TopicSpec(LYAPUNOV_RATE, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'dV/dt per axis, finite difference between updates'),
    TopicSpec(DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', 'plant, controller',
              'status, counters, faults'),
)


def state_qos() -> QoSProfile:
    """Return the QoS of everything the system publishes: reliable, volatile, keep last 10."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def input_qos() -> QoSProfile:
    """Return the QoS of user-facing subscriptions: best effort, so any publisher's QoS matches."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def command_qos() -> QoSProfile:
    """Return the motor command subscription's QoS: reliable, a lost command stalls lockstep."""
    return state_qos()
