"""What a replay reads from a bag: the imu steps, the inputs where recorded, the commands."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from quad_msgs_util.analysis.bag_series import BagReadError
from quad_msgs_util.analysis.replay_stream import (command_from_bytes, command_from_values,
                                                   read_recorded_commands, read_replay_stream)
from quad_msgs_util.bag.bag_writer import BagWriter, jazzy_typestore, offered_qos
from quad_msgs_util.ros.cdr_codec import ImuEncoder, JointStateEncoder

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
PERIOD_NS = 2_000_000
TYPES = {'imu': 'sensor_msgs/msg/Imu', 'motor_command': 'sensor_msgs/msg/JointState',
         'attitude_setpoint': 'geometry_msgs/msg/Vector3Stamped',
         'attitude_trajectory': 'trajectory_msgs/msg/JointTrajectory',
         'attitude_reference': 'geometry_msgs/msg/Vector3Stamped'}
INPUTS_AND_STATES = ('imu', 'motor_command', 'attitude_setpoint', 'attitude_trajectory')
TS = jazzy_typestore()


def setpoint_bytes(roll: float, stamp_ns: int = 0) -> bytes:
    """Return a serialized Vector3Stamped (zero stamp: a setpoint as the setpoint CLI sends)."""
    T = TS.types
    message = T['geometry_msgs/msg/Vector3Stamped'](
        T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](stamp_ns // 10 ** 9,
                                                                  stamp_ns % 10 ** 9), ''),
        T['geometry_msgs/msg/Vector3'](roll, 0.0, 0.0))
    return bytes(TS.serialize_cdr(message, 'geometry_msgs/msg/Vector3Stamped'))


def write_bag(path: Path, steps: int = 5, namespace: str = '',
              topics: tuple = INPUTS_AND_STATES,
              names: tuple = ROTORS, setpoints: dict | None = None) -> Path:
    """
    Write a lockstep-like bag: imu k and its command at k * 2 ms.

    ``setpoints``: {step: roll} written just before that step's imu, at the same time.
    """
    setpoints = {0: 0.2} if setpoints is None else setpoints
    writer = BagWriter(path)
    for key in topics:
        writer.add_topic(f'{namespace}/{key}', TYPES[key], [offered_qos()])
    imu = ImuEncoder('base_link')
    command = JointStateEncoder(names)
    for k in range(steps):
        t = k * PERIOD_NS
        if k in setpoints and 'attitude_setpoint' in topics:
            writer.write(f'{namespace}/attitude_setpoint', t, setpoint_bytes(setpoints[k]))
        if 'imu' in topics:
            writer.write(f'{namespace}/imu', t, imu.encode(t, (0.0, 0.0, 0.0, 1.0),
                                                           (0.01 * k, 0.0, 0.0), (0, 0, 9.81)))
        if 'motor_command' in topics:
            writer.write(f'{namespace}/motor_command', t,
                         command.encode(t, [100.0 * (j + 1) + k for j in range(4)],
                                        [1.0 * (j + 1) for j in range(4)]))
        if 'attitude_reference' in topics:
            writer.write(f'{namespace}/attitude_reference', t, setpoint_bytes(0.01 * k, t))
    writer.close()
    return path


def test_inputs_go_before_the_imu_they_preceded_in_the_recording(tmp_path: Path) -> None:
    stream = read_replay_stream(write_bag(tmp_path / 'bag', setpoints={0: 0.2, 3: -0.1}))
    assert [step.imu.stamp_ns for step in stream.steps] == [k * PERIOD_NS for k in range(5)]
    assert [len(step.inputs) for step in stream.steps] == [1, 0, 0, 1, 0]
    assert stream.steps[3].inputs[0].data == setpoint_bytes(-0.1)  # the recorded bytes
    assert stream.inputs == 2 and stream.trailing == []
    assert stream.input_types == {key: TYPES[key] for key in ('attitude_setpoint',
                                                              'attitude_trajectory')}
    assert [c.stamp_ns for c in stream.recorded] == [k * PERIOD_NS for k in range(5)]
    assert stream.recorded[2].velocity == (102.0, 202.0, 302.0, 402.0)
    assert stream.recorded[2].effort == (1.0, 2.0, 3.0, 4.0)
    assert stream.references == {}  # none recorded


def test_the_recorded_reference_is_read_by_stamp(tmp_path: Path) -> None:
    path = write_bag(tmp_path / 'bag', topics=(*INPUTS_AND_STATES, 'attitude_reference'))
    stream = read_replay_stream(path, max_steps=3)
    assert stream.references == {k * PERIOD_NS: (0.01 * k, 0.0, 0.0) for k in range(3)}


def test_commands_are_read_in_rotor_order_by_name(tmp_path: Path) -> None:
    names = ('rotor_3', 'rotor_1', 'rotor_4', 'rotor_2')
    stream = read_replay_stream(write_bag(tmp_path / 'bag', names=names))
    # velocity 100 * (j + 1) + k was written for names[j]
    assert stream.recorded[0].velocity == (200.0, 400.0, 100.0, 300.0)
    data = JointStateEncoder(('a', 'b', 'c', 'd')).encode(5, [1, 2, 3, 4], [5, 6, 7, 8])
    other = command_from_bytes(data, TS, ROTORS)  # none of our rotors: NaN, not a wrong one
    assert other.stamp_ns == 5
    assert len(other.velocity) == 4 and all(math.isnan(v) for v in other.velocity)
    unnamed = command_from_values(7, [], [1.0, 2.0, 3.0, 4.0, 5.0], [6.0])
    assert unnamed.velocity == (1.0, 2.0, 3.0, 4.0) and unnamed.effort == (6.0,)


def test_the_namespace_and_a_step_limit(tmp_path: Path) -> None:
    path = write_bag(tmp_path / 'bag', steps=6, namespace='/quad1')
    stream = read_replay_stream(path, max_steps=2)
    assert stream.namespace == '/quad1/' and len(stream.steps) == 2
    assert [c.stamp_ns for c in stream.recorded] == [0, PERIOD_NS]
    assert read_replay_stream(path, namespace='quad1').namespace == '/quad1/'
    with pytest.raises(BagReadError, match='no sensor_msgs/msg/Imu topic /quad2/imu'):
        read_replay_stream(path, namespace='/quad2')


def test_a_bag_of_answers_alone_is_read_for_an_offline_comparison(tmp_path: Path) -> None:
    path = write_bag(tmp_path / 'bag', topics=('motor_command',))
    assert len(read_recorded_commands(path)) == 5
    with pytest.raises(BagReadError, match='no sensor_msgs/msg/Imu topic /imu'):
        read_replay_stream(path)


def test_a_bag_without_commands_is_refused(tmp_path: Path) -> None:
    path = write_bag(tmp_path / 'bag', topics=('imu', 'attitude_setpoint'))
    with pytest.raises(BagReadError, match='no sensor_msgs/msg/JointState topic '
                                           '/motor_command'):
        read_replay_stream(path)


def test_an_input_topic_of_another_type_is_skipped_with_a_warning(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/imu', TYPES['imu'], [offered_qos()])
    writer.add_topic('/motor_command', TYPES['motor_command'], [offered_qos()])
    writer.add_topic('/attitude_setpoint', 'geometry_msgs/msg/PointStamped', [offered_qos()])
    writer.write('/imu', 0, ImuEncoder('b').encode(0, (0, 0, 0, 1), (0, 0, 0), (0, 0, 0)))
    writer.write('/motor_command', 0, JointStateEncoder(ROTORS).encode(0, [1.0] * 4, [1.0] * 4))
    writer.close()
    stream = read_replay_stream(tmp_path / 'bag')
    assert stream.input_types == {} and stream.inputs == 0
    assert stream.warnings == ['/attitude_setpoint is not a geometry_msgs/msg/Vector3Stamped: '
                               'not replayed']


def test_missing_and_unreadable_bags_are_one_line_without_their_contents(
        tmp_path: Path) -> None:
    with pytest.raises(BagReadError, match='does not exist'):
        read_replay_stream(tmp_path / 'nothing')
    broken = tmp_path / 'broken'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text('rosbag2_bagfile_information: [SECRET-TOKEN\n')
    with pytest.raises(BagReadError) as error:
        read_replay_stream(broken)
    assert 'SECRET-TOKEN' not in str(error.value) and '\n' not in str(error.value)
    truncated = write_bag(tmp_path / 'truncated', steps=50)
    mcap = next(truncated.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:200])
    with pytest.raises(BagReadError):
        read_replay_stream(truncated)
