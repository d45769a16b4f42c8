"""
The system's ROS interface as plain data: topics, types, publishers, QoS, axis and rotor names.

This is the one place these are written. It imports nothing of ROS, so the pure cores
(analysis, references, supervision) and the tools read it as they are; the ROS layer
(:mod:`quad_msgs_util.ros.qos_profiles`) builds its rclpy QoS profiles from :class:`Qos`.
The README's
and docs/ARCHITECTURE.md's topic tables are checked against :data:`TOPICS` by
tests/repository/test_interface_tables.py, with the words :func:`publisher_words` and
:func:`qos_words`
give.

Names are relative so that a node's namespace moves all of them, except the ROS-wide
``/clock`` and ``/diagnostics``. Publishers are reliable so that both reliable and
best-effort subscribers receive them; user-facing inputs are subscribed best effort so that
both ``ros2 topic pub`` (reliable) and sensor-data publishers reach them.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from typing import Optional

#: Joint names of attitude trajectories, and the order of every per-axis triple.
AXIS_NAMES = ('roll', 'pitch', 'yaw')
#: ``frame_prefix`` value that takes the TF frame prefix from the node's namespace.
AUTO_PREFIX = 'auto'
_PREFIX_PATTERN = re.compile(r'[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*/?')


def frame_prefix(value: str, namespace: str) -> str:
    """
    Return the TF frame prefix a ``frame_prefix`` parameter value gives in ``namespace``.

    ``auto``: the namespace without its leading ``/``, plus ``/`` (``/v0`` -> ``v0/``, ``/`` ->
    ``''``); ``''``: no prefix; anything else is used with a ``/`` appended if it has none.
    Raises a one-line ValueError on a prefix tf2 would not take as part of a frame id. The
    one rule of the plant's TF frames (quad_plant.vehicle_frames re-exports it) and the
    controller's marker frames, here so that the controller needs no plant.
    """
    if value == AUTO_PREFIX:
        stripped = namespace.strip('/')
        return f'{stripped}/' if stripped else ''
    if value == '':
        return ''
    if not _PREFIX_PATTERN.fullmatch(value):
        shown = value if len(value) <= 40 else value[:37] + '...'
        raise ValueError(f'parameter frame_prefix = {shown!r}: must be auto, empty, or names of '
                         'letters, digits and _ joined by / (no leading /)')
    return value if value.endswith('/') else value + '/'


#: Joint names of motor commands and rotor speeds, in the mixer's rotor order.
ROTOR_NAMES = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')


@dataclass(frozen=True)
class Qos:
    """A QoS profile as plain words (the lower-case names of rclpy's policy enums)."""

    reliability: str = 'reliable'  # reliable | best_effort
    durability: str = 'volatile'  # volatile | transient_local
    history: str = 'keep_last'  # keep_last | keep_all
    depth: int = 10


#: What every publisher of the system offers.
STATE = Qos()
#: What user-facing subscriptions request: any publisher's reliability matches.
INPUT = Qos(reliability='best_effort')


@dataclass(frozen=True)
class TopicSpec:
    """
    One topic: what it carries, who publishes it with what QoS, who subscribes how.

    ``qos`` is the publisher's, ``None`` when only users publish it; ``subscriber_qos`` is
    what our own subscriber requests (``None``: no node of ours subscribes, or rclpy does it,
    as for ``/clock``). ``lazy`` topics are built and published only while someone
    subscribes. ``only_when`` names the one condition under which the topic exists at all.
    """

    name: str
    msgtype: str
    publisher: str
    description: str
    qos: Optional[Qos] = STATE
    subscriber_qos: Optional[Qos] = None
    lazy: bool = False
    only_when: str = ''  # '' (always), 'free flight', 'lockstep'


IMU = 'imu'
ATTITUDE = 'attitude'
ROTOR_SPEEDS = 'rotor_speeds'
ODOM = 'odom'
CLOCK = '/clock'
MOTOR_COMMAND = 'motor_command'
ATTITUDE_SETPOINT = 'attitude_setpoint'
ATTITUDE_SETPOINT_QUATERNION = 'attitude_setpoint_quaternion'
THRUST_SETPOINT = 'thrust_setpoint'
RATE_SETPOINT = 'rate_setpoint'
ATTITUDE_TRAJECTORY = 'attitude_trajectory'
ATTITUDE_REFERENCE = 'attitude_reference'
CONTROL_EFFORT = 'control_effort'
LYAPUNOV = 'lyapunov'
LYAPUNOV_RATE = 'lyapunov_rate'
ATTITUDE_REFERENCE_MARKER = 'attitude_reference_marker'
DIAGNOSTICS = '/diagnostics'

TOPICS = (
    TopicSpec(IMU, 'sensor_msgs/msg/Imu', 'plant',
              'orientation body->world, body rates [rad/s], specific force [m/s^2]',
              subscriber_qos=INPUT),
    TopicSpec(ATTITUDE, 'geometry_msgs/msg/Vector3Stamped', 'plant',
              'x roll, y pitch, z yaw [rad], ZYX Euler', lazy=True),
    TopicSpec(ROTOR_SPEEDS, 'sensor_msgs/msg/JointState', 'plant',
              'velocity: propeller speed [rad/s]; effort: applied voltage [V]', lazy=True),
    TopicSpec(ODOM, 'nav_msgs/msg/Odometry', 'plant',
              'free flight only: ENU pose and body twist', lazy=True, only_when='free flight'),
    TopicSpec('battery', 'sensor_msgs/msg/BatteryState', 'plant',
              'realism battery: pack voltage [V], current (< 0 discharging), charge, 10 Hz',
              only_when='battery enabled'),
    TopicSpec(CLOCK, 'rosgraph_msgs/msg/Clock', 'plant', 'simulated time (lockstep)',
              only_when='lockstep'),
    TopicSpec(MOTOR_COMMAND, 'sensor_msgs/msg/JointState', 'controller',
              'effort: motor voltage [V]; velocity: rotor speed aimed at [rad/s]',
              subscriber_qos=STATE),
    TopicSpec(ATTITUDE_SETPOINT, 'geometry_msgs/msg/Vector3Stamped', 'user',
              'x roll, y pitch, z yaw [rad]', qos=None, subscriber_qos=INPUT),
    TopicSpec(ATTITUDE_SETPOINT_QUATERNION, 'geometry_msgs/msg/QuaternionStamped', 'user',
              'attitude ENU world -> FLU body (x, y, z, w)', qos=None, subscriber_qos=INPUT),
    TopicSpec(THRUST_SETPOINT, 'geometry_msgs/msg/WrenchStamped', 'user',
              'free flight: force.z collective thrust [N], the rest 0', qos=None,
              subscriber_qos=INPUT),
    TopicSpec(RATE_SETPOINT, 'geometry_msgs/msg/Vector3Stamped', 'user',
              'body rates p, q, r [rad/s], FLU (pid, geometric)', qos=None,
              subscriber_qos=INPUT),
    TopicSpec(ATTITUDE_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory', 'user',
              'joints roll/pitch/yaw; positions [rad], velocities [rad/s]', qos=None,
              subscriber_qos=INPUT),
    TopicSpec(ATTITUDE_REFERENCE, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'reference tracked at that stamp [rad]', lazy=True),
    TopicSpec(CONTROL_EFFORT, 'geometry_msgs/msg/WrenchStamped', 'controller',
              'force.z thrust [N]; torque: body torques [N m]', lazy=True),
    TopicSpec(LYAPUNOV, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'Lyapunov function per axis', lazy=True),
    TopicSpec(LYAPUNOV_RATE, 'geometry_msgs/msg/Vector3Stamped', 'controller',
              'dV/dt per axis, finite difference between updates', lazy=True),
    TopicSpec(ATTITUDE_REFERENCE_MARKER, 'visualization_msgs/msg/MarkerArray', 'controller',
              'the reference attitude as a ghost axes triad at the vehicle, 10 Hz', lazy=True),
    TopicSpec(DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', 'plant, controller',
              'status, counters, faults'),
)
BY_NAME = {spec.name: spec for spec in TOPICS}
#: Topic name -> message type, every topic.
MESSAGE_TYPES = {spec.name: spec.msgtype for spec in TOPICS}
#: The topics of an attitude-mode run (a scenario bag holds them all): all but free flight's.
ATTITUDE_MODE_TOPICS = tuple(spec.name for spec in TOPICS if spec.only_when != 'free flight')


def short_type(msgtype: str) -> str:
    """Return ``pkg/Name`` of ``pkg/msg/Name`` (how the docs write a type)."""
    package, _, name = msgtype.split('/')
    return f'{package}/{name}'


def publisher_words(spec: TopicSpec) -> str:
    """Return who publishes the topic as the docs' tables say it: ``plant (lockstep)``."""
    return f'{spec.publisher} ({spec.only_when})' if spec.only_when else spec.publisher


def profile_words(qos: Qos) -> str:
    """Return a QoS profile in words: ``reliable, volatile, depth 10``."""
    reliability = qos.reliability.replace('_', ' ')
    history = f'depth {qos.depth}' if qos.history == 'keep_last' else 'keep all'
    return f'{reliability}, {qos.durability.replace("_", " ")}, {history}'


def qos_words(spec: TopicSpec) -> str:
    """
    Return the topic's QoS as the docs' tables start their QoS cell.

    The publisher's profile; then, when our subscriber asks for another reliability (or no
    node of ours publishes it), ``subscribed best effort``.
    """
    subscriber = spec.subscriber_qos
    if spec.qos is None:
        return 'subscribed ' + profile_words(subscriber) if subscriber else ''
    words = profile_words(spec.qos)
    if subscriber is not None and subscriber.reliability != spec.qos.reliability:
        words += f'; subscribed {subscriber.reliability.replace("_", " ")}'
    return words
