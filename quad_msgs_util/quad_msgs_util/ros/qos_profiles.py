"""
The ROS side of the interface table: rclpy QoS profiles built from quad_msgs_util.interface.

Topic names, types, publishers, QoS words and the axis and rotor names are written once, in
the pure :mod:`quad_msgs_util.interface` (re-exported here so that a node needs one import);
this module only turns its :class:`~quad_msgs_util.interface.Qos` rows into rclpy profiles.
"""

from __future__ import annotations

from quad_msgs_util.interface import (  # noqa: F401 - re-exported for the nodes and tools
    ATTITUDE, ATTITUDE_REFERENCE, ATTITUDE_SETPOINT, ATTITUDE_TRAJECTORY, AXIS_NAMES, BY_NAME,
    CLOCK, CONTROL_EFFORT, DIAGNOSTICS, IMU, INPUT, LYAPUNOV, LYAPUNOV_RATE, MOTOR_COMMAND, ODOM,
    Qos, ROTOR_NAMES, ROTOR_SPEEDS, STATE, TOPICS, TopicSpec)
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)


def qos_profile(qos: Qos) -> QoSProfile:
    """Return the rclpy profile of a row's plain-data QoS."""
    return QoSProfile(history=HistoryPolicy[qos.history.upper()], depth=qos.depth,
                      reliability=ReliabilityPolicy[qos.reliability.upper()],
                      durability=DurabilityPolicy[qos.durability.upper()])


def state_qos() -> QoSProfile:
    """Return the QoS of everything the system publishes: reliable, volatile, keep last 10."""
    return qos_profile(STATE)


def input_qos() -> QoSProfile:
    """Return the QoS of user-facing subscriptions: best effort, so any publisher's QoS matches."""
    return qos_profile(INPUT)


def command_qos() -> QoSProfile:
    """Return the motor command subscription's QoS: reliable, a lost command stalls lockstep."""
    return qos_profile(BY_NAME[MOTOR_COMMAND].subscriber_qos)
