"""
Crash-tolerant rosbag2 writer (pure Python, no rclpy) over rosbags 0.11.9.

What rosbags buffers, and what this wrapper does about it:

* MCAP: ``rosbags.rosbag2.storage_mcap.McapWriter`` collects every record (schemas, channels,
  messages) of the current chunk in an in-memory ``BytesIO`` and writes the chunk to the file
  only when it exceeds 1 MiB. The summary (chunk indexes, statistics) and the footer are written
  by ``close()``, and ``metadata.yaml`` after that. A SIGKILL therefore loses the whole pending
  chunk (up to 1 MiB, several seconds at 1 kHz) and leaves a file without summary and footer
  that no reader opens. :class:`BagWriter` closes the pending chunk and flushes the file every
  ``flush_period`` seconds (default 0.5 s), so data older than that survives a SIGKILL.
* sqlite3: ``Sqlite3Writer`` runs one transaction from open to close (Python's implicit
  ``BEGIN``), so a SIGKILL rolls everything back. :class:`BagWriter` commits every
  ``flush_period`` seconds.

Flushing hands the bytes to the kernel: they survive the death of the process, not a power cut
unless ``fsync=True``.

:func:`recover` turns the directory a killed writer left behind into a normal bag: for MCAP it
drops a partial trailing record, appends the summary section and the footer; for sqlite3 it lets
sqlite roll back the unfinished transaction; then it writes ``metadata.yaml`` (version 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from io import StringIO
import os
from pathlib import Path
import sqlite3
import struct
import time
from typing import Any, Mapping, Sequence

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

STORAGE_CHOICES = ('mcap', 'sqlite3')
BAG_VERSION = 9
DEFAULT_FLUSH_PERIOD = 0.5
# rmw's RMW_DURATION_INFINITE as rosbag2 writes it into metadata.yaml
INFINITE = QosTime(9223372036, 854775807)
MCAP_MAGIC = b'\x89MCAP0\r\n'

_TYPESTORE: Typestore | None = None


class BagWriterError(Exception):
    """A bag could not be written or recovered; the message is one line for the user."""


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
        self.fsync = fsync
        self.typestore = typestore if typestore is not None else jazzy_typestore()
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=plugin)
        try:
            self._writer.open()
        except (WriterError, OSError) as err:
            raise BagWriterError(f'cannot create bag {self.path}: {err}') from None
        self._connections: dict[str, Connection] = {}
        self._counts: dict[str, int] = {}
        self._dirty = False
        self._last_flush = time.monotonic()
        self._closed = False

    # -- topics -------------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos_profiles: Sequence[Qos] = (),
    ) -> Connection:
        """
        Register ``topic`` of ``msgtype`` (e.g. ``sensor_msgs/msg/Imu``) and return it.

        ``offered_qos_profiles`` are the publishers' profiles; ``ros2 bag play`` republishes
        with them. The message definition comes from the typestore (Jazzy by default).
        """
        self._check_open()
        if topic in self._connections:
            raise BagWriterError(f'topic {topic} is already in the bag')
        msgtype = normalize_msgtype(msgtype)
        if msgtype not in self.typestore.fielddefs:
            raise BagWriterError(f'message type {msgtype} is not in the typestore')
        conn = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore,
            offered_qos_profiles=list(offered_qos_profiles))
        self._connections[topic] = conn
        self._counts[topic] = 0
        self._dirty = True
        return conn

    def connection(self, topic: str) -> Connection:
        """Return the connection of a registered topic."""
        return self._connections[topic]

    @property
    def topics(self) -> dict[str, str]:
        """Map topic name to message type."""
        return {t: c.msgtype for t, c in self._connections.items()}

    @property
    def counts(self) -> dict[str, int]:
        """Return messages written per topic so far."""
        return dict(self._counts)

    # -- writing ------------------------------------------------------------------------------
    def write(self, topic: str | Connection, t_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialized message received at ``t_ns`` (nanoseconds)."""
        conn = topic if isinstance(topic, Connection) else self._connections[topic]
        self._writer.write(conn, int(t_ns), data)
        self._counts[conn.topic] += 1
        self._dirty = True
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush_if_due(self) -> bool:
        """Flush when the last flush is older than ``flush_period``; return whether it did."""
        if self._closed or time.monotonic() - self._last_flush < self.flush_period:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Make everything written so far durable against the death of this process."""
        self._check_open()
        self._last_flush = time.monotonic()
        if not self._dirty:
            return
        store = self._writer.storage
        if isinstance(store, McapWriter):
            chunk = store.chunk
            if chunk.bio.tell():
                if not chunk.msgs:
                    # only schema/channel records: give the chunk a valid (empty) time range
                    chunk.message_start_time = chunk.message_end_time = 0
                store.close_chunk()
            store.bio.flush()
            if self.fsync:
                os.fsync(store.bio.fileno())
        elif isinstance(store, Sqlite3Writer):
            store.conn.commit()
        self._dirty = False

    def close(self) -> dict[str, int]:
        """Close the storage, write metadata.yaml and return the per-topic counts."""
        if not self._closed:
            self.flush()
            self._closed = True
            try:
                self._writer.close()
            except (WriterError, OSError) as err:
                raise BagWriterError(f'cannot close bag {self.path}: {err}') from None
        return self.counts

    def __enter__(self) -> BagWriter:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag (also after an exception: what was written stays readable)."""
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagWriterError(f'bag {self.path} is closed')


# ------------------------------------------------------------------------------------------------
# recovery
# ------------------------------------------------------------------------------------------------
@dataclass
class TopicSummary:
    """One topic found in a storage file."""

    name: str
    msgtype: str
    serialization_format: str
    offered_qos_profiles: list[Qos]
    type_description_hash: str
    message_count: int = 0


@dataclass
class FileSummary:
    """What a scan of one storage file found."""

    path: Path
    topics: dict[int, TopicSummary] = field(default_factory=dict)
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    dropped_bytes: int = 0

    @property
    def message_count(self) -> int:
        """Return messages in the file."""
        return sum(t.message_count for t in self.topics.values())


@dataclass
class RecoveryReport:
    """Result of :func:`recover`."""

    path: Path
    storage: str
    message_count: int
    counts: dict[str, int]
    dropped_bytes: int
    repaired_files: list[str]


def recover(path: Path | str, *, force: bool = False) -> RecoveryReport:
    """
    Rebuild a bag whose writer died (SIGKILL, power loss) and write its metadata.yaml.

    ``path`` is the bag directory (or a ``.mcap``/``.db3`` file in it). MCAP files without a
    footer are cut after their last complete record (a partly written chunk is dropped) and get
    a summary section and footer; sqlite3 files get their unfinished transaction rolled back.
    An existing metadata.yaml is kept unless ``force``. Raises BagWriterError.
    """
    path = Path(path)
    if path.is_file():
        path = path.parent
    if not path.is_dir():
        raise BagWriterError(f'bag {path} does not exist')
    meta = path / 'metadata.yaml'
    if meta.exists() and not force:
        raise BagWriterError(f'{meta} exists: the bag was closed properly (force to rebuild)')
    mcaps = sorted(path.glob('*.mcap'))
    dbs = sorted(path.glob('*.db3'))
    if mcaps and dbs:
        raise BagWriterError(f'bag {path} holds both .mcap and .db3 files')
    if not mcaps and not dbs:
        raise BagWriterError(f'bag {path} holds no .mcap or .db3 file')
    storage = 'mcap' if mcaps else 'sqlite3'
    repaired: list[str] = []
    summaries: list[FileSummary] = []
    if mcaps:
        scans = [(_scan_mcap(p), p) for p in mcaps]
        summaries = [s.summary for s, _ in scans]
        metadata = _metadata_dict(storage, summaries)
        for scan, p in scans:
            if not scan.complete:
                _finish_mcap(scan, _yaml_dump(metadata['rosbag2_bagfile_information']))
                repaired.append(p.name)
    else:
        for p in dbs:
            summary, changed = _recover_sqlite3(p)
            summaries.append(summary)
            if changed:
                repaired.append(p.name)
        metadata = _metadata_dict(storage, summaries)
        for p in dbs:
            _store_sqlite3_metadata(p, metadata['rosbag2_bagfile_information'])
    tmp = meta.with_suffix('.yaml.tmp')
    tmp.write_text(_yaml_dump(metadata), 'utf8')
    tmp.replace(meta)
    counts: dict[str, int] = {}
    for s in summaries:
        for t in s.topics.values():
            counts[t.name] = counts.get(t.name, 0) + t.message_count
    return RecoveryReport(
        path, storage, sum(counts.values()), counts,
        sum(s.dropped_bytes for s in summaries), repaired)


def _yaml_dump(data: object) -> str:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def _type_hash(msgtype: str, given: str) -> str:
    if given:
        return given
    store = jazzy_typestore()
    if msgtype in store.fielddefs:
        return store.hash_rihs01(msgtype)
    return ''


def _metadata_dict(storage: str, files: list[FileSummary]) -> dict[str, Any]:
    """Build metadata.yaml content (version 9) like rosbags' Writer.close does."""
    topics: dict[tuple[str, str], dict[str, Any]] = {}
    for fsum in files:
        for t in fsum.topics.values():
            key = (t.name, t.msgtype)
            if key not in topics:
                topics[key] = {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.msgtype,
                        'serialization_format': t.serialization_format,
                        'offered_qos_profiles': dump_qos_v9(t.offered_qos_profiles),
                        'type_description_hash': _type_hash(t.msgtype, t.type_description_hash),
                    },
                    'message_count': 0,
                }
            topics[key]['message_count'] += t.message_count
    count = sum(f.message_count for f in files)
    start = min((f.start_ns for f in files if f.message_count), default=0)
    end = max((f.end_ns for f in files if f.message_count), default=0)
    file_entries = [
        {
            'path': f.path.name,
            'starting_time': {'nanoseconds_since_epoch': f.start_ns if f.message_count else 0},
            'duration': {'nanoseconds': max(0, f.end_ns - f.start_ns) if f.message_count else 0},
            'message_count': f.message_count,
        }
        for f in files
    ]
    return {
        'rosbag2_bagfile_information': {
            'version': BAG_VERSION,
            'storage_identifier': storage,
            'relative_file_paths': [f.path.name for f in files],
            'duration': {'nanoseconds': max(0, end - start)},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': list(topics.values()),
            'compression_format': '',
            'compression_mode': '',
            'files': file_entries,
            'custom_data': {'recovered_by': 'quad_msgs_util.bag_writer.recover'},
            'ros_distro': 'rosbags',
        },
    }


# -- MCAP -------------------------------------------------------------------------------------
@dataclass
class _Chunk:
    start_ns: int
    end_ns: int
    offset: int
    length: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    msg_offsets: dict[int, list[tuple[int, int]]]
    index_offsets: dict[int, int] = field(default_factory=dict)
    index_end: int = 0


@dataclass
class _McapScan:
    summary: FileSummary
    complete: bool
    good_end: int = 0
    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)
    channels: dict[int, tuple[int, str, str, bytes]] = field(default_factory=dict)
    chunks: list[_Chunk] = field(default_factory=list)


def _u16(b: bytes, o: int) -> int:
    return struct.unpack_from('<H', b, o)[0]


def _u32(b: bytes, o: int) -> int:
    return struct.unpack_from('<I', b, o)[0]


def _u64(b: bytes, o: int) -> int:
    return struct.unpack_from('<Q', b, o)[0]


def _str(b: bytes, o: int) -> tuple[str, int]:
    n = _u32(b, o)
    end = o + 4 + n
    if end > len(b):
        raise ValueError('string past record end')
    return b[o + 4:end].decode(), end


def _sized(b: bytes, o: int) -> tuple[bytes, int]:
    n = _u32(b, o)
    end = o + 4 + n
    if end > len(b):
        raise ValueError('bytes past record end')
    return b[o + 4:end], end


def _channel_meta(raw: bytes) -> dict[str, str]:
    out: dict[str, str] = {}
    o = 0
    while o < len(raw):
        key, o = _str(raw, o)
        val, o = _str(raw, o)
        out[key] = val
    return out


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == '':
        out = data
    elif compression == 'zstd':
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[no-redef]
        out = zstd.decompress(data)
    elif compression == 'lz4':
        from lz4.frame import decompress
        out = decompress(data)
    else:
        raise ValueError(f'unsupported chunk compression {compression!r}')
    if len(out) != size:
        raise ValueError('chunk size mismatch')
    return out


def _scan_records(data: bytes, scan: _McapScan, base: int, chunk: _Chunk | None) -> None:
    """Scan the records of ``data`` (file data section or a decompressed chunk)."""
    o = 0
    while o < len(data):
        if o + 9 > len(data):
            raise EOFError
        op = data[o]
        n = _u64(data, o + 1)
        body_start = o + 9
        end = body_start + n
        if end > len(data):
            raise EOFError
        rec = data[body_start:end]
        if op == 0x03:
            sid = _u16(rec, 0)
            name, p = _str(rec, 2)
            enc, p = _str(rec, p)
            sdata, p = _sized(rec, p)
            scan.schemas[sid] = (name, enc, sdata)
        elif op == 0x04:
            cid = _u16(rec, 0)
            sid = _u16(rec, 2)
            topic, p = _str(rec, 4)
            enc, p = _str(rec, p)
            meta, p = _sized(rec, p)
            scan.channels[cid] = (sid, topic, enc, meta)
        elif op == 0x05:
            cid = _u16(rec, 0)
            log_time = _u64(rec, 6)
            _count_message(scan, cid, log_time)
            if chunk is not None:
                chunk.msg_offsets.setdefault(cid, []).append((log_time, o))
        elif chunk is not None:
            pass  # other records inside a chunk: ignored
        elif op == 0x06:
            start_ns, end_ns, usize = _u64(rec, 0), _u64(rec, 8), _u64(rec, 16)
            comp, p = _str(rec, 28)
            csize = _u64(rec, p)
            if p + 8 + csize > len(rec):
                raise EOFError
            try:
                inner = _decompress(rec[p + 8:p + 8 + csize], comp, usize)
            except Exception:  # noqa: B902 - a corrupt chunk ends the usable data
                raise EOFError from None
            new = _Chunk(start_ns, end_ns, base + o, end - o, comp, csize, usize, {})
            saved = _snapshot(scan)
            try:
                _scan_records(inner, scan, 0, new)
            except (EOFError, ValueError, struct.error):
                _restore(scan, saved)
                raise EOFError from None
            scan.chunks.append(new)
        elif op == 0x07:
            if scan.chunks:
                scan.chunks[-1].index_offsets[_u16(rec, 0)] = base + o
                scan.chunks[-1].index_end = base + end
        elif op in (0x0F, 0x02, 0x08, 0x09, 0x0A, 0x0B, 0x0D, 0x0E):
            return  # end of the data section (DataEnd or summary records)
        scan.good_end = base + end if chunk is None else scan.good_end
        o = end


def _snapshot(scan: _McapScan) -> tuple[dict[int, int], int, int]:
    s = scan.summary
    return ({k: t.message_count for k, t in s.topics.items()}, s.start_ns, s.end_ns)


def _restore(scan: _McapScan, saved: tuple[dict[int, int], int, int]) -> None:
    counts, scan.summary.start_ns, scan.summary.end_ns = saved
    for k, t in list(scan.summary.topics.items()):
        if k in counts:
            t.message_count = counts[k]
        else:
            del scan.summary.topics[k]


def _count_message(scan: _McapScan, cid: int, log_time: int) -> None:
    topics = scan.summary.topics
    if cid not in topics:
        if cid not in scan.channels:
            raise ValueError(f'message on unknown channel {cid}')
        sid, topic, enc, meta = scan.channels[cid]
        name = scan.schemas.get(sid, ('', '', b''))[0]
        md = _channel_meta(meta)
        topics[cid] = TopicSummary(
            topic, name, enc, parse_qos(md.get('offered_qos_profiles', '')),
            md.get('topic_type_hash', ''))
    topics[cid].message_count += 1
    s = scan.summary
    s.start_ns = min(s.start_ns, log_time)
    s.end_ns = max(s.end_ns, log_time)


def _scan_mcap(path: Path) -> _McapScan:
    """Scan an MCAP file record by record (it may lack its summary and footer)."""
    data = path.read_bytes()
    if len(data) < 8 or data[:8] != MCAP_MAGIC:
        raise BagWriterError(f'{path} is not an MCAP file')
    complete = len(data) >= 8 + 37 and data[-8:] == MCAP_MAGIC
    scan = _McapScan(FileSummary(path), complete)
    body = data[8:]
    try:
        _scan_records(body, scan, 8, None)
    except EOFError:
        pass
    except (ValueError, struct.error, UnicodeDecodeError) as err:
        raise BagWriterError(f'{path}: cannot parse MCAP record: {err}') from None
    if not scan.good_end:
        raise BagWriterError(f'{path} has no complete MCAP header record')
    # channels without messages still belong to the bag
    for cid, (sid, topic, enc, meta) in scan.channels.items():
        if cid not in scan.summary.topics:
            md = _channel_meta(meta)
            scan.summary.topics[cid] = TopicSummary(
                topic, scan.schemas.get(sid, ('', '', b''))[0], enc,
                parse_qos(md.get('offered_qos_profiles', '')), md.get('topic_type_hash', ''))
    scan.summary.dropped_bytes = 0 if complete else len(data) - scan.good_end
    return scan


def _rec(op: int, body: bytes) -> bytes:
    return bytes([op]) + struct.pack('<Q', len(body)) + body


def _pstr(s: str) -> bytes:
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _pbytes(b: bytes) -> bytes:
    return struct.pack('<I', len(b)) + b


def _finish_mcap(scan: _McapScan, serialized_metadata: str) -> None:
    """Cut the file after its last complete record and append DataEnd, summary and footer."""
    path = scan.summary.path
    with path.open('r+b') as fio:
        fio.truncate(scan.good_end)
        fio.seek(scan.good_end)
        # message indexes of the last chunk may be missing or partial: rewrite them
        if scan.chunks:
            last = scan.chunks[-1]
            chunk_end = last.offset + last.length
            if set(last.index_offsets) != set(last.msg_offsets):
                fio.truncate(chunk_end)
                fio.seek(chunk_end)
                last.index_offsets = {}
                for cid, msgs in last.msg_offsets.items():
                    last.index_offsets[cid] = fio.tell()
                    entries = b''.join(struct.pack('<QQ', t, off) for t, off in msgs)
                    fio.write(_rec(0x07, struct.pack('<HI', cid, len(entries)) + entries))
                last.index_end = fio.tell()
        meta_start = fio.tell()
        sub = _pstr('serialized_metadata') + _pstr(serialized_metadata)
        fio.write(_rec(0x0C, _pstr('rosbag2') + struct.pack('<I', len(sub)) + sub))
        meta_end = fio.tell()
        fio.write(_rec(0x0F, struct.pack('<I', 0)))
        schema_start = fio.tell()
        for sid, (name, enc, sdata) in sorted(scan.schemas.items()):
            fio.write(_rec(0x03, struct.pack('<H', sid) + _pstr(name) + _pstr(enc)
                           + _pbytes(sdata)))
        channel_start = fio.tell()
        for cid, (sid, topic, enc, meta) in sorted(scan.channels.items()):
            fio.write(_rec(0x04, struct.pack('<HH', cid, sid) + _pstr(topic) + _pstr(enc)
                           + _pbytes(meta)))
        chunk_index_start = fio.tell()
        for ch in scan.chunks:
            idx = b''.join(struct.pack('<HQ', c, off) for c, off in ch.index_offsets.items())
            chunk_end = ch.offset + ch.length
            index_len = max(0, ch.index_end - chunk_end) if ch.index_offsets else 0
            body = (struct.pack('<QQQQ', ch.start_ns, ch.end_ns, ch.offset, ch.length)
                    + struct.pack('<I', len(idx)) + idx + struct.pack('<Q', index_len)
                    + _pstr(ch.compression)
                    + struct.pack('<QQ', ch.compressed_size, ch.uncompressed_size))
            fio.write(_rec(0x08, body))
        meta_index_start = fio.tell()
        fio.write(_rec(0x0D, struct.pack('<QQ', meta_start, meta_end - meta_start)
                       + _pstr('rosbag2')))
        stats_start = fio.tell()
        s = scan.summary
        counts = b''.join(struct.pack('<HQ', cid, t.message_count)
                          for cid, t in sorted(s.topics.items()))
        fio.write(_rec(0x0B, struct.pack(
            '<QHIIIIQQI', s.message_count, len(scan.schemas), len(scan.channels), 0, 1,
            len(scan.chunks), s.start_ns if s.message_count else 0, s.end_ns, len(counts))
            + counts))
        summary_offset_start = fio.tell()
        groups = [(0x03, schema_start, channel_start), (0x04, channel_start, chunk_index_start),
                  (0x08, chunk_index_start, meta_index_start),
                  (0x0D, meta_index_start, stats_start),
                  (0x0B, stats_start, summary_offset_start)]
        for op, a, b in groups:
            if b > a:
                fio.write(_rec(0x0E, bytes([op]) + struct.pack('<QQ', a, b - a)))
        fio.write(_rec(0x02, struct.pack('<QQI', schema_start, summary_offset_start, 0)))
        fio.write(MCAP_MAGIC)
        fio.flush()
        os.fsync(fio.fileno())


# -- sqlite3 ----------------------------------------------------------------------------------
def _recover_sqlite3(path: Path) -> tuple[FileSummary, bool]:
    """Open (rolling back a hot journal) and summarise a rosbag2 sqlite3 file."""
    journal = path.with_name(path.name + '-journal')
    changed = journal.exists() and journal.stat().st_size > 0
    summary = FileSummary(path)
    try:
        conn = sqlite3.connect(f'file:{path}', uri=True)
        try:
            ok = conn.execute('PRAGMA quick_check').fetchone()[0]
            if ok != 'ok':
                raise BagWriterError(f'{path} is corrupt: {ok}')
            cols = {r[1] for r in conn.execute('PRAGMA table_info(topics)')}
            if not cols:
                raise BagWriterError(f'{path} has no topics table (nothing was committed)')
            qos_col = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            hash_col = 'type_description_hash' if 'type_description_hash' in cols else "''"
            for tid, name, typ, fmt, qos, thash in conn.execute(
                    f'SELECT id, name, type, serialization_format, {qos_col}, {hash_col} '
                    'FROM topics ORDER BY id'):
                summary.topics[tid] = TopicSummary(name, typ, fmt, parse_qos(qos or ''),
                                                   thash or '')
            for tid, n, tmin, tmax in conn.execute(
                    'SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) '
                    'FROM messages GROUP BY topic_id'):
                if tid in summary.topics:
                    summary.topics[tid].message_count = n
                    summary.start_ns = min(summary.start_ns, tmin)
                    summary.end_ns = max(summary.end_ns, tmax)
        finally:
            conn.close()
    except sqlite3.DatabaseError as err:
        raise BagWriterError(f'{path}: sqlite3 error: {err}') from None
    return summary, changed


def _store_sqlite3_metadata(path: Path, info: Mapping[str, Any]) -> None:
    """Insert the serialized metadata row rosbag2 keeps in the database, if missing."""
    conn = sqlite3.connect(f'file:{path}', uri=True)
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        empty = 'metadata' in tables and not conn.execute(
            'SELECT COUNT(*) FROM metadata').fetchone()[0]
        if empty:
            conn.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                         (BAG_VERSION, _yaml_dump(dict(info)).strip()))
            conn.commit()
    finally:
        conn.close()
