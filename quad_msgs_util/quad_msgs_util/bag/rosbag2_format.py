"""
What a rosbag2 bag (version 9, as ROS 2 Jazzy writes it) holds besides the messages.

Shared by the writer (:mod:`quad_msgs_util.bag.bag_writer`), the two storage files
(:mod:`quad_msgs_util.bag.mcap_storage`, :mod:`quad_msgs_util.bag.sqlite3_storage`) and recovery:
the bag version and ROS distro, the offered-QoS YAML of a topic, the content of
``metadata.yaml`` (also stored inside each storage file) and the one error type.

The QoS YAML is written here rather than with rosbags' ``rosbags.rosbag2.metadata`` helpers,
which are not part of rosbags' public API; the format is rosbag2's
``serialize_rclcpp_qos_vector`` for version 9: enum names in lower case, durations as
``{sec, nsec}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import errno
from io import StringIO
from pathlib import Path
from typing import Any, Iterable, Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

BAG_VERSION = 9
#: The distro our bags claim in metadata.yaml, in the MCAP ``rosbag2`` metadata record and in
#: the sqlite3 ``schema`` table: the messages are Jazzy's (``jazzy_typestore``).
ROS_DISTRO = 'jazzy'
SERIALIZATION_FORMAT = 'cdr'
#: rmw's RMW_DURATION_INFINITE as rosbag2 writes it
INFINITE = QosTime(9223372036, 854775807)
NEVER = 2**63 - 1


class BagWriterError(Exception):
    """A bag could not be written or recovered; the message is one line for the user."""

    #: set by recovery when the storage files were made whole but metadata.yaml was not written
    storage_recovered = False


class BagDiskFullError(BagWriterError):
    """Writing failed because the file system is full (or the quota is used up)."""


def storage_error(action: str, path: Path, err: BaseException) -> BagWriterError:
    """
    Return the one-line error for an OSError or sqlite3 error while ``action`` on ``path``.

    ``ENOSPC``/``EDQUOT`` and sqlite's "database or disk is full" give a BagDiskFullError.
    """
    text = getattr(err, 'strerror', None) or ' '.join(str(err).split()) or type(err).__name__
    full = (getattr(err, 'errno', None) in (errno.ENOSPC, errno.EDQUOT)
            or 'disk is full' in str(err) or 'SQLITE_FULL' in str(err))
    return (BagDiskFullError if full else BagWriterError)(f'cannot {action} {path}: {text}')


@dataclass(frozen=True)
class BagTopic:
    """One topic (connection) of a bag: what metadata.yaml and the storage file say of it."""

    id: int  # noqa: A003 - the storage's topic/channel id, named as rosbag2 names it
    topic: str
    msgtype: str
    offered_qos_profiles: tuple[Qos, ...]
    type_description_hash: str
    serialization_format: str = SERIALIZATION_FORMAT


@dataclass
class FileStats:
    """Messages of one storage file: per topic count and the time range."""

    path: Path
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = NEVER
    end_ns: int = 0

    @property
    def message_count(self) -> int:
        """Return messages in the file."""
        return sum(self.counts.values())

    def add(self, topic: str, t_ns: int, n: int = 1) -> None:
        """Count ``n`` messages of ``topic`` received at ``t_ns``."""
        self.counts[topic] = self.counts.get(topic, 0) + n
        if t_ns < self.start_ns:
            self.start_ns = t_ns
        if t_ns > self.end_ns:
            self.end_ns = t_ns


def qos_dicts(profiles: Iterable[Qos]) -> list[dict[str, Any]]:
    """Return offered QoS profiles as rosbag2 (bag version 9) writes them."""
    def duration(t: QosTime) -> dict[str, int]:
        return {'sec': int(t.sec), 'nsec': int(t.nsec)}
    return [
        {
            'history': q.history.name.lower(),
            'depth': int(q.depth),
            'reliability': q.reliability.name.lower(),
            'durability': q.durability.name.lower(),
            'deadline': duration(q.deadline),
            'lifespan': duration(q.lifespan),
            'liveliness': q.liveliness.name.lower(),
            'liveliness_lease_duration': duration(q.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': bool(q.avoid_ros_namespace_conventions),
        }
        for q in profiles
    ]


def qos_yaml(profiles: Iterable[Qos]) -> str:
    """Return the ``offered_qos_profiles`` string of an MCAP channel or sqlite3 topic row."""
    return yaml_dump(qos_dicts(profiles))


def parse_qos(text: str | Sequence[Any]) -> list[Qos]:
    """Parse offered QoS profiles (YAML text or a loaded list); unknown values -> UNKNOWN."""
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            items = YAML(typ='safe').load(text)
        except YAMLError:
            raise BagWriterError('offered_qos_profiles is not valid YAML') from None
    else:
        items = text
    if not isinstance(items, list):
        raise BagWriterError('offered_qos_profiles is not a list of QoS profiles')

    def enum(cls: Any, value: object) -> Any:
        try:
            if isinstance(value, int):
                return cls(value)
            return cls[str(value).upper()]
        except (KeyError, ValueError):
            return cls.UNKNOWN

    def duration(value: object) -> QosTime:
        if isinstance(value, dict):
            return QosTime(int(value.get('sec', 0)), int(value.get('nsec', 0)))
        return INFINITE

    out = []
    for item in items:
        if not isinstance(item, dict):
            raise BagWriterError('offered_qos_profiles holds a profile that is not a mapping')
        out.append(Qos(
            enum(QosHistory, item.get('history')),
            int(item.get('depth', 0)),
            enum(QosReliability, item.get('reliability')),
            enum(QosDurability, item.get('durability')),
            duration(item.get('deadline')),
            duration(item.get('lifespan')),
            enum(QosLiveliness, item.get('liveliness')),
            duration(item.get('liveliness_lease_duration')),
            bool(item.get('avoid_ros_namespace_conventions', False)),
        ))
    return out


def yaml_dump(data: object) -> str:
    """Dump ``data`` as block-style YAML in insertion order (like rosbag2's metadata.yaml)."""
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.width = 4096  # a type hash stays on its line
    yaml.sort_base_mapping_type_on_output = False  # rosbag2's field order, not sorted
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def bag_information(
    storage: str,
    topics: Sequence[BagTopic],
    files: Sequence[FileStats],
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """
    Return the ``rosbag2_bagfile_information`` mapping (bag version 9) of a bag.

    The same mapping is ``metadata.yaml`` (under that key) and, serialized, the MCAP
    ``rosbag2`` metadata record and the sqlite3 ``metadata`` row.
    """
    totals: dict[str, int] = {}
    for f in files:
        for name, n in f.counts.items():
            totals[name] = totals.get(name, 0) + n
    used = [f for f in files if f.message_count]
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    return {
        'version': BAG_VERSION,
        'storage_identifier': storage,
        'duration': {'nanoseconds': max(0, end - start)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(totals.values()),
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.topic,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': qos_dicts(t.offered_qos_profiles),
                    'type_description_hash': t.type_description_hash,
                },
                'message_count': totals.get(t.topic, 0),
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path.name for f in files],
        'files': [
            {
                'path': f.path.name,
                'starting_time': {
                    'nanoseconds_since_epoch': f.start_ns if f.message_count else 0},
                'duration': {
                    'nanoseconds': max(0, f.end_ns - f.start_ns) if f.message_count else 0},
                'message_count': f.message_count,
            }
            for f in files
        ],
        'custom_data': dict(custom_data or {}),
        'ros_distro': ROS_DISTRO,
    }


def write_metadata_yaml(bag_dir: Path, information: dict[str, Any]) -> None:
    """Write ``metadata.yaml`` atomically (a temporary file renamed over it)."""
    meta = bag_dir / 'metadata.yaml'
    tmp = meta.with_suffix('.yaml.tmp')
    try:
        tmp.write_text(yaml_dump({'rosbag2_bagfile_information': information}), 'utf8')
        tmp.replace(meta)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise storage_error('write', meta, err) from None
