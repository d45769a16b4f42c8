"""BagWriter: rosbag2's layout, offered QoS, refusal of existing paths, SIGKILL and full disk."""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from mcap_checks import assert_chunks_hold_messages, assert_rosbag2_layout
import pytest
from quad_msgs_util.bag.bag_writer import (
    BagDiskFullError,
    BagWriter,
    BagWriterError,
    jazzy_typestore,
    offered_qos,
    recover,
    recoverable_counts,
)
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from ruamel.yaml import YAML

PKG_ROOT = Path(__file__).resolve().parents[2] / 'quad_msgs_util'  # source tree
TS = jazzy_typestore()


def _uint32(i: int) -> bytes:
    """CDR of std_msgs/UInt32 with value i."""
    return b'\x00\x01\x00\x00' + i.to_bytes(4, 'little')


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(PKG_ROOT), env.get('PYTHONPATH', '')])
    return env


def _write_simple(path: Path, storage: str, n: int = 100) -> None:
    with BagWriter(path, storage) as w:
        a = w.add_topic('/a', 'std_msgs/msg/UInt32', [offered_qos()])
        w.add_topic('/b', 'std_msgs/UInt32',
                    [offered_qos('best_effort', 'transient_local', 'keep_last', 5)])
        for i in range(n):
            w.write(a, 1_000 + i, _uint32(i))
            w.write('/b', 1_000 + i, _uint32(2 * i))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_roundtrip_anyreader(tmp_path: Path, storage: str) -> None:
    bag = tmp_path / 'bag'
    _write_simple(bag, storage)
    files = sorted(p.name for p in bag.iterdir())
    assert files == sorted(['metadata.yaml', f'bag.{"mcap" if storage == "mcap" else "db3"}'])
    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    meta = meta['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == storage
    assert meta['message_count'] == 200
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    qos_b = topics['/b']['topic_metadata']['offered_qos_profiles']
    assert qos_b[0]['reliability'] == 'best_effort'
    assert topics['/a']['topic_metadata']['type_description_hash'] == TS.hash_rihs01(
        'std_msgs/msg/UInt32')
    with AnyReader([bag]) as r:
        conns = {c.topic: c for c in r.connections}
        assert conns['/a'].ext.offered_qos_profiles[0].reliability == QosReliability.RELIABLE
        qb = conns['/b'].ext.offered_qos_profiles[0]
        assert qb.reliability == QosReliability.BEST_EFFORT
        assert qb.durability == QosDurability.TRANSIENT_LOCAL
        assert qb.depth == 5
        got: dict[str, list[int]] = {'/a': [], '/b': []}
        for c, _, raw in r.messages():
            got[c.topic].append(r.deserialize(raw, c.msgtype).data)
    assert got['/a'] == list(range(100))
    assert got['/b'] == [2 * i for i in range(100)]


def test_mcap_independent_reader(tmp_path: Path) -> None:
    import mcap.reader as mcap_reader
    bag = tmp_path / 'bag'
    _write_simple(bag, 'mcap')
    with open(bag / 'bag.mcap', 'rb') as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 200
        chans = {c.topic: c for c in summary.channels.values()}
        qos_b = YAML(typ='safe').load(chans['/b'].metadata['offered_qos_profiles'])
        assert qos_b[0]['reliability'] == 'best_effort'
        assert qos_b[0]['durability'] == 'transient_local'
        qos_a = YAML(typ='safe').load(chans['/a'].metadata['offered_qos_profiles'])
        assert qos_a[0]['reliability'] == 'reliable'
        schema = summary.schemas[chans['/a'].schema_id]
        assert schema.name == 'std_msgs/msg/UInt32' and schema.encoding == 'ros2msg'
        assert reader.get_header().profile == 'ros2'
        values = [int.from_bytes(m.data[4:8], 'little')
                  for _, ch, m in reader.iter_messages(topics=['/a'])]
    assert values == list(range(100))


def test_no_chunk_without_messages(tmp_path: Path) -> None:
    """Flush periods without messages and topics that never publish leave no empty chunk."""
    bag = tmp_path / 'bag'
    with BagWriter(bag, flush_period=0.001) as w:
        a = w.add_topic('/a', 'std_msgs/msg/UInt32', [offered_qos()])
        w.add_topic('/never', 'sensor_msgs/msg/Imu', [offered_qos()])
        for _ in range(3):  # flush periods before the first message
            time.sleep(0.002)
            w.flush_if_due()
        w.flush()
        for i in range(30):
            w.write(a, 5_000 + i, _uint32(i))
            if i % 10 == 9:
                time.sleep(0.002)
                w.flush_if_due()
                w.add_topic(f'/late{i}', 'std_msgs/msg/UInt32', [offered_qos()])
                w.flush()  # a flush with only a new channel pending
    summary = assert_chunks_hold_messages(bag / 'bag.mcap')
    assert len(summary.chunk_indexes) >= 3
    assert {c.topic for c in summary.channels.values()} >= {'/a', '/never', '/late29'}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_metadata_as_jazzy_rosbag2_writes_it(tmp_path: Path, storage: str) -> None:
    bag = tmp_path / 'bag'
    _write_simple(bag, storage)
    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['ros_distro'] == 'jazzy'
    if storage == 'mcap':
        summary = assert_rosbag2_layout(bag / 'bag.mcap')
        hashes = {c.topic: c.metadata['topic_type_hash'] for c in summary.channels.values()}
        assert hashes == {'/a': TS.hash_rihs01('std_msgs/msg/UInt32'),
                          '/b': TS.hash_rihs01('std_msgs/msg/UInt32')}
        assert len(summary.schemas) == 1  # one schema per type, as rosbag2
        return
    import sqlite3
    conn = sqlite3.connect(bag / 'bag.db3')
    try:
        assert conn.execute('SELECT schema_version, ros_distro FROM schema').fetchall() == [
            (4, 'jazzy')]
        (stored,), = conn.execute('SELECT metadata FROM metadata').fetchall()
        assert YAML(typ='safe').load(stored)['ros_distro'] == 'jazzy'
        defs = conn.execute('SELECT topic_type, encoding, type_description_hash '
                            'FROM message_definitions').fetchall()
        assert defs == [('std_msgs/msg/UInt32', 'ros2msg',
                         TS.hash_rihs01('std_msgs/msg/UInt32'))]
    finally:
        conn.close()


@pytest.mark.parametrize('existing', ['dir', 'file'])
def test_existing_path_refused(tmp_path: Path, existing: str) -> None:
    out = tmp_path / 'bag'
    if existing == 'dir':
        out.mkdir()
    else:
        out.write_text('x')
    with pytest.raises(BagWriterError) as err:
        BagWriter(out)
    assert 'exists' in str(err.value) and '\n' not in str(err.value)
    assert (out.is_dir() and not any(out.iterdir())) or out.read_text() == 'x'


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(BagWriterError):
        BagWriter(tmp_path / 'b', 'rosbag1')
    with pytest.raises(BagWriterError):
        offered_qos('sometimes')
    with BagWriter(tmp_path / 'c') as w:
        with pytest.raises(BagWriterError):
            w.add_topic('/x', 'no_pkg/msg/Nope')
        w.add_topic('/x', 'std_msgs/msg/UInt32')
        with pytest.raises(BagWriterError):
            w.add_topic('/x', 'std_msgs/msg/UInt32')


CHILD = r"""
import sys, time
from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
w = BagWriter(sys.argv[1], sys.argv[2])
conns = [w.add_topic(f'/t{k}', 'std_msgs/msg/UInt32', [offered_qos()]) for k in range(3)]
w.add_topic('/silent', 'std_msgs/msg/UInt32', [offered_qos('best_effort')])
t0 = time.monotonic()
i = 0
while True:
    for c in conns:
        w.write(c, 1_000_000_000 + i * 1_000_000,
                b'\x00\x01\x00\x00' + i.to_bytes(4, 'little'))
    if i % 20 == 0:
        print(i, flush=True)
    i += 1
    d = t0 + i * 0.001 - time.monotonic()
    if d > 0:
        time.sleep(d)
"""


def _run_and_kill(tmp_path: Path, storage: str, run_s: float) -> tuple[Path, int]:
    """Start a writer subprocess, SIGKILL it; return the bag and the last safe index."""
    script = tmp_path / 'child.py'
    script.write_text(CHILD)
    bag = tmp_path / f'killed_{storage}'
    proc = subprocess.Popen([sys.executable, str(script), str(bag), storage],
                            stdout=subprocess.PIPE, text=True, env=_env())
    log: list[tuple[float, int]] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            log.append((time.monotonic(), int(line)))
    th = threading.Thread(target=read, daemon=True)
    th.start()
    deadline = time.monotonic() + 30
    while (not log or log[-1][0] - log[0][0] < run_s) and time.monotonic() < deadline:
        time.sleep(0.05)
    t_kill = time.monotonic()
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    th.join(5)
    assert proc.returncode == -signal.SIGKILL
    safe = [i for t, i in log if t <= t_kill - 1.0]
    assert safe, 'writer produced nothing a second before the kill'
    return bag, safe[-1]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_then_recover(tmp_path: Path, storage: str) -> None:
    bag, safe = _run_and_kill(tmp_path, storage, 2.5)
    assert not (bag / 'metadata.yaml').exists()
    rep = recover(bag)
    assert (bag / 'metadata.yaml').exists()
    with AnyReader([bag]) as r:
        got: dict[str, list[int]] = {}
        for c, t, raw in r.messages():
            got.setdefault(c.topic, []).append(int.from_bytes(raw[4:8], 'little'))
        topics = {c.topic for c in r.connections}
    assert '/silent' in topics  # a topic without messages survives too
    for k in range(3):
        ids = got[f'/t{k}']
        assert ids == list(range(len(ids))), 'recovered data must be a gap-free prefix'
        assert ids[-1] >= safe, f'lost data older than 1 s: last {ids[-1]} < {safe}'
    assert rep.message_count == sum(len(v) for v in got.values())
    if storage == 'mcap':
        import mcap.reader as mcap_reader
        with open(next(bag.glob('*.mcap')), 'rb') as f:
            reader = mcap_reader.make_reader(f)
            assert reader.get_summary().statistics.message_count == rep.message_count
            assert sum(1 for _ in reader.iter_messages()) == rep.message_count
        assert_chunks_hold_messages(next(bag.glob('*.mcap')))
        assert_rosbag2_layout(next(bag.glob('*.mcap')))
    # a second recover refuses (the bag is complete now) unless forced
    with pytest.raises(BagWriterError):
        recover(bag)
    assert recover(bag, force=True).message_count == rep.message_count


def test_recover_mcap_cut_anywhere(tmp_path: Path) -> None:
    """Cut a killed writer's MCAP at many offsets: recovery always yields a readable prefix."""
    src = tmp_path / 'src'
    w = BagWriter(src, 'mcap', flush_period=1e9)
    conn = w.add_topic('/a', 'std_msgs/msg/UInt32', [offered_qos()])
    for i in range(600):
        w.write(conn, 10_000 + i, _uint32(i))
        if i % 100 == 99:
            w.flush()
    data = (src / 'src.mcap').read_bytes()  # as a SIGKILL would leave it: no summary
    w.close()
    full = (src / 'src.mcap').read_bytes()
    assert full.startswith(data) and len(full) > len(data)
    cuts = sorted({len(data), len(data) - 1, len(data) - 20, *range(60, len(data), 397)})
    best = 0
    for cut in cuts:
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / f'cut{cut}.mcap').write_bytes(data[:cut])
        try:
            rep = recover(bag)
        except BagWriterError as err:
            assert cut < 100, f'cut {cut}: {err}'
            continue
        with AnyReader([bag]) as r:
            ids = [int.from_bytes(raw[4:8], 'little') for _, _, raw in r.messages()]
        assert ids == list(range(len(ids))) and rep.message_count == len(ids)
        best = max(best, len(ids))
    assert best == 600


def test_recover_cli(tmp_path: Path) -> None:
    bag, _ = _run_and_kill(tmp_path, 'mcap', 1.2)
    cmd = [sys.executable, '-m', 'quad_msgs_util.cli.record', '--recover', str(bag)]
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=60)
    assert res.returncode == 0, res.stderr
    assert 'recovered' in res.stdout and '/t0' in res.stdout
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=60)
    assert res.returncode == 1
    assert 'Traceback' not in res.stderr and len(res.stderr.strip().splitlines()) == 1
    shutil.rmtree(bag)
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=60)
    assert res.returncode == 1 and 'does not exist' in res.stderr


# -- a full disk --------------------------------------------------------------------------------
def _fill(bag: Path, storage: str, payload: int) -> tuple[BagWriter, BagWriterError, int]:
    """Write 8 KiB messages on two topics until the disk is full; return writer, error, n."""
    w = BagWriter(bag, storage, flush_period=1e9)
    conns = [w.add_topic(t, 'std_msgs/msg/UInt8MultiArray', [offered_qos()])
             for t in ('/big', '/other')]
    w.add_topic('/silent', 'std_msgs/msg/UInt32', [offered_qos()])
    pad = bytes(payload)
    for i in range(10_000):
        try:
            # UInt8MultiArray: empty layout (dim length 0, data_offset 0), data of i then pad
            data = (b'\x00\x01\x00\x00' + b'\x00' * 8 + (4 + len(pad)).to_bytes(4, 'little')
                    + i.to_bytes(4, 'little') + pad)
            w.write(conns[i % 2], 1_000_000 + i, data)
            if i % 25 == 24 and storage == 'sqlite3':
                w.flush()
        except BagWriterError as err:
            return w, err, i
    raise AssertionError('the disk never filled up')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_full_disk_exact_counts_and_recovery_elsewhere(tmp_path: Path, storage: str) -> None:
    from small_disk import small_disk

    with small_disk(tmp_path / 'disk', 2048) as disk:
        bag = disk / 'bag'
        w, err, attempted = _fill(bag, storage, 8192)
        assert isinstance(err, BagDiskFullError), err
        assert '\n' not in str(err) and str(bag) in str(err)
        written = w.written_counts
        assert 0 < sum(written.values()) < attempted
        with pytest.raises(BagWriterError):  # stopped: no more writes
            w.write('/big', 1, b'\x00\x01\x00\x00')
        assert w.close() == written  # closing a failed writer writes nothing and says so
        assert not (bag / 'metadata.yaml').exists()
        assert recoverable_counts(bag) == {t: n for t, n in written.items() if n}
        before = {p.name: p.read_bytes() for p in bag.iterdir()}
        if storage == 'mcap':
            # in place needs room for a copy: refused in one line, the bag untouched
            with pytest.raises(BagDiskFullError) as full:
                recover(bag)
            assert '\n' not in str(full.value)
            assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
        out = tmp_path / 'recovered'
        rep = recover(bag, output=out)
        assert rep.path == out and rep.counts == {t: n for t, n in written.items() if n}
    with AnyReader([out]) as r:
        assert {c.topic for c in r.connections} == {'/big', '/other', '/silent'}
        ids = [int.from_bytes(raw[16:20], 'little') for _, _, raw in r.messages()]
    assert ids == list(range(sum(written.values())))  # a gap-free prefix
    if storage == 'mcap':
        assert_chunks_hold_messages(out / 'bag.mcap')
        assert_rosbag2_layout(out / 'bag.mcap')


def test_recover_elsewhere_brings_a_bag_of_another_writer_to_rosbag2s_layout(
        tmp_path: Path) -> None:
    """A bag rosbags wrote (ros_distro rosbags, no topic_type_hash) comes out as ours do."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    src = tmp_path / 'theirs'
    with Writer(src, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/a', 'std_msgs/msg/UInt32', typestore=TS)
        for i in range(50):
            writer.write(conn, 1_000 + i, _uint32(i))
    rep = recover(src, output=tmp_path / 'ours')
    assert rep.counts == {'/a': 50}
    summary = assert_rosbag2_layout(tmp_path / 'ours' / 'theirs.mcap')
    assert_chunks_hold_messages(tmp_path / 'ours' / 'theirs.mcap')
    (ch,) = summary.channels.values()
    assert ch.metadata['topic_type_hash'] == TS.hash_rihs01('std_msgs/msg/UInt32')
    meta = YAML(typ='safe').load((tmp_path / 'ours' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['ros_distro'] == 'jazzy'
    with AnyReader([tmp_path / 'ours']) as r:
        assert [int.from_bytes(raw[4:8], 'little') for _, _, raw in r.messages()] == list(
            range(50))


def test_interrupted_recovery_leaves_no_partial_copy(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C (or a failure) in the middle of a rewrite: the bag as it was, nothing half-made."""
    from quad_msgs_util.bag import mcap_storage

    src = tmp_path / 'src'
    w = BagWriter(src, 'mcap', flush_period=1e9)
    conn = w.add_topic('/a', 'std_msgs/msg/UInt32', [offered_qos()])
    for i in range(300):
        w.write(conn, 10_000 + i, _uint32(i))
    w.flush()  # then "killed": no summary, no metadata.yaml
    before = (src / 'src.mcap').read_bytes()
    real_write = mcap_storage.McapFile.write
    calls = []

    def interrupted(self: Any, *args: Any) -> bool:
        calls.append(1)
        if len(calls) == 100:
            raise KeyboardInterrupt
        return real_write(self, *args)
    monkeypatch.setattr(mcap_storage.McapFile, 'write', interrupted)
    with pytest.raises(KeyboardInterrupt):
        recover(src)
    assert sorted(p.name for p in src.iterdir()) == ['src.mcap']
    assert (src / 'src.mcap').read_bytes() == before
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        recover(src, output=tmp_path / 'out')
    assert not (tmp_path / 'out').exists()
    monkeypatch.undo()
    assert recover(src).counts == {'/a': 300}
