"""
Write an in-process closed-loop run to a rosbag2 bag with the nodes' topics and messages.

An in-process run then goes through exactly the analysis a DDS run goes through,
and the two bags can be compared message by message.
"""

from __future__ import annotations

from quad_control.closed_loop import ClosedLoopLog
from quad_msgs_util import topics
from quad_msgs_util.bag_writer import BagWriter, offered_qos
from quad_msgs_util.cdr_codec import ImuEncoder, JointStateEncoder
from quad_msgs_util.conversions import time_from_nanoseconds, vector3_stamped, wrench_stamped
from rclpy.serialization import serialize_message

_TYPES = {
    topics.IMU: 'sensor_msgs/msg/Imu',
    topics.ATTITUDE: 'geometry_msgs/msg/Vector3Stamped',
    topics.ROTOR_SPEEDS: 'sensor_msgs/msg/JointState',
    topics.MOTOR_COMMAND: 'sensor_msgs/msg/JointState',
    topics.ATTITUDE_REFERENCE: 'geometry_msgs/msg/Vector3Stamped',
    topics.CONTROL_EFFORT: 'geometry_msgs/msg/WrenchStamped',
    topics.LYAPUNOV: 'geometry_msgs/msg/Vector3Stamped',
    topics.LYAPUNOV_RATE: 'geometry_msgs/msg/Vector3Stamped',
}


def write_log_bag(log: ClosedLoopLog, path: str, frame_id: str = 'base_link') -> dict[str, int]:
    """Write ``log`` to a new MCAP bag at ``path`` (stamps = simulated time); return counts."""
    writer = BagWriter(path)
    # imu and the two JointStates are the bytes the nodes send (the same encoders).
    imu = ImuEncoder(frame_id)
    rotors = JointStateEncoder(topics.ROTOR_NAMES)
    try:
        for topic, msgtype in _TYPES.items():
            writer.add_topic('/' + topic, msgtype, [offered_qos('reliable', 'volatile')])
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
    finally:
        counts = writer.close()
    return counts
