"""
Write an in-process closed-loop run to a rosbag2 bag with the nodes' topics and messages.

An in-process run then goes through exactly the analysis a DDS run goes through,
and the two bags can be compared message by message.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from quad_control.simulation.closed_loop import ClosedLoopLog
from quad_msgs_util import interface as topics
from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
from quad_msgs_util.ros.cdr_codec import ImuEncoder, JointStateEncoder
from quad_msgs_util.ros.conversions import time_from_nanoseconds, vector3_stamped, wrench_stamped
from quad_plant.plant_node import battery_state_message, BATTERY_TOPIC
from rclpy.serialization import serialize_message

#: The topics a closed-loop log holds (types and QoS: the interface table).
WRITTEN = (topics.IMU, topics.ATTITUDE, topics.ROTOR_SPEEDS, topics.MOTOR_COMMAND,
           topics.ATTITUDE_REFERENCE, topics.CONTROL_EFFORT, topics.LYAPUNOV,
           topics.LYAPUNOV_RATE)


def fault_diagnostics(stamp: object, values: dict[str, str],
                      active: list[str]) -> DiagnosticArray:
    """
    Return the plant's /diagnostics at a fault's start or end, its realism keys only.

    In-process there is no supervision to report; level and message follow the node's rule
    (WARN while a fault is active, ``motor fault: ...``), so the analysis finds the events.
    """
    status = DiagnosticStatus(name='/plant: plant', level=bytes([1 if active else 0]),
                              message='running' + (f'; motor fault: {"; ".join(active)}'
                                                   if active else ''))
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array


def write_log_bag(log: ClosedLoopLog, path: str, frame_id: str = 'base_link') -> dict[str, int]:
    """Write ``log`` to a new MCAP bag at ``path`` (stamps = simulated time); return counts."""
    writer = BagWriter(path)
    # imu and the two JointStates are the bytes the nodes send (the same encoders).
    imu = ImuEncoder(frame_id, log.imu_variances)  # the realism IMU's (zeros when off)
    rotors = JointStateEncoder(topics.ROTOR_NAMES)
    try:
        for topic in WRITTEN:
            spec = topics.BY_NAME[topic]
            writer.add_topic('/' + topic, spec.msgtype,
                             [offered_qos(spec.qos.reliability, spec.qos.durability)])
        for plant, reference, output in zip(log.plant, log.references, log.outputs):
            stamp_ns = plant.time_ns
            stamp = time_from_nanoseconds(stamp_ns)
            messages: list[tuple[str, bytes | object]] = [
                (topics.IMU, imu.encode(stamp_ns, plant.orientation, plant.angular_velocity,
                                        plant.specific_force)),
                (topics.ATTITUDE, vector3_stamped(stamp, frame_id,
                                                  (plant.roll, plant.pitch, plant.yaw))),
                (topics.ROTOR_SPEEDS, rotors.encode(stamp_ns, plant.rotor_speeds,
                                                    plant.voltages)),
                (topics.MOTOR_COMMAND, rotors.encode(stamp_ns, output.rotor_speeds,
                                                     output.voltages)),
                (topics.ATTITUDE_REFERENCE, vector3_stamped(stamp, frame_id, reference.angles)),
                (topics.CONTROL_EFFORT, wrench_stamped(stamp, frame_id, output.thrust,
                                                       output.torque)),
                (topics.LYAPUNOV, vector3_stamped(stamp, frame_id, output.lyapunov)),
                (topics.LYAPUNOV_RATE, vector3_stamped(stamp, frame_id, output.lyapunov_rate)),
            ]
            for topic, message in messages:
                data = message if isinstance(message, bytes) else serialize_message(message)
                writer.write('/' + topic, stamp_ns, data)
        if log.fault_reports:  # fault starts and ends: the realism part of /diagnostics
            spec = topics.BY_NAME[topics.DIAGNOSTICS]
            writer.add_topic(topics.DIAGNOSTICS, spec.msgtype,
                             [offered_qos(spec.qos.reliability, spec.qos.durability)])
            for stamp_ns, values, active in log.fault_reports:
                writer.write(topics.DIAGNOSTICS, stamp_ns, serialize_message(
                    fault_diagnostics(time_from_nanoseconds(stamp_ns), values, active)))
        if log.battery:  # the realism battery, as the plant node publishes it
            spec = topics.BY_NAME[BATTERY_TOPIC]
            writer.add_topic('/' + BATTERY_TOPIC, spec.msgtype,
                             [offered_qos(spec.qos.reliability, spec.qos.durability)])
            for stamp_ns, fields in log.battery:
                writer.write('/' + BATTERY_TOPIC, stamp_ns, serialize_message(
                    battery_state_message(fields, time_from_nanoseconds(stamp_ns), frame_id)))
    finally:
        counts = writer.close()
    return counts
