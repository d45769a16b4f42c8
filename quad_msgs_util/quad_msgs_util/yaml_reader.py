"""
Read a YAML data file (vehicle, scenario, fuzzy system) safely, with a one-line error.

The files come from parameters that any peer on the DDS domain can set at run time, so
reading one must neither hang, nor exhaust memory, nor crash, nor echo the file back
(issue #12.3-5). Every file goes through these steps, each with its own limit:

1. ``os.stat`` before ``open``: only a regular file (a FIFO would block ``open`` itself, a
   device or ``/proc`` file has no size), at most ``max_bytes`` (default 256 KiB; the largest
   file we ship is 5 KB).
2. Opened with ``O_NONBLOCK`` and checked again on the descriptor (the path may have been
   swapped in between), then read with a cap of ``max_bytes`` + 1 bytes.
3. The YAML events are scanned before anything is built: nesting deeper than ``max_depth``
   (default 32) is refused (500 nested ``[`` used to end in RecursionError), and so is a
   document of more than ``max_nodes`` nodes (default 2,000; the paper's fuzzy file has about
   120) counted *with aliases expanded*: aliases are allowed (the paper's fuzzy file uses
   them), but an alias bomb ("billion laughs") is refused within milliseconds instead of
   expanding to gigabytes.
4. Only then is the document built, with the C parser when PyYAML has it.

With these limits the largest file that passes takes about 10-20 ms to build on this machine
and a hostile one is refused in less (quad_msgs_util/test/test_yaml_reader.py prints the times),
so setting a
file parameter at run time holds a control loop for a few periods at most, never seconds.

Messages name the file, where (line and column) and what is allowed, and never the file's
text: PyYAML's own messages quote the offending characters, so only the kind of problem is
kept, its quoted parts replaced by ``...``.
"""

from __future__ import annotations

import os
import re
import stat
from typing import Any, Optional

import yaml

MAX_BYTES = 256 * 1024
MAX_DEPTH = 32
MAX_NODES = 2_000

_Parser = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)  # libyaml when built with it
_QUOTED = re.compile(r"'(?!<)[^']*'|\"[^\"]*\"|`[^`]*`")


class YamlFileError(ValueError):
    """A YAML file that cannot be used; ``where`` and ``problem`` never quote the file."""

    def __init__(self, path: str, where: str = '<file>', problem: str = '',
                 unreadable: str = '') -> None:
        if unreadable:
            where, problem = '<file>', f'cannot be read ({unreadable})'
        super().__init__(f'{shown_path(path)}: {where}: {problem}')
        self.path = path
        self.where = where
        self.problem = problem
        self.unreadable = unreadable  # why the file itself cannot be used, or ''


class _UniqueKeyLoader(_Parser):  # type: ignore[misc, valid-type]
    """The loader that also refuses duplicate keys (plain YAML silently keeps the last)."""


def _construct_mapping(loader: Any, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
            seen.add(key)
        except TypeError:  # an unhashable key: SafeConstructor refuses it below
            continue
        if duplicate:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f'duplicate key {short_text(key)}', mark)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def shown_path(path: str, limit: int = 160) -> str:
    """Return ``path`` for a message: on one line, at most about ``limit`` characters."""
    text = path if path.isprintable() else repr(path)[1:-1]
    if len(text) <= limit:
        return text
    return f'{text[:limit // 2]}...{text[-(limit // 2 - 3):]}'


def _reason(failure: OSError) -> str:
    return failure.strerror or type(failure).__name__


def short_text(value: Any, limit: int = 40) -> str:
    """Return ``repr`` of a short identifier-like key, or its type: never a long or odd text."""
    if isinstance(value, str) and len(value) <= limit and value.isprintable():
        return repr(value)
    return f'<{type(value).__name__}>'


def _where(mark: Any) -> str:
    return f'line {mark.line + 1} column {mark.column + 1}' if mark is not None else '<file>'


def _problem(error: yaml.YAMLError) -> str:
    """Return the kind of a YAML syntax problem, its quoted file text replaced by '...'."""
    text = getattr(error, 'problem', None) or type(error).__name__
    if text.startswith('duplicate key '):
        return text  # ours: the key, already shortened
    return _QUOTED.sub('...', ' '.join(str(text).split()))[:120]


def read_text(path: str, max_bytes: int = MAX_BYTES) -> str:
    """Return the text of a regular file of at most ``max_bytes``; YamlFileError otherwise."""
    try:
        info = os.stat(path)
    except OSError as failure:
        raise YamlFileError(path, unreadable=_reason(failure)) from None
    except ValueError:  # an embedded NUL
        raise YamlFileError(path, unreadable='not a valid path') from None
    _check_stat(path, info, max_bytes)
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_NOCTTY', 0))
    except OSError as failure:
        raise YamlFileError(path, unreadable=_reason(failure)) from None
    try:
        _check_stat(path, os.fstat(descriptor), max_bytes)
        chunks = []
        left = max_bytes + 1
        while left > 0:
            chunk = os.read(descriptor, min(left, 65536))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as failure:
        raise YamlFileError(path, unreadable=_reason(failure)) from None
    finally:
        os.close(descriptor)
    data = b''.join(chunks)
    if len(data) > max_bytes:
        raise YamlFileError(path, unreadable=(f'more than {max_bytes} bytes: must be at '
                                              f'most {max_bytes}'))
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as failure:
        raise YamlFileError(path, unreadable=(f'not UTF-8 at byte {failure.start}: must '
                                              'be UTF-8 text')) from None


def _check_stat(path: str, info: os.stat_result, max_bytes: int) -> None:
    if not stat.S_ISREG(info.st_mode):
        kind = ('a directory' if stat.S_ISDIR(info.st_mode) else
                'a FIFO' if stat.S_ISFIFO(info.st_mode) else
                'a device' if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else
                'a socket' if stat.S_ISSOCK(info.st_mode) else 'not a regular file')
        raise YamlFileError(path, unreadable=f'{kind}: must be a regular file')
    if info.st_size > max_bytes:
        raise YamlFileError(path, unreadable=(f'{info.st_size} bytes: must be at most '
                                              f'{max_bytes}'))


def check_structure(text: str, path: str, max_depth: int = MAX_DEPTH,
                    max_nodes: int = MAX_NODES) -> None:
    """
    Refuse nesting beyond ``max_depth`` and more than ``max_nodes`` nodes, aliases expanded.

    Works on the parser's event stream, which needs no recursion and builds nothing: for
    each anchored node the size and depth of its subtree are kept, so an alias counts as
    the whole subtree it stands for.
    """
    # Per open collection: [nodes so far, deepest relative depth, anchor or None, start mark]
    stack: list[list[Any]] = []
    anchors: dict[str, tuple[int, int]] = {}
    total = 0

    def add(nodes: int, depth: int, mark: Any) -> None:
        nonlocal total
        total += nodes
        if total > max_nodes:
            raise YamlFileError(path, _where(mark), f'more than {max_nodes} YAML nodes '
                                                    '(aliases counted expanded): must be at '
                                                    f'most {max_nodes}')
        if len(stack) + depth > max_depth:
            raise YamlFileError(path, _where(mark), f'nested deeper than {max_depth} levels '
                                                    f'(aliases counted expanded): must be at '
                                                    f'most {max_depth}')
        if stack:
            top = stack[-1]
            top[0] += nodes
            top[1] = max(top[1], depth)

    loader = _Parser(text)
    try:
        while True:
            event = loader.get_event()
            if event is None or isinstance(event, yaml.StreamEndEvent):
                break
            if isinstance(event, yaml.AliasEvent):
                if event.anchor not in anchors:
                    raise YamlFileError(path, _where(event.start_mark),
                                        'invalid YAML (an alias to an unknown anchor)')
                nodes, depth = anchors[event.anchor]
                add(nodes, depth, event.start_mark)
            elif isinstance(event, yaml.ScalarEvent):
                if event.anchor is not None:
                    anchors[event.anchor] = (1, 1)
                add(1, 1, event.start_mark)
            elif isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                add(1, 1, event.start_mark)
                stack.append([1, 0, event.anchor, event.start_mark])
            elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                nodes, depth, anchor, mark = stack.pop()
                if anchor is not None:
                    anchors[anchor] = (nodes, depth + 1)
                if stack:  # the collection itself was counted at its start
                    top = stack[-1]
                    top[0] += nodes - 1
                    top[1] = max(top[1], depth + 1)
    except yaml.YAMLError as failure:
        raise YamlFileError(path, _where(getattr(failure, 'problem_mark', None)),
                            f'invalid YAML ({_problem(failure)})') from None
    finally:
        loader.dispose()


def load_yaml_file(path: str, unique_keys: bool = False, max_bytes: int = MAX_BYTES,
                   max_depth: int = MAX_DEPTH, max_nodes: int = MAX_NODES) -> Any:
    """Parse the YAML file at ``path`` within the limits above; raise YamlFileError."""
    text = read_text(path, max_bytes)
    check_structure(text, path, max_depth, max_nodes)
    loader_class = _UniqueKeyLoader if unique_keys else _Parser
    try:
        return yaml.load(text, Loader=loader_class)  # noqa: S506 - safe loaders only
    except yaml.YAMLError as failure:
        raise YamlFileError(path, _where(getattr(failure, 'problem_mark', None)),
                            f'invalid YAML ({_problem(failure)})') from None
    except RecursionError:  # unreachable after check_structure; kept as the last line
        raise YamlFileError(path, '<file>', f'nested too deep: must be at most {max_depth} '
                                            'levels') from None


def read_yaml(path: str, kind: str, error: type[Exception],
              limits: Optional[dict[str, int]] = None) -> Any:
    """
    Parse the YAML file at ``path``; raise ``error`` with one line on any failure.

    ``kind`` names the file in the message ("vehicle", "scenario"); ``limits`` may override
    ``max_bytes``, ``max_depth`` and ``max_nodes``.
    """
    try:
        return load_yaml_file(path, **(limits or {}))
    except YamlFileError as failure:
        if failure.unreadable:
            raise error(f'{shown_path(path)}: cannot read {kind} file: {failure.unreadable}'
                        ) from None
        raise error(f'{shown_path(path)}: {kind} file: {failure.where}: {failure.problem}'
                    ) from None
