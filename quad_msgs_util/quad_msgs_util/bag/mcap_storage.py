"""
MCAP storage file of a rosbag2 bag: written with Foxglove's ``mcap`` library, recovered with it.

Why the ``mcap`` library's Writer and not rosbags' ``McapWriter``: rosbags hard-codes
``ros_distro: rosbags``, writes no ``topic_type_hash`` channel metadata, can only be flushed
through its undocumented internals (``storage.chunk.bio``, ``close_chunk()``), and its flush
left a chunk without messages at the start of every bag, which the mcap C++ library of older
Jazzy installs (v1.3.0) reads as "no message indexes" so ``ros2 bag play`` played nothing.
The ``mcap`` Writer (1.6.0) has a public ``flush()`` that never writes a chunk without
messages, writes chunk indexes, message indexes, statistics and summary offsets, and is the
independent reader our tests already used. rosbags stays for the message types
(:mod:`quad_msgs_util.bag.rosbags_compat`) and for reading.

The layout follows rosbag2_storage_mcap (Jazzy, ``mcap_storage.cpp``) with its default
storage options: profile ``ros2``; one schema per type, encoding ``ros2msg``; channels with
message encoding ``cdr`` and metadata ``offered_qos_profiles`` and ``topic_type_hash``
(RIHS01); chunks of about 768 KiB (the mcap C++ default), uncompressed; message and chunk
indexes, statistics, summary offsets; a ``rosbag2`` metadata record with
``serialized_metadata`` (the metadata.yaml mapping, ``ros_distro`` inside, as Jazzy writes
it) and ``ROS_DISTRO`` (the key older rosbag2 releases read). Two deliberate differences:
chunk CRCs are written (rosbag2 sets ``noChunkCRC``) because recovery uses them to tell a
chunk cut by a crash from a whole one, and the header's library string names this writer.

We cut chunks ourselves (the Writer's own limit is set out of reach) so that every chunk
boundary is a :meth:`McapFile.flush`: after a failed write (a full disk) the file is cut back
to the end of the last complete flush, and the counts of what is on disk are exact.

Recovery (:func:`recover_mcap`) reads the file sequentially with ``mcap.StreamReader``,
keeps every complete chunk and stops at the first record that is cut or corrupt, and writes
a new, complete file with the Writer. Nothing is patched in place: the damaged file is
replaced only when the new one is whole, or left alone when the recovered bag goes elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.metadata import version
import io
import os
from pathlib import Path
import struct
from typing import Any, BinaryIO, Callable, Iterator
import zlib

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer
from quad_msgs_util.bag.rosbag2_format import (
    BagTopic,
    BagWriterError,
    FileStats,
    parse_qos,
    ROS_DISTRO,
    SERIALIZATION_FORMAT,
    storage_error,
    yaml_dump,
)
from quad_msgs_util.bag.rosbags_compat import MessageDefinition

PROFILE = 'ros2'
CHUNK_SIZE = 768 * 1024
LIBRARY = f'quad_msgs_util.bag.bag_writer (mcap-python {version("mcap")})'
#: bytes of a Message record besides its data (opcode, length, channel, sequence, 2 times)
MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8
#: the Writer never cuts a chunk by itself (we do, at flush)
_NO_AUTO_CHUNK = 2**62


def rosbag2_metadata_record(information: dict[str, Any]) -> dict[str, str]:
    """Return the key/value pairs of the ``rosbag2`` MCAP metadata record."""
    return {'serialized_metadata': yaml_dump(information), 'ROS_DISTRO': ROS_DISTRO}


class McapFile:
    """One MCAP file being written; every :meth:`flush` ends a chunk and reaches the kernel."""

    def __init__(self, path: Path, *, fsync: bool = False) -> None:
        """Create ``path`` (it must not exist) and write the MCAP header."""
        self.path = path
        self.fsync = fsync
        try:
            self._stream: BinaryIO = open(path, 'xb')  # noqa: SIM115 - closed in close/abandon
        except OSError as err:
            raise storage_error('create', path, err) from None
        self._writer = Writer(
            self._stream, chunk_size=_NO_AUTO_CHUNK, compression=CompressionType.NONE,
            index_types=IndexType.ALL, repeat_channels=True, repeat_schemas=True,
            use_chunking=True, use_statistics=True, use_summary_offsets=True,
            enable_crcs=True)
        self._schemas: dict[str, int] = {}
        self._pending_bytes = 0
        self._durable_end = 0
        self._open = True
        try:
            self._writer.start(profile=PROFILE, library=LIBRARY)
            self._stream.flush()
        except OSError as err:
            self.abandon()
            raise storage_error('write', path, err) from None
        self._durable_end = self._stream.tell()

    # -- records ------------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema once per name; return its id."""
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(name, encoding, data)
        return self._schemas[name]

    def add_channel(self, topic: str, schema_id: int, metadata: dict[str, str],
                    message_encoding: str = SERIALIZATION_FORMAT) -> int:
        """Register a channel; its record goes into the chunk with the next message."""
        return self._writer.register_channel(topic, message_encoding, schema_id, metadata)

    def add_topic(self, topic: BagTopic, definition: MessageDefinition, qos: str) -> int:
        """Register ``topic`` as rosbag2 does (schema per type, channel metadata); return id."""
        sid = self.add_schema(definition.msgtype, definition.encoding,
                              definition.text.encode())
        return self.add_channel(topic.topic, sid, {
            'offered_qos_profiles': qos,
            'topic_type_hash': topic.type_description_hash,
        }, topic.serialization_format)

    def write(self, channel_id: int, t_ns: int, data: bytes | memoryview) -> bool:
        """Add one message (log and publish time ``t_ns``); return True when a chunk is full."""
        self._writer.add_message(channel_id, t_ns, data, t_ns)
        self._pending_bytes += len(data) + MESSAGE_OVERHEAD
        return self._pending_bytes >= CHUNK_SIZE

    # -- durability ---------------------------------------------------------------------------
    def flush(self) -> None:
        """Close the pending chunk (if it holds messages) and hand it to the kernel."""
        try:
            self._writer.flush()
            if self.fsync:
                os.fsync(self._stream.fileno())
        except OSError as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None
        self._pending_bytes = 0
        self._durable_end = self._stream.tell()

    def close(self, information: dict[str, Any]) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record, summary and footer."""
        self.flush()
        try:
            self._writer.add_metadata('rosbag2', rosbag2_metadata_record(information))
            self._writer.finish()
            self._stream.flush()
            if self.fsync:
                os.fsync(self._stream.fileno())
            self._stream.close()
        except OSError as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None
        self._open = False

    def abandon(self) -> None:
        """Stop writing: close the file and cut it back to the end of the last flush."""
        if not self._open:
            return
        self._open = False
        try:
            self._stream.close()  # may try (and fail) to write what is still buffered
        except OSError:
            pass
        try:
            os.truncate(self.path, self._durable_end)
        except OSError:
            pass  # the file stays longer; recovery drops the incomplete tail


# ------------------------------------------------------------------------------------------------
# recovery
# ------------------------------------------------------------------------------------------------
@dataclass
class McapScan:
    """What a sequential read of an MCAP file found before it ended or broke."""

    path: Path
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    good_end: int = 0
    size: int = 0
    complete: bool = False

    @property
    def dropped_bytes(self) -> int:
        """Return bytes after the last complete record (a chunk cut by a crash)."""
        return 0 if self.complete else max(0, self.size - self.good_end)


def _decompress(chunk: Chunk) -> bytes:
    # The mcap library decompresses chunks only inside StreamReader/breakup_chunk, which do not
    # notice a chunk whose data was cut short (the file ends inside it); so we read chunks as
    # records (emit_chunks) and check length and CRC here, before trusting a single record.
    if chunk.compression == '':
        data = chunk.data
    elif chunk.compression == 'zstd':
        import zstandard
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == 'lz4':
        import lz4.frame
        data = lz4.frame.decompress(chunk.data)
    else:
        raise ValueError(f'unsupported chunk compression {chunk.compression!r}')
    if len(data) != chunk.uncompressed_size:
        raise ValueError('chunk cut short')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('chunk CRC mismatch')
    return data


def _chunk_records(chunk: Chunk) -> list[Any]:
    """Return the records of a whole chunk (all or nothing)."""
    out: list[Any] = []
    reader = StreamReader(io.BytesIO(_decompress(chunk)), skip_magic=True)
    try:
        for record in reader.records:
            out.append(record)
    except McapError as err:
        if type(err).__name__ != 'EndOfFile':
            raise
    return out


_READ_ERRORS = (McapError, ValueError, EOFError, UnicodeDecodeError, OverflowError,
                MemoryError, KeyError, IndexError, struct.error)


def _iter_records(stream: BinaryIO, size: int) -> Iterator[tuple[list[Any], int]]:
    """Yield (records, end offset) per outer record, a chunk's records together."""
    reader = StreamReader(stream, emit_chunks=True, record_size_limit=max(size, 1))
    for record in reader.records:
        inner = _chunk_records(record) if isinstance(record, Chunk) else [record]
        yield inner, stream.tell()


def scan_mcap(path: Path,
              on_message: Callable[[Message, McapScan], None] | None = None) -> McapScan:
    """
    Read ``path`` in file order up to its first cut or corrupt record.

    Schemas and channels are collected as they come; each message of a known channel goes to
    ``on_message(message, scan)`` in file order. Raises BagWriterError only when the file
    cannot be read or does not even hold a whole MCAP header.
    """
    scan = McapScan(path)
    try:
        stream = open(path, 'rb')  # noqa: SIM115 - closed below
    except OSError as err:
        raise storage_error('read', path, err) from None
    with stream:
        scan.size = os.fstat(stream.fileno()).st_size
        records = _iter_records(stream, scan.size)
        while True:
            try:
                inner, end = next(records)
            except StopIteration:
                break
            except _READ_ERRORS as err:
                if type(err).__name__ == 'InvalidMagic':
                    raise BagWriterError(f'{path} is not an MCAP file') from None
                break  # the file ends inside this record, or it is damaged: stop here
            for rec in inner:
                if isinstance(rec, Header):
                    scan.header = rec
                elif isinstance(rec, Schema):
                    scan.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    scan.channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if on_message is not None and rec.channel_id in scan.channels:
                        on_message(rec, scan)
                elif isinstance(rec, Footer):
                    scan.complete = True
            scan.good_end = end
    if scan.header is None:
        raise BagWriterError(f'{path} has no complete MCAP header record')
    return scan


def channel_topic(channel: Channel, schemas: dict[int, Schema], cid: int) -> BagTopic:
    """Return the bag topic a channel record describes."""
    schema = schemas.get(channel.schema_id)
    try:
        qos = tuple(parse_qos(channel.metadata.get('offered_qos_profiles', '')))
    except (BagWriterError, ValueError, TypeError):
        qos = ()
    return BagTopic(cid, channel.topic, schema.name if schema else '', qos,
                    channel.metadata.get('topic_type_hash', ''), channel.message_encoding)


def summary_of_complete(path: Path) -> tuple[list[BagTopic], FileStats] | None:
    """Return topics and counts from the summary of a complete file, or None if it has none."""
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except (OSError, *_READ_ERRORS):
        return None
    if summary is None or summary.statistics is None:
        return None
    stats = FileStats(path)
    topics = []
    for cid, ch in sorted(summary.channels.items()):
        topics.append(channel_topic(ch, summary.schemas, cid))
        n = summary.statistics.channel_message_counts.get(cid, 0)
        if n:
            stats.counts[ch.topic] = stats.counts.get(ch.topic, 0) + n
    if stats.counts:
        stats.start_ns = summary.statistics.message_start_time
        stats.end_ns = summary.statistics.message_end_time
    return topics, stats


class _Rewriter:
    """Copies schemas, channels and messages met in a scan into a new McapFile."""

    def __init__(self, out: McapFile, type_hash: Callable[[str], str] | None) -> None:
        self.out = out
        self.type_hash = type_hash
        self.channels: dict[int, int] = {}
        self.schemas: dict[int, int] = {}
        self.topics: dict[int, BagTopic] = {}
        self.stats = FileStats(out.path)

    def channel(self, ch: Channel, scan: McapScan) -> int:
        if ch.id not in self.channels:
            schema = scan.schemas.get(ch.schema_id)
            if schema is not None and schema.id not in self.schemas:
                self.schemas[schema.id] = self.out.add_schema(
                    schema.name, schema.encoding, schema.data)
            metadata = dict(ch.metadata)
            if not metadata.get('topic_type_hash') and schema is not None and self.type_hash:
                metadata['topic_type_hash'] = self.type_hash(schema.name)  # older writers
            cid = self.out.add_channel(ch.topic, self.schemas.get(ch.schema_id, 0),
                                       metadata, ch.message_encoding)
            ch = Channel(ch.id, ch.topic, ch.message_encoding, metadata, ch.schema_id)
            self.channels[ch.id] = cid
            self.topics[cid] = channel_topic(ch, scan.schemas, cid)
        return self.channels[ch.id]

    def message(self, msg: Message, scan: McapScan) -> None:
        ch = scan.channels[msg.channel_id]
        if self.out.write(self.channel(ch, scan), msg.log_time, msg.data):
            self.out.flush()
        self.stats.add(ch.topic, msg.log_time)


def recover_mcap(
    src: Path,
    dst: Path,
    information: Callable[[list[BagTopic], FileStats], dict[str, Any]],
    type_hash: Callable[[str], str] | None = None,
) -> tuple[list[BagTopic], FileStats, McapScan]:
    """
    Write the readable prefix of ``src`` as a complete MCAP file ``dst`` (which must not exist).

    Every whole chunk is kept, the records after the first broken one are dropped.
    ``information(topics, stats)`` returns the metadata mapping for the ``rosbag2`` record;
    ``type_hash(msgtype)`` fills in the ``topic_type_hash`` of channels written without one.
    On failure ``dst`` is removed and BagWriterError raised; ``src`` is never modified.
    """
    out = McapFile(dst)
    rewriter = _Rewriter(out, type_hash)
    try:
        scan = scan_mcap(src, rewriter.message)
        for ch in scan.channels.values():  # topics that never had a message survive too
            rewriter.channel(ch, scan)
        topics = [rewriter.topics[k] for k in sorted(rewriter.topics)]
        out.close(information(topics, rewriter.stats))
    except BaseException:
        out.abandon()
        dst.unlink(missing_ok=True)
        raise
    return topics, rewriter.stats, scan
