"""
Decode many CDR messages of one type into numpy columns, vectorised where the layout allows.

Messages of a topic usually share one byte layout (same frame_id length, same joint names,
same sequence lengths). For such a group the byte offset of every numeric field is the same in
each message, so a field is one strided numpy view over all messages at once. The layout is
worked out from the first message of each group with the typestore's field definitions and
checked on every message (length prefixes and string contents must be identical; only
``frame_id``/``child_frame_id`` contents may differ). Groups that fail the check, big-endian
data and unsupported field types fall back to rosbags' per-message deserializer.

Columns are keyed by dotted paths: ``header.stamp.sec``, ``vector.x``, ``velocity.2``,
``name.0``, ``points.0.positions.1``.

The CDR rules themselves (encapsulation, alignment, length prefixes) are those of
:mod:`quad_msgs_util.cdr_bytes`, shared with the nodes' codec.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
from quad_msgs_util.cdr_bytes import align, byte_order, CdrError, read_uint32
from rosbags.interfaces import Nodetype

PRIMITIVES: dict[str, str] = {
    'bool': 'u1', 'byte': 'u1', 'char': 'u1', 'octet': 'u1', 'uint8': 'u1', 'int8': 'i1',
    'uint16': '<u2', 'int16': '<i2', 'uint32': '<u4', 'int32': '<i4', 'uint64': '<u8',
    'int64': '<i8', 'float32': '<f4', 'float64': '<f8',
}
FREE_STRINGS = ('frame_id', 'child_frame_id')


@dataclass
class Layout:
    """Byte layout of one message: numeric leaves, string leaves and structural bytes."""

    size: int
    numeric: list[tuple[str, int, str]] = field(default_factory=list)
    strings: dict[str, str] = field(default_factory=dict)
    structural: list[int] = field(default_factory=list)


class _Unsupported(Exception):
    pass


def _wanted(path: str, wanted: Sequence[str] | None) -> bool:
    if wanted is None:
        return True
    return any(path == w or path.startswith(w + '.') or w.startswith(path + '.')
               for w in wanted)


def message_layout(
    raw: bytes | memoryview,
    msgtype: str,
    fielddefs: Any,
    wanted: Sequence[str] | None = None,
) -> Layout:
    """Work out the layout of the little-endian CDR message ``raw`` (raises on failure)."""
    raw = bytes(raw)
    try:
        if byte_order(raw) != '<':
            raise _Unsupported('big-endian CDR')
    except CdrError as error:
        raise _Unsupported(str(error)) from None
    lay = Layout(len(raw))

    def u32(pos: int) -> tuple[int, int]:
        """Read the aligned length prefix at ``pos``; return it and where it ends."""
        try:
            return read_uint32('<', raw, pos, msgtype)
        except CdrError:
            raise _Unsupported('past end') from None

    def base(tname: str, path: str, pos: int, leaf: str) -> int:
        if tname == 'string':
            n, start = u32(pos)
            lay.structural.extend(range(start - 4, start))
            if start + n > len(raw):
                raise _Unsupported('string past end')
            if leaf not in FREE_STRINGS:
                lay.structural.extend(range(start, start + n))
                if _wanted(path, wanted):
                    lay.strings[path] = raw[start:start + max(0, n - 1)].decode(errors='replace')
            return start + n
        if tname not in PRIMITIVES:
            raise _Unsupported(tname)
        dt = PRIMITIVES[tname]
        size = np.dtype(dt).itemsize
        pos = align(pos, size)
        if pos + size > len(raw):
            raise _Unsupported('past end')
        if _wanted(path, wanted):
            lay.numeric.append((path, pos, dt))
        return pos + size

    def node(desc: tuple[Any, Any], path: str, pos: int, leaf: str) -> int:
        kind, arg = desc
        if kind == Nodetype.BASE:
            return base(arg[0], path, pos, leaf)
        if kind == Nodetype.NAME:
            return struct(arg, path, pos)
        if kind == Nodetype.ARRAY:
            sub, count = arg
            for i in range(count):
                pos = node(sub, f'{path}.{i}', pos, leaf)
            return pos
        if kind == Nodetype.SEQUENCE:
            sub = arg[0]
            count, pos = u32(pos)
            lay.structural.extend(range(pos - 4, pos))
            if count > len(raw):
                raise _Unsupported('bad sequence length')
            for i in range(count):
                pos = node(sub, f'{path}.{i}', pos, leaf)
            return pos
        raise _Unsupported(str(kind))

    def struct(tname: str, prefix: str, pos: int) -> int:
        fields = fielddefs[tname][1]
        if not fields:  # empty message: one uint8 placeholder
            return pos + 1
        for name, desc in fields:
            path = f'{prefix}.{name}' if prefix else name
            pos = node(desc, path, pos, name)
        return pos

    end = struct(msgtype, '', 4)
    if end > len(raw) or len(raw) - end > 8:
        raise _Unsupported('layout does not cover the message')
    return lay


def get_path(msg: Any, path: str) -> Any:
    """Return the field at dotted ``path`` of a deserialized message."""
    obj = msg
    for tok in path.split('.'):
        if tok.isdigit():
            obj = obj[int(tok)]
        else:
            obj = getattr(obj, tok)
    return obj


def _flatten(obj: Any, prefix: str, out: dict[str, Any]) -> None:
    if hasattr(obj, '__dataclass_fields__'):
        for name in obj.__dataclass_fields__:
            if name == '__msgtype__':
                continue
            _flatten(getattr(obj, name), f'{prefix}.{name}' if prefix else name, out)
    elif isinstance(obj, (list, tuple, np.ndarray)):
        for i, item in enumerate(obj):
            _flatten(item, f'{prefix}.{i}', out)
    else:
        out[prefix] = obj


def decode_columns(
    raws: Sequence[bytes | memoryview],
    msgtype: str,
    typestore: Any,
    wanted: Sequence[str] | None = None,
) -> tuple[dict[str, np.ndarray], int]:
    """
    Decode ``raws`` into columns; return ``(columns, n_fallback)``.

    Numeric columns are float64 with NaN where a message lacks the path (e.g. a shorter
    sequence) and int64 for integer-only paths present in every message; string columns are
    object arrays (``None`` where missing). ``wanted`` limits the decoded paths (prefixes).
    ``n_fallback`` counts messages decoded one by one.
    """
    n = len(raws)
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=n)
    cols: dict[str, np.ndarray] = {}
    present: dict[str, np.ndarray] = {}
    fallback: list[int] = []

    def put(path: str, idx: np.ndarray, values: np.ndarray, is_str: bool = False) -> None:
        if path not in cols:
            cols[path] = (np.full(n, None, dtype=object) if is_str
                          else np.full(n, np.nan, dtype=np.float64))
            present[path] = np.zeros(n, dtype=bool)
        if not is_str and cols[path].dtype != object and values.dtype.kind in 'iub':
            if not present[path].any() and len(idx) == n:
                cols[path] = values.astype(np.int64)
                present[path][:] = True
                return
            if cols[path].dtype == np.int64:
                cols[path] = cols[path].astype(np.float64)
        cols[path][idx] = values
        present[path][idx] = True

    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        try:
            lay = message_layout(raws[idx[0]], msgtype, typestore.fielddefs, wanted)
        except (_Unsupported, KeyError, IndexError, UnicodeDecodeError):
            fallback.extend(idx.tolist())
            continue
        buf = np.frombuffer(b''.join(bytes(raws[i]) for i in idx), dtype=np.uint8)
        arr = buf.reshape(len(idx), int(length))
        check = np.asarray(sorted(set(lay.structural) | {0, 1}), dtype=np.int64)
        same = (arr[:, check] == arr[0, check]).all(axis=1)
        good = idx[same]
        fallback.extend(idx[~same].tolist())
        if not len(good):
            continue
        sub = arr[same]
        for path, off, dt in lay.numeric:
            size = np.dtype(dt).itemsize
            values = np.ascontiguousarray(sub[:, off:off + size]).view(dt).ravel()
            put(path, good, values)
        for path, value in lay.strings.items():
            put(path, good, np.full(len(good), value, dtype=object), True)

    for i in fallback:
        msg = typestore.deserialize_cdr(bytes(raws[i]), msgtype)
        flat: dict[str, Any] = {}
        _flatten(msg, '', flat)
        for path, value in flat.items():
            if not _wanted(path, wanted):
                continue
            if isinstance(value, str):
                put(path, np.array([i]), np.array([value], dtype=object), True)
            elif isinstance(value, (bool, int, float, np.number)):
                put(path, np.array([i]), np.array([float(value)]))
    return cols, len(fallback)


def paths_like(cols: Iterable[str], prefix: str) -> list[str]:
    """Return ``prefix.0``, ``prefix.1``, ... present in ``cols``, in index order."""
    out = []
    i = 0
    names = set(cols)
    while f'{prefix}.{i}' in names:
        out.append(f'{prefix}.{i}')
        i += 1
    return out
