"""
Hostile YAML files (issue #12.3-5): the shared reader refuses them fast, in one line, unquoted.

quad_msgs_util.yaml_reader reads vehicle, scenario and fuzzy-system files. Each test builds one
hostile file and checks the reader (and the loaders built on it) refuse it with the error type
their callers already handle (VehicleFileError, ScenarioError, FuzzySystemError: ValueErrors
that the nodes turn into "error: parameter ...", exit 2, or a refused parameter), and that the
message never contains the file's text. Before the fix: RecursionError (nesting), MemoryError
after 90 s (alias bomb), a blocked open() (FIFO), 120 s and 825 MB (200 MB file), the first
line of /etc/passwd in the reason.

Pure Python, no ROS: about 1 s in all.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import time
from typing import Any, Callable, Iterator

import pytest
from quad_control.fuzzy import FuzzySystemError, load_fuzzy_controller_file
from quad_control.simulation.scenario import load_scenario, ScenarioError
from quad_msgs_util.vehicle_parameters import load_vehicle, VehicleFileError
from quad_msgs_util.yaml_reader import (load_yaml_file, MAX_BYTES, MAX_DEPTH, MAX_NODES,
                                        YamlFileError)

SECRET = 'hunter2-SECRET-marker'
PAPER_FUZZY = Path(__file__).resolve().parents[2] / 'quad_control' / 'config' / \
    'fuzzy_lyapunov.yaml'
LOADERS: dict[str, tuple[Callable[[str], Any], type]] = {
    'fuzzy': (load_fuzzy_controller_file, FuzzySystemError),
    'vehicle': (load_vehicle, VehicleFileError),
    'scenario': (load_scenario, ScenarioError),
}


@pytest.fixture
def no_hang() -> Iterator[None]:
    """Fail (SIGALRM) instead of hanging the suite if a read blocks, as open() on a FIFO did."""
    def fail(*_: Any) -> None:
        raise AssertionError('the YAML reader blocked for 10 s')
    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(10)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def refused(path: Path, loader: str) -> str:
    """Load ``path`` with one of LOADERS; return the one-line message of the expected error."""
    load, error = LOADERS[loader]
    with pytest.raises(error) as info:
        load(str(path))
    message = str(info.value)
    assert '\n' not in message and len(message) < 600, message
    assert str(path) in message, message
    return message


def bomb(levels: int = 9) -> str:
    """Return the 'billion laughs': each anchor a list of nine aliases to the previous one."""
    lines = ['a0: &a0 [laugh]']
    for k in range(1, levels + 1):
        lines.append(f'a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * 9) + ']')
    return '\n'.join(lines) + '\n'


@pytest.mark.parametrize('loader', sorted(LOADERS))
def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path: Path, loader: str) -> None:
    path = tmp_path / 'deep.yaml'
    path.write_text('[' * 500 + ']' * 500)  # 1 KB: RecursionError before the fix
    message = refused(path, loader)
    assert f'nested deeper than {MAX_DEPTH} levels' in message
    path.write_text('x:\n' + ''.join(' ' * k + f'k{k}:\n' for k in range(1, 300)))
    assert 'nested deeper' in refused(path, loader)


@pytest.mark.parametrize('loader', sorted(LOADERS))
def test_alias_bomb_is_refused_at_once(tmp_path: Path, loader: str) -> None:
    path = tmp_path / 'lol.yaml'
    path.write_text(bomb())  # ~400 bytes, 9**9 nodes expanded
    started = time.perf_counter()
    message = refused(path, loader)
    print(f'alias bomb refused in {(time.perf_counter() - started) * 1e3:.1f} ms: {message}')
    assert 'YAML nodes (aliases counted expanded)' in message and 'laugh' not in message


def test_aliases_within_limits_still_work() -> None:
    """The paper's fuzzy file uses anchors and aliases (pitch = roll): it still loads."""
    systems = load_fuzzy_controller_file(PAPER_FUZZY)
    assert set(systems) == {'roll', 'pitch', 'yaw'}


@pytest.mark.parametrize('loader', sorted(LOADERS))
def test_fifo_is_refused_without_opening_it(tmp_path: Path, loader: str, no_hang: None) -> None:
    path = tmp_path / 'fifo.yaml'
    os.mkfifo(path)  # open() for reading blocks until a writer comes: none will
    assert 'a FIFO: must be a regular file' in refused(path, loader)


@pytest.mark.parametrize('loader', sorted(LOADERS))
def test_huge_file_is_refused_before_reading(tmp_path: Path, loader: str) -> None:
    path = tmp_path / 'huge.yaml'
    with open(path, 'wb') as stream:
        stream.truncate(200 * 1024 * 1024)  # sparse: 200 MB that take no disk
    message = refused(path, loader)
    assert f'{200 * 1024 * 1024} bytes: must be at most {MAX_BYTES}' in message


def test_directory_device_and_missing_are_refused(tmp_path: Path, no_hang: None) -> None:
    assert 'a directory: must be a regular file' in refused(tmp_path, 'fuzzy')
    with pytest.raises(FuzzySystemError, match='a device: must be a regular file'):
        load_fuzzy_controller_file('/dev/zero')  # endless: would never finish reading
    assert 'cannot read vehicle file' in refused(tmp_path / 'missing.yaml', 'vehicle')


def test_too_many_nodes_is_refused(tmp_path: Path) -> None:
    """A flat list of 130,000 numbers took 1.5 s to build: refused after MAX_NODES nodes."""
    path = tmp_path / 'wide.yaml'
    path.write_text('[' + ','.join(['0'] * 130_000) + ']')
    started = time.perf_counter()
    message = refused(path, 'fuzzy')
    print(f'130,000-node file refused in {(time.perf_counter() - started) * 1e3:.1f} ms')
    assert f'more than {MAX_NODES} YAML nodes' in message


def _secret_files(tmp_path: Path, fuzzy: bool) -> dict[str, Path]:
    texts = {
        'scalar document': f'{SECRET}\n',
        'passwd-like': f'root:x:0:0:{SECRET}:/root:/bin/bash\ndaemon:x:1:1::/:/bin/sh\n',
        'list document': f'- {SECRET}\n- two\n',
        'syntax error': f'systems: [{SECRET}\n  "{SECRET}": {{\n',
        'bad escape': f'systems: "\\{SECRET[0]}{SECRET}"\n',
        'tab': f'systems:\n\t{SECRET}: 1\n',
        'not utf-8': None,
        'too deep': '[' * 100 + SECRET + ']' * 100,
    }
    if fuzzy:  # the fuzzy checker's own messages (vehicle and scenario ones are not ours)
        texts.update({
            'unknown key': f'systems: {{}}\n"{SECRET} with spaces": 1\n',
            'wrong value': f'version: "{SECRET}"\nsystems: {{roll: 1}}\n',
            'wrong type': f'version: 1\nsystems:\n  roll:\n    inputs: "{SECRET}"\n',
            'bad set name': 'systems:\n  roll:\n    inputs:\n      e:\n        universe: '
                            f'[0, 1]\n        sets:\n          "{SECRET}": {{type: zmf}}\n',
        })
    paths = {}
    for what, text in texts.items():
        path = tmp_path / f'{what.replace(" ", "_")}.yaml'
        if text is None:
            path.write_bytes(SECRET.encode() + b'\xff\xfe' + SECRET.encode())
        else:
            path.write_text(text, encoding='utf-8')
        paths[what] = path
    return paths


@pytest.mark.parametrize('loader', sorted(LOADERS))
def test_messages_never_quote_the_file(tmp_path: Path, loader: str) -> None:
    for what, path in _secret_files(tmp_path, loader == 'fuzzy').items():
        load, error = LOADERS[loader]
        with pytest.raises(error) as info:
            load(str(path))
        message = str(info.value)
        print(f'{loader} {what}: {message}')
        assert SECRET not in message and 'hunter' not in message, (what, message)
        assert '\n' not in message


def test_etc_passwd_reason_names_the_file_only() -> None:
    """The issue's case: fuzzy_file = /etc/passwd answered with that file's first line."""
    if not os.path.isfile('/etc/passwd'):
        pytest.skip('no /etc/passwd here')
    with open('/etc/passwd', encoding='utf-8', errors='replace') as stream:
        first = stream.readline().strip()
    with pytest.raises(FuzzySystemError) as info:
        load_fuzzy_controller_file('/etc/passwd')
    message = str(info.value)
    print(message)
    assert message.startswith('/etc/passwd: ')
    assert first not in message and 'root' not in message and '/bin/' not in message


def test_reader_error_carries_where_and_problem(tmp_path: Path) -> None:
    path = tmp_path / 'dup.yaml'
    path.write_text('a: 1\nb: 2\na: 3\n')
    assert load_yaml_file(str(path)) == {'a': 3, 'b': 2}  # plain YAML: the last one wins
    with pytest.raises(YamlFileError) as info:
        load_yaml_file(str(path), unique_keys=True)
    assert info.value.where == 'line 3 column 1'
    assert info.value.problem == "invalid YAML (duplicate key 'a')"
    long_path = tmp_path / ('x' * 200 + '.yaml')
    with pytest.raises(YamlFileError) as info:
        load_yaml_file(str(long_path))
    assert len(str(info.value)) < 250 and '...' in str(info.value)
