"""
Crash-tolerant rosbag2 writer (pure Python, no rclpy): MCAP by default, or sqlite3.

A bag is a directory with one storage file and ``metadata.yaml`` (bag version 9, ROS 2
Jazzy), laid out as rosbag2 itself writes them, so that ``ros2 bag play``/``info``, Foxglove,
PlotJuggler, the ``mcap`` CLI and rosbags read them: see :mod:`quad_msgs_util.bag.mcap_storage`
(written with Foxglove's ``mcap`` library; why not rosbags' writer is said there) and
:mod:`quad_msgs_util.bag.sqlite3_storage`. rosbags provides the Jazzy message definitions.

Durability: :class:`BagWriter` flushes every ``flush_period`` seconds (default 0.5 s): MCAP
closes the pending chunk (never one without messages) and hands it to the kernel, sqlite3
commits. A SIGKILL therefore loses at most the last period; the directory it leaves has no
metadata.yaml and (MCAP) no summary, and :func:`recover` turns it into a normal bag. Bytes
handed to the kernel survive the death of the process, not a power cut unless ``fsync``.

A failed write (a full disk) stops the writer: the file is cut back to its last complete
flush, :attr:`BagWriter.written_counts` says exactly what it holds, and the error is one
line. Such a bag is recovered like a killed one, in place or into another directory
(``output``), which needs no space on the full disk.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import shutil
import time
from typing import Any, Callable, Sequence

from quad_msgs_util.bag.mcap_storage import McapFile, recover_mcap, scan_mcap, summary_of_complete
from quad_msgs_util.bag.rosbag2_format import (
    bag_information,
    BAG_VERSION,
    BagDiskFullError,
    BagTopic,
    BagWriterError,
    FileStats,
    INFINITE,
    qos_yaml,
    storage_error,
    write_metadata_yaml,
)
from quad_msgs_util.bag.rosbags_compat import message_definition
from quad_msgs_util.bag.sqlite3_storage import (
    copy_sqlite3,
    scan_sqlite3,
    Sqlite3File,
    store_metadata,
)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.store import Typestore

__all__ = [
    'BAG_VERSION', 'BagDiskFullError', 'BagTopic', 'BagWriter', 'BagWriterError',
    'DEFAULT_FLUSH_PERIOD', 'RecoveryReport', 'STORAGE_CHOICES', 'check_new_path',
    'jazzy_typestore', 'normalize_msgtype', 'offered_qos', 'recover', 'recoverable_counts',
]

STORAGE_CHOICES = ('mcap', 'sqlite3')
EXTENSIONS = {'mcap': '.mcap', 'sqlite3': '.db3'}
DEFAULT_FLUSH_PERIOD = 0.5
RECOVERED_BY = {'recovered_by': 'quad_msgs_util.bag.bag_writer.recover'}

_TYPESTORE: Typestore | None = None


def jazzy_typestore() -> Typestore:
    """Return the (cached) rosbags typestore of ROS 2 Jazzy (``Stores.LATEST`` is not Jazzy)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def normalize_msgtype(msgtype: str) -> str:
    """Return ``pkg/msg/Name`` for ``pkg/Name`` or ``pkg/msg/Name``."""
    parts = msgtype.strip('/').split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return '/'.join(parts)


def offered_qos(
    reliability: str = 'reliable',
    durability: str = 'volatile',
    history: str = 'unknown',
    depth: int = 0,
    liveliness: str = 'automatic',
) -> Qos:
    """
    Build one offered QoS profile as Jazzy rosbag2 records it for a publisher.

    Discovery does not carry history/depth, so rosbag2 records ``unknown``/0 there, and the
    default deadline, lifespan and lease as infinite. Names are the lower-case enum names.
    """
    try:
        return Qos(
            QosHistory[history.upper()],
            int(depth),
            QosReliability[reliability.upper()],
            QosDurability[durability.upper()],
            INFINITE,
            INFINITE,
            QosLiveliness[liveliness.upper()],
            INFINITE,
            False,
        )
    except KeyError as err:
        raise BagWriterError(f'unknown QoS policy value {err}') from None


def check_new_path(path: Path | str) -> Path:
    """Return ``path`` as a Path, or raise BagWriterError if it exists already."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        raise BagWriterError(f'output path {path} exists already; not overwriting it')
    return path


class BagWriter:
    """rosbag2 (version 9) writer: MCAP by default, periodic flush, offered QoS per topic."""

    def __init__(
        self,
        path: Path | str,
        storage: str = 'mcap',
        *,
        flush_period: float = DEFAULT_FLUSH_PERIOD,
        fsync: bool = False,
        typestore: Typestore | None = None,
    ) -> None:
        """Create the bag directory ``path`` (it must not exist) and open its storage file."""
        if storage not in STORAGE_CHOICES:
            raise BagWriterError(
                f'unknown storage {storage!r}; choose one of {", ".join(STORAGE_CHOICES)}')
        self.path = check_new_path(path)
        self.storage = storage
        self.flush_period = float(flush_period)
        self.typestore = typestore if typestore is not None else jazzy_typestore()
        try:
            self.path.mkdir(parents=True)
        except OSError as err:
            raise storage_error('create bag', self.path, err) from None
        file = self.path / f'{self.path.name}{EXTENSIONS[storage]}'
        self._file: McapFile | Sqlite3File = (
            McapFile(file, fsync=fsync) if storage == 'mcap' else Sqlite3File(file, fsync=fsync))
        self._topics: dict[str, BagTopic] = {}
        self._stats = FileStats(file)
        self._written: dict[str, int] = {}
        self._dirty = False
        self._last_flush = time.monotonic()
        self._closed = False
        self.error: BagWriterError | None = None

    # -- topics -------------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos_profiles: Sequence[Qos] = (),
    ) -> BagTopic:
        """
        Register ``topic`` of ``msgtype`` (e.g. ``sensor_msgs/msg/Imu``) and return it.

        ``offered_qos_profiles`` are the publishers' profiles; ``ros2 bag play`` republishes
        with them. The message definition comes from the typestore (Jazzy by default).
        """
        self._check_writable()
        if topic in self._topics:
            raise BagWriterError(f'topic {topic} is already in the bag')
        msgtype = normalize_msgtype(msgtype)
        definition = message_definition(self.typestore, msgtype)
        if definition is None:
            raise BagWriterError(f'message type {msgtype} is not in the typestore')
        entry = BagTopic(len(self._topics) + 1, topic, msgtype, tuple(offered_qos_profiles),
                         definition.rihs01)
        try:
            storage_id = self._file.add_topic(entry, definition,
                                              qos_yaml(entry.offered_qos_profiles))
        except BagWriterError as err:
            self._fail(err)
        if storage_id != entry.id:
            raise BagWriterError(f'storage numbered topic {topic} {storage_id}, not {entry.id}')
        self._topics[topic] = entry
        self._stats.counts[topic] = 0
        self._written[topic] = 0
        self._dirty = True
        return entry

    def connection(self, topic: str) -> BagTopic:
        """Return a registered topic."""
        return self._topics[topic]

    @property
    def topics(self) -> dict[str, str]:
        """Map topic name to message type."""
        return {t: c.msgtype for t, c in self._topics.items()}

    @property
    def counts(self) -> dict[str, int]:
        """Return messages accepted per topic so far."""
        return dict(self._stats.counts)

    @property
    def written_counts(self) -> dict[str, int]:
        """Return messages per topic in the file as of the last completed flush."""
        return dict(self._written)

    # -- writing ------------------------------------------------------------------------------
    def write(self, topic: str | BagTopic, t_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialized message received at ``t_ns`` (nanoseconds)."""
        entry = topic if isinstance(topic, BagTopic) else self._topics[topic]
        if self.error is not None or self._closed:
            self._check_writable()
        t_ns = int(t_ns)
        try:
            full = self._file.write(entry.id, t_ns, data)
        except BagWriterError as err:
            self._fail(err)
        self._stats.add(entry.topic, t_ns)
        self._dirty = True
        if full or time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush_if_due(self) -> bool:
        """Flush when the last flush is older than ``flush_period``; return whether it did."""
        if (self._closed or self.error is not None
                or time.monotonic() - self._last_flush < self.flush_period):
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Make everything written so far durable against the death of this process."""
        self._check_writable()
        self._last_flush = time.monotonic()
        if not self._dirty:
            return
        try:
            self._file.flush()
        except BagWriterError as err:
            self._fail(err)
        self._written = dict(self._stats.counts)
        self._dirty = False

    def close(self) -> dict[str, int]:
        """
        Close the storage, write metadata.yaml and return the per-topic counts.

        After a failed write nothing more is written (the bag is left for :func:`recover`)
        and the counts are those in the file.
        """
        if self._closed:
            return self.counts if self.error is None else self.written_counts
        self._closed = True
        if self.error is not None:
            return self.written_counts
        info = bag_information(self.storage, list(self._topics.values()), [self._stats])
        try:
            self._file.close(info)
            write_metadata_yaml(self.path, info)
        except BagWriterError as err:
            self._file.abandon()
            self.error = err
            raise
        self._written = dict(self._stats.counts)
        return self.counts

    def __enter__(self) -> BagWriter:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag (also after an exception: what was written stays readable)."""
        self.close()

    def _fail(self, err: BagWriterError) -> None:
        """Stop writing after a failed write and raise ``err`` (the file holds the last flush)."""
        self.error = err
        self._file.abandon()
        raise err

    def _check_writable(self) -> None:
        if self.error is not None:
            raise BagWriterError(f'bag {self.path} stopped after an earlier error: {self.error}')
        if self._closed:
            raise BagWriterError(f'bag {self.path} is closed')


# ------------------------------------------------------------------------------------------------
# recovery
# ------------------------------------------------------------------------------------------------
@dataclass
class RecoveryReport:
    """Result of :func:`recover`."""

    path: Path
    storage: str
    message_count: int
    counts: dict[str, int]
    dropped_bytes: int
    repaired_files: list[str]


def _with_type_hashes(topics: Sequence[BagTopic]) -> list[BagTopic]:
    """Fill in missing RIHS01 hashes (bags of older writers) from the Jazzy typestore."""
    out = []
    for t in topics:
        if not t.type_description_hash:
            definition = message_definition(jazzy_typestore(), t.msgtype)
            if definition is not None:
                t = BagTopic(t.id, t.topic, t.msgtype, t.offered_qos_profiles,
                             definition.rihs01, t.serialization_format)
        out.append(t)
    return out


def _jazzy_type_hash(msgtype: str) -> str:
    definition = message_definition(jazzy_typestore(), msgtype)
    return definition.rihs01 if definition is not None else ''


def _merge_topics(per_file: Sequence[Sequence[BagTopic]]) -> list[BagTopic]:
    seen: dict[tuple[str, str], BagTopic] = {}
    for topics in per_file:
        for t in topics:
            seen.setdefault((t.topic, t.msgtype), t)
    return list(seen.values())


def _information(storage: str) -> Callable[[list[BagTopic], FileStats], dict[str, Any]]:
    def build(topics: list[BagTopic], stats: FileStats) -> dict[str, Any]:
        return bag_information(storage, _with_type_hashes(topics), [stats], RECOVERED_BY)
    return build


def _storage_files(path: Path) -> tuple[str, list[Path]]:
    mcaps = sorted(path.glob('*.mcap'))
    dbs = sorted(path.glob('*.db3'))
    if mcaps and dbs:
        raise BagWriterError(f'bag {path} holds both .mcap and .db3 files')
    if not mcaps and not dbs:
        raise BagWriterError(f'bag {path} holds no .mcap or .db3 file')
    return ('mcap', mcaps) if mcaps else ('sqlite3', dbs)


def _bag_files(path: Path | str) -> tuple[Path, str, list[Path]]:
    """Return the bag directory (``path`` or the file's), its storage and storage files."""
    path = Path(path)
    if path.is_file():
        path = path.parent
    if not path.is_dir():
        raise BagWriterError(f'bag {path} does not exist')
    return (path, *_storage_files(path))


def recover(path: Path | str, *, force: bool = False,
            output: Path | str | None = None) -> RecoveryReport:
    """
    Rebuild a bag whose writer died (SIGKILL, full disk, power loss); write its metadata.yaml.

    ``path`` is the bag directory (or a ``.mcap``/``.db3`` file in it). MCAP files are
    rewritten from their readable prefix (every whole chunk; a chunk cut short is dropped)
    into complete files with summary and footer; sqlite3 files get their unfinished
    transaction rolled back. In place, the damaged file is replaced only once its
    replacement is complete (so this needs room for a copy), and an existing metadata.yaml
    is kept unless ``force``. With ``output`` (a directory that must not exist) the
    recovered bag is written there and ``path`` is left as it is, apart from sqlite's
    rollback. Raises BagWriterError (BagDiskFullError when the disk is full).
    """
    path, storage, files = _bag_files(path)
    if output is None:
        meta = path / 'metadata.yaml'
        if meta.exists() and not force:
            raise BagWriterError(
                f'{meta} exists: the bag was closed properly (force to rebuild)')
        return _recover_in_place(path, storage, files)
    target = check_new_path(output)
    if target.resolve() == path.resolve():
        raise BagWriterError('the output directory must differ from the bag')
    try:
        target.mkdir(parents=True)
    except OSError as err:
        raise storage_error('create', target, err) from None
    try:
        return _recover_into(path, storage, files, target)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise


def recoverable_counts(path: Path | str) -> dict[str, int]:
    """Return per-topic counts of the messages :func:`recover` would keep (reads only)."""
    path, storage, files = _bag_files(path)
    stats = FileStats(path)
    for src in files:
        if storage == 'sqlite3':
            for name, n in scan_sqlite3(src)[1].counts.items():
                stats.add(name, 0, n)
        else:
            scan_mcap(src, lambda m, scan: stats.add(scan.channels[m.channel_id].topic,
                                                     m.log_time))
    return stats.counts


def _report(path: Path, storage: str, stats: Sequence[FileStats], dropped: int,
            repaired: list[str]) -> RecoveryReport:
    counts: dict[str, int] = {}
    for s in stats:
        for name, n in s.counts.items():
            counts[name] = counts.get(name, 0) + n
    return RecoveryReport(path, storage, sum(counts.values()), counts, dropped, repaired)


def _recover_in_place(path: Path, storage: str, files: list[Path]) -> RecoveryReport:
    topics_per_file: list[list[BagTopic]] = []
    stats: list[FileStats] = []
    repaired: list[str] = []
    dropped = 0
    for src in files:
        if storage == 'sqlite3':
            topics, fstats, rolled_back = scan_sqlite3(src)
            store_metadata(src, _information(storage)(topics, fstats))
            if rolled_back:
                repaired.append(src.name)
        else:
            done = summary_of_complete(src)
            if done is not None:
                topics, fstats = done
            else:
                tmp = src.with_name(f'.{src.name}.recovering')
                tmp.unlink(missing_ok=True)
                topics, fstats, scan = recover_mcap(src, tmp, _information(storage),
                                                    _jazzy_type_hash)
                try:
                    os.replace(tmp, src)
                except OSError as err:
                    tmp.unlink(missing_ok=True)
                    raise storage_error('replace', src, err) from None
                fstats.path = src
                dropped += scan.dropped_bytes
                repaired.append(src.name)
        topics_per_file.append(topics)
        stats.append(fstats)
    info = bag_information(storage, _with_type_hashes(_merge_topics(topics_per_file)), stats,
                           RECOVERED_BY)
    try:
        write_metadata_yaml(path, info)
    except BagWriterError as err:
        err.storage_recovered = True  # the storage files are whole; only metadata.yaml is not
        raise
    return _report(path, storage, stats, dropped, repaired)


def _recover_into(path: Path, storage: str, files: list[Path], target: Path) -> RecoveryReport:
    topics_per_file: list[list[BagTopic]] = []
    stats: list[FileStats] = []
    dropped = 0
    for src in files:
        dst = target / src.name
        if storage == 'sqlite3':
            topics, fstats, _ = scan_sqlite3(src)  # rolls back an unfinished transaction
            copy_sqlite3(src, dst)
            fstats.path = dst
            store_metadata(dst, _information(storage)(topics, fstats))
        else:
            topics, fstats, scan = recover_mcap(src, dst, _information(storage),
                                                _jazzy_type_hash)
            dropped += scan.dropped_bytes
        topics_per_file.append(topics)
        stats.append(fstats)
    info = bag_information(storage, _with_type_hashes(_merge_topics(topics_per_file)), stats,
                           RECOVERED_BY)
    write_metadata_yaml(target, info)
    return _report(target, storage, stats, dropped, [f.name for f in files])
