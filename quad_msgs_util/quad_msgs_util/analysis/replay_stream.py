"""
Read what a replay feeds a controller from a rosbag2 bag: its inputs in recorded order, raw.

The ``replay`` tool plays the plant for a live controller: it re-publishes a bag's ``imu``
messages one at a time and waits for each answer, with the setpoints and trajectories put
back where the recording had them. This module reads that stream with rosbags (the reader
of :mod:`quad_msgs_util.analysis.bag_series`, no rclpy) and keeps every message as the CDR
bytes recorded, so the controller gets exactly the bytes it got then.

* Order: the bag's, i.e. receive time, then file order for equal times (rosbags merges by
  timestamp, keeping file order within a tie, as ``ros2 bag play`` does). The recorder writes
  in arrival order, so a setpoint that reached the recorder before an imu goes before it. In
  a lockstep bag (receive times in simulated time) the reference a runner sent before the
  plant started is at time 0, before the first imu.
* Steps: each imu with the inputs received since the previous one (``Step.inputs``);
  inputs after the last imu are kept in ``ReplayStream.trailing`` (nothing answers them).
* The recorded ``motor_command`` messages, decoded (rosbags), are what the answers are
  compared with (:mod:`quad_msgs_util.analysis.replay_comparison`).
* The recorded ``attitude_reference`` (when the bag has it) lets a replay tell an input
  replayed late from a changed law (:func:`.replay_comparison.compare_references`).
* Input topics: those of :data:`INPUT_TYPES` present in the bag with the expected type (a
  topic of another type is skipped, with a warning).

A missing bag, a bag without imu or motor_command, or an unreadable one raises
:class:`quad_msgs_util.analysis.bag_series.BagReadError` with one line that never quotes the
file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import sqlite3
import struct
from typing import Any, Optional, Sequence

from quad_msgs_util.analysis.bag_series import _check_paths, BagReadError, match_topics
from quad_msgs_util.analysis.replay_comparison import Command
from quad_msgs_util.cdr_bytes import CdrError, read_stamped_header
from quad_msgs_util.interface import (ATTITUDE_REFERENCE, ATTITUDE_SETPOINT,
                                      ATTITUDE_SETPOINT_QUATERNION,
                                      ATTITUDE_TRAJECTORY, IMU, MESSAGE_TYPES, MOTOR_COMMAND,
                                      RATE_SETPOINT, ROTOR_NAMES, THRUST_SETPOINT)
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore, Stores

NANOSECONDS = 1_000_000_000
#: The controller's inputs a replay re-publishes besides imu: topic -> message type (the
#: interface table's).
INPUT_TYPES = {key: MESSAGE_TYPES[key] for key in (
    ATTITUDE_SETPOINT, ATTITUDE_TRAJECTORY, ATTITUDE_SETPOINT_QUATERNION, THRUST_SETPOINT,
    RATE_SETPOINT)}
IMU_TYPE = MESSAGE_TYPES[IMU]
COMMAND_TYPE = MESSAGE_TYPES[MOTOR_COMMAND]
REFERENCE_TYPE = MESSAGE_TYPES[ATTITUDE_REFERENCE]


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded message: topic key (``imu``, ``attitude_setpoint``...), times, bytes."""

    key: str
    msgtype: str
    log_time_ns: int
    stamp_ns: int  # header stamp (0 when the message has none or it is zero)
    data: bytes


@dataclass
class Step:
    """One imu to publish, after the inputs the recording received before it."""

    imu: RecordedMessage
    inputs: list[RecordedMessage] = field(default_factory=list)


@dataclass
class ReplayStream:
    """What to feed the controller, and the recorded commands to compare its answers with."""

    label: str
    namespace: str  # the bag's namespace of the topics read ('/' or '/quad1/')
    steps: list[Step]
    trailing: list[RecordedMessage]
    recorded: list[Command]
    input_types: dict[str, str]  # the input topics found (key -> message type)
    warnings: list[str] = field(default_factory=list)
    #: the recorded attitude_reference (roll, pitch, yaw) by stamp, when the bag has it
    references: dict[int, tuple[float, float, float]] = field(default_factory=dict)

    @property
    def inputs(self) -> int:
        """Return how many input messages (not imu) the steps carry."""
        return sum(len(step.inputs) for step in self.steps)


def _stamp(data: bytes) -> int:
    """Return the header stamp [ns] of serialized stamped message ``data``."""
    _, sec, nanosec, _ = read_stamped_header(data)
    return sec * NANOSECONDS + nanosec


def command_from_values(stamp_ns: int, names: Sequence[str], velocity: Sequence[float],
                        effort: Sequence[float],
                        rotors: Sequence[str] = ROTOR_NAMES) -> Command:
    """
    Return a JointState's values as a :class:`Command` in ``rotors`` order.

    Joints are taken by name (NaN for a rotor the message does not name); a message without
    names, or with a name per value missing, gives its values in order.
    """
    names = list(names)
    return Command(int(stamp_ns), _by_name(names, list(velocity), rotors),
                   _by_name(names, list(effort), rotors))


def command_from_bytes(data: bytes, typestore: Any,
                       rotors: Sequence[str] = ROTOR_NAMES) -> Command:
    """Decode a serialized JointState motor command with rosbags' deserializer."""
    message = typestore.deserialize_cdr(data, COMMAND_TYPE)
    stamp = message.header.stamp.sec * NANOSECONDS + message.header.stamp.nanosec
    return command_from_values(stamp, list(message.name), [float(v) for v in message.velocity],
                               [float(v) for v in message.effort], rotors)


def reference_from_bytes(data: bytes,
                         typestore: Any) -> tuple[int, tuple[float, float, float]]:
    """Decode a serialized attitude_reference: (stamp [ns], (roll, pitch, yaw))."""
    message = typestore.deserialize_cdr(data, REFERENCE_TYPE)
    stamp = message.header.stamp.sec * NANOSECONDS + message.header.stamp.nanosec
    v = message.vector
    return stamp, (float(v.x), float(v.y), float(v.z))


def _by_name(names: list[str], values: list[float], rotors: Sequence[str]) -> tuple[float, ...]:
    """Return ``values`` in ``rotors`` order (NaN for a rotor not given)."""
    if not names or len(names) != len(values):
        return tuple(float(v) for v in values[:len(rotors)])
    where = {name: k for k, name in enumerate(names)}
    return tuple(float(values[where[r]]) if r in where else float('nan') for r in rotors)


def read_recorded_commands(paths: Path | str | Sequence[Path | str],
                           namespace: Optional[str] = None) -> list[Command]:
    """Read the motor commands of a recording (a bag of ``ros2 bag play``'s answers, say)."""
    return read_replay_stream(paths, namespace, commands_only=True).recorded


def read_replay_stream(paths: Path | str | Sequence[Path | str],
                       namespace: Optional[str] = None,
                       max_steps: Optional[int] = None,
                       commands_only: bool = False) -> ReplayStream:
    """
    Read the imu stream, the inputs and the recorded motor commands of one recording.

    ``namespace`` picks the bag's topics (``/quad1``), by default the namespace holding most
    of them; ``max_steps`` keeps the first imu messages only (and the commands answering
    them); ``commands_only`` reads the motor commands alone (no imu needed).
    """
    plist = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not plist:
        raise BagReadError('no bag given')
    _check_paths(plist)
    label = ', '.join(str(p) for p in plist)
    keys = ((MOTOR_COMMAND,) if commands_only
            else (IMU, MOTOR_COMMAND, ATTITUDE_REFERENCE, *INPUT_TYPES))
    try:
        with AnyReader(plist, default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            by_topic: dict[str, list[Any]] = {}
            for connection in reader.connections:
                by_topic.setdefault(connection.topic, []).append(connection)
            ns, found = match_topics(by_topic, keys, namespace)
            wanted = {IMU: IMU_TYPE, MOTOR_COMMAND: COMMAND_TYPE,
                      ATTITUDE_REFERENCE: REFERENCE_TYPE, **INPUT_TYPES}
            warnings: list[str] = []
            selected, key_of = [], {}
            for key, topic in found.items():
                connections = [c for c in by_topic[topic] if c.msgtype == wanted[key]]
                if not connections:
                    warnings.append(f'{topic} is not a {wanted[key]}: not replayed')
                    continue
                selected += connections
                key_of[topic] = key
            for key, what in ((IMU, 'the imu stream to replay'),
                              (MOTOR_COMMAND, 'the recorded commands to compare with')):
                if key in keys and key not in key_of.values():
                    raise BagReadError(f'bag {label} has no {wanted[key]} topic {ns}{key} '
                                       f'({what}); choose the namespace with --bag-namespace')
            steps: list[Step] = []
            pending: list[RecordedMessage] = []
            raw_commands: list[bytes] = []
            raw_references: list[bytes] = []
            for connection, log_time, data in reader.messages(connections=selected):
                key = key_of[connection.topic]
                if key == MOTOR_COMMAND:
                    raw_commands.append(bytes(data))
                    continue
                if key == ATTITUDE_REFERENCE:
                    raw_references.append(bytes(data))
                    continue
                if max_steps is not None and len(steps) >= max_steps:
                    continue  # commands answering the steps kept may still follow
                message = RecordedMessage(key, connection.msgtype, log_time,
                                          _stamp(data), bytes(data))
                if key == IMU:
                    steps.append(Step(message, pending))
                    pending = []
                else:
                    pending.append(message)
            typestore = reader.typestore
            recorded = [command_from_bytes(data, typestore) for data in raw_commands]
            references = dict(reference_from_bytes(data, typestore) for data in raw_references)
    except BagReadError:
        raise
    except (AnyReaderError, ReaderError, SerdeError, CdrError, OSError, sqlite3.Error,
            struct.error, EOFError, IndexError, ValueError, KeyError) as error:
        # rosbags' messages can quote the file (a YAML error shows the line): never shown.
        raise BagReadError(f'cannot read bag {label}: its metadata.yaml or storage file is '
                           f'truncated, corrupt or not rosbag2 ({type(error).__name__})'
                           ) from None
    if commands_only:
        return ReplayStream(label, ns, [], [], recorded, {}, warnings)
    if not steps:
        raise BagReadError(f'bag {label}: no imu message on {ns}{IMU}')
    kept = {step.imu.stamp_ns for step in steps}
    recorded = [command for command in recorded if command.stamp_ns in kept]
    inputs = {key: INPUT_TYPES[key] for key in key_of.values() if key in INPUT_TYPES}
    return ReplayStream(label, ns, steps, pending, recorded, inputs, warnings,
                        {t: v for t, v in references.items() if t in kept})
