"""
sqlite3 storage file of a rosbag2 bag, written and recovered with Python's ``sqlite3``.

The tables are rosbag2_storage_sqlite3's (schema version 4, Jazzy): ``schema`` (with
``ros_distro``), ``metadata`` (the serialized metadata.yaml mapping, written at close),
``topics`` (with offered QoS and type hash), ``message_definitions`` and ``messages``.
One transaction runs between flushes, so a SIGKILL loses only what came after the last
:meth:`Sqlite3File.flush`; sqlite rolls the unfinished transaction back on the next open.
We write the file ourselves instead of through rosbags' ``Sqlite3Writer``, which hard-codes
``ros_distro`` as ``rosbags`` and can only be committed through its internals.
"""

from __future__ import annotations

from pathlib import Path
import sqlite3
from typing import Any

from quad_msgs_util.bag.rosbag2_format import (
    BAG_VERSION,
    BagTopic,
    BagWriterError,
    FileStats,
    parse_qos,
    ROS_DISTRO,
    storage_error,
    yaml_dump,
)
from quad_msgs_util.bag.rosbags_compat import MessageDefinition

SCHEMA_VERSION = 4
_DDL = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                      metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                    type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                 encoding TEXT NOT NULL,
                                 encoded_message_definition TEXT NOT NULL,
                                 type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                      timestamp INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""


class Sqlite3File:
    """One rosbag2 sqlite3 database being written."""

    def __init__(self, path: Path, *, fsync: bool = False) -> None:
        """Create ``path`` (it must not exist) with rosbag2's tables."""
        self.path = path
        try:
            with open(path, 'xb'):
                pass
            self._conn = sqlite3.connect(f'file:{path}', uri=True, isolation_level=None)
            self._conn.execute(f'PRAGMA synchronous = {"FULL" if fsync else "OFF"}')
            self._conn.executescript(f'BEGIN; {_DDL} COMMIT;')
            self._conn.execute('INSERT INTO schema(schema_version, ros_distro) VALUES(?, ?)',
                               (SCHEMA_VERSION, ROS_DISTRO))
            self._conn.execute('BEGIN')
            self._types: set[str] = set()
        except (OSError, sqlite3.Error) as err:
            raise storage_error('create', path, err) from None
        self._in_transaction = True
        self._open = True

    def add_topic(self, topic: BagTopic, definition: MessageDefinition, qos: str) -> int:
        """Insert the topic row (and the type's definition once); return the topic id."""
        try:
            if definition.msgtype not in self._types:
                self._conn.execute(
                    'INSERT INTO message_definitions(topic_type, encoding, '
                    'encoded_message_definition, type_description_hash) VALUES(?, ?, ?, ?)',
                    (definition.msgtype, definition.encoding, definition.text,
                     definition.rihs01))
                self._types.add(definition.msgtype)
            self._conn.execute('INSERT INTO topics VALUES(?, ?, ?, ?, ?, ?)', (
                topic.id, topic.topic, topic.msgtype, topic.serialization_format, qos,
                topic.type_description_hash))
        except sqlite3.Error as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None
        return topic.id

    def write(self, topic_id: int, t_ns: int, data: bytes | memoryview) -> bool:
        """Insert one message; never asks for an early flush (returns False)."""
        try:
            self._conn.execute('INSERT INTO messages(topic_id, timestamp, data) VALUES(?, ?, ?)',
                               (topic_id, t_ns, data))
        except sqlite3.Error as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None
        return False

    def flush(self) -> None:
        """Commit what was written since the last flush and open the next transaction."""
        try:
            self._conn.execute('COMMIT')
            self._conn.execute('BEGIN')
        except sqlite3.Error as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None

    def close(self, information: dict[str, Any]) -> None:
        """Store the serialized metadata (as rosbag2 does at close) and commit."""
        try:
            self._conn.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                               (BAG_VERSION, yaml_dump(information)))
            self._conn.execute('COMMIT')
            self._conn.close()
        except sqlite3.Error as err:
            self.abandon()
            raise storage_error('write', self.path, err) from None
        self._open = False

    def abandon(self) -> None:
        """Stop writing: roll back the open transaction (the last flush stays) and close."""
        if not self._open:
            return
        self._open = False
        try:
            self._conn.rollback()
        except sqlite3.Error:
            pass
        try:
            self._conn.close()
        except sqlite3.Error:
            pass


# ------------------------------------------------------------------------------------------------
# recovery
# ------------------------------------------------------------------------------------------------
def scan_sqlite3(path: Path) -> tuple[list[BagTopic], FileStats, bool]:
    """
    Open (rolling back an unfinished transaction) and summarise a rosbag2 sqlite3 file.

    Returns topics, per-topic counts and whether a hot journal was rolled back.
    """
    journal = path.with_name(path.name + '-journal')
    rolled_back = journal.exists() and journal.stat().st_size > 0
    stats = FileStats(path)
    topics: list[BagTopic] = []
    try:
        conn = sqlite3.connect(f'file:{path}', uri=True)
        try:
            ok = conn.execute('PRAGMA quick_check').fetchone()[0]
            if ok != 'ok':
                raise BagWriterError(f'{path} is corrupt (sqlite3 quick_check failed)')
            cols = {r[1] for r in conn.execute('PRAGMA table_info(topics)')}
            if not cols:
                raise BagWriterError(f'{path} has no topics table (nothing was committed)')
            qos_col = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            hash_col = 'type_description_hash' if 'type_description_hash' in cols else "''"
            names: dict[int, str] = {}
            for tid, name, typ, fmt, qos, thash in conn.execute(
                    f'SELECT id, name, type, serialization_format, {qos_col}, {hash_col} '
                    'FROM topics ORDER BY id'):
                try:
                    profiles = tuple(parse_qos(qos or ''))
                except BagWriterError:
                    profiles = ()
                topics.append(BagTopic(tid, name, typ, profiles, thash or '', fmt))
                names[tid] = name
            for tid, n, tmin, tmax in conn.execute(
                    'SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) '
                    'FROM messages GROUP BY topic_id'):
                if tid in names:
                    stats.add(names[tid], tmin, n)
                    stats.add(names[tid], tmax, 0)
        finally:
            conn.close()
    except sqlite3.Error as err:
        raise storage_error('read', path, err) from None
    return topics, stats, rolled_back


def copy_sqlite3(src: Path, dst: Path) -> None:
    """Copy a (rolled back) database to ``dst`` with sqlite's backup API; dst is new."""
    try:
        with open(dst, 'xb'):
            pass
        source = sqlite3.connect(f'file:{src}?mode=ro', uri=True)
        try:
            target = sqlite3.connect(f'file:{dst}', uri=True)
            try:
                source.backup(target)
            finally:
                target.close()
        finally:
            source.close()
    except (OSError, sqlite3.Error) as err:
        dst.unlink(missing_ok=True)
        raise storage_error('write', dst, err) from None


def store_metadata(path: Path, information: dict[str, Any]) -> None:
    """Insert the serialized metadata row rosbag2 keeps in the database, if it is missing."""
    try:
        conn = sqlite3.connect(f'file:{path}', uri=True)
        try:
            tables = {r[0] for r in conn.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
            if 'metadata' in tables and not conn.execute(
                    'SELECT COUNT(*) FROM metadata').fetchone()[0]:
                conn.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                             (BAG_VERSION, yaml_dump(information)))
                conn.commit()
        finally:
            conn.close()
    except sqlite3.Error as err:
        raise storage_error('write', path, err) from None
