"""Checks of an MCAP bag file with Foxglove's ``mcap`` reader: the layout rosbag2 readers need."""

from __future__ import annotations

from pathlib import Path
import struct
from typing import Any

from ruamel.yaml import YAML


def mcap_summary(path: Path) -> tuple[Any, Any]:
    """Return (header, summary) of an MCAP file (the summary must be there)."""
    import mcap.reader as mcap_reader
    with open(path, 'rb') as f:
        reader = mcap_reader.make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert summary is not None, f'{path} has no summary section'
    return header, summary


def assert_chunks_hold_messages(path: Path) -> Any:
    """
    Assert what mcap C++ 1.3.0 (older Jazzy) needs to play a bag in time order.

    Every chunk index has message index entries (no chunk without messages), and the first
    chunk holds the earliest message. Returns the summary.
    """
    _, summary = mcap_summary(path)
    chunks = summary.chunk_indexes
    assert chunks, f'{path}: no chunk indexes'
    for k, ci in enumerate(chunks):
        assert ci.message_index_offsets, f'{path}: chunk {k} of {len(chunks)} has no messages'
    first = min(chunks, key=lambda ci: ci.chunk_start_offset)
    assert first.message_start_time == summary.statistics.message_start_time, (
        f'{path}: the first chunk does not hold the earliest message')
    assert sum(summary.statistics.channel_message_counts.values()) == (
        summary.statistics.message_count)
    return summary


def assert_rosbag2_layout(path: Path) -> Any:
    """Assert the records and metadata rosbag2_storage_mcap (Jazzy) writes; return summary."""
    import mcap.reader as mcap_reader
    header, summary = mcap_summary(path)
    assert header.profile == 'ros2'
    assert summary.statistics is not None and summary.chunk_indexes
    for ci in summary.chunk_indexes:
        assert ci.compression == '', 'rosbag2 writes uncompressed chunks by default'
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg' and schema.data
    for ch in summary.channels.values():
        assert ch.message_encoding == 'cdr'
        assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}, ch.metadata
        assert ch.metadata['topic_type_hash'].startswith('RIHS01_'), ch.metadata
        assert isinstance(YAML(typ='safe').load(ch.metadata['offered_qos_profiles']), list)
    with open(path, 'rb') as f:
        reader = mcap_reader.make_reader(f)
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    assert len(records) == 1, 'one rosbag2 metadata record'
    meta = records[0].metadata
    assert meta['ROS_DISTRO'] == 'jazzy'
    info = YAML(typ='safe').load(meta['serialized_metadata'])
    assert info['ros_distro'] == 'jazzy' and info['version'] == 9
    assert info['message_count'] == summary.statistics.message_count
    assert summary.metadata_indexes and summary.metadata_indexes[0].name == 'rosbag2'
    data = path.read_bytes()
    opcode, _, summary_start, summary_offset_start = struct.unpack_from(
        '<BQQQ', data, len(data) - 37)
    assert opcode == 0x02 and summary_start and summary_offset_start, 'no summary offsets'
    return summary
