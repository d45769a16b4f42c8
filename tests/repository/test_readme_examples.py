"""
The README's shell examples work as written: a newcomer's first commands cannot drift.

Every fenced ``bash`` block of README.md carries a marker comment on the line before it:

- ``<!-- readme-test: run; writes: PATH ... -->``: run exactly as written, in a fresh shell
  (``bash --noprofile --norc``, an environment with only PATH, HOME, LANG and the test's own
  ROS_DOMAIN_ID), after ``cd <repo> && source tools/env.sh`` as the README says, from a
  scratch directory that holds a link to ``scenarios/`` (so nothing is written into the
  tree). ``set -e``: any failing command fails the block. The block must leave no process
  behind, print no traceback, and write each PATH: non-empty, a ``metadata.yaml`` with
  messages in it, a ``.json`` that parses to something non-empty;
- ``<!-- readme-test: on-path -->``: not run (minutes each), but the first word of every
  command must be found on PATH after ``source tools/env.sh``, and each of our executables
  must answer ``--help``;
- ``<!-- readme-test: skip (reason) -->``: not run here (``make`` itself, or a full ROS 2
  Jazzy install: ros2cli, launch and SROS2 are not on PyPI).

An unmarked block fails the first test, so a new example needs a decision.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path
import re
import shlex
import signal
import subprocess
import time
from typing import Optional

import pytest
import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
README = REPO_ROOT / 'README.md'
FENCE = re.compile(r'^```(bash|sh|shell|console)\s*$')
MARKER = re.compile(r'^<!--\s*readme-test:\s*(run|on-path|skip)\b(.*?)-->\s*$')
BLOCK_TIMEOUT = 180.0  # s; the run blocks take about 15-25 s each here
FRESH_PATH = '/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'


@dataclass
class Block:
    """One fenced shell block of the README and its marker."""

    line: int  # 1-based line of the opening fence
    kind: Optional[str]  # run, on-path, skip; None when unmarked
    detail: str  # the marker's text after the kind
    text: str

    @property
    def writes(self) -> list[str]:
        match = re.search(r'writes:\s*(.*)$', self.detail.strip())
        return match.group(1).split() if match else []

    def __str__(self) -> str:
        return f'README.md:{self.line} ({self.kind})'


def readme_blocks() -> list[Block]:
    """Every fenced shell block of README.md, with the marker on the line before it (if any)."""
    lines = README.read_text(encoding='utf-8').splitlines()
    blocks = []
    index = 0
    while index < len(lines):
        if FENCE.match(lines[index]):
            start = index
            index += 1
            body = []
            while index < len(lines) and not lines[index].startswith('```'):
                body.append(lines[index])
                index += 1
            marker = MARKER.match(lines[start - 1]) if start else None
            blocks.append(Block(start + 1, marker.group(1) if marker else None,
                                marker.group(2) if marker else '', '\n'.join(body)))
        index += 1
    return blocks


def commands(text: str) -> list[str]:
    """First word of every command of a block (continuation lines joined, comments dropped)."""
    words = []
    for line in text.replace('\\\n', ' ').splitlines():
        for part in re.split(r'&&|\|\||[;&|]', line):
            try:
                tokens = shlex.split(part, comments=True)
            except ValueError:  # an unclosed quote inside a comment
                tokens = shlex.split(part.split('#')[0])
            if tokens:
                words.append(tokens[0])
    return words


def fresh_env(domain_id: int) -> dict[str, str]:
    """Return what a new shell has before anything is sourced: no venv, no ROS variables."""
    return {'PATH': FRESH_PATH, 'HOME': os.environ.get('HOME', '/root'), 'LANG': 'C.UTF-8',
            'ROS_DOMAIN_ID': str(domain_id)}


def shell(script: str, cwd: Path, env: dict[str, str], timeout: float) -> tuple[int, str]:
    """
    Run ``script`` in a fresh bash in a session of its own; return (exit code, output).

    Waits until every process of the session is gone (background jobs of the block
    included), then SIGKILLs what is left so that nothing outlives the test.
    """
    proc = subprocess.Popen(['bash', '--noprofile', '--norc', '-c', script], cwd=cwd, env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=timeout)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        code = None
    leftover = _wait_group_gone(proc.pid, 15.0)
    if code is None:
        pytest.fail(f'no exit within {timeout:g} s:\n{output}')
    assert not leftover, f'processes left running after the block (killed): {leftover}\n{output}'
    return code, output


def _wait_group_gone(pgid: int, timeout: float) -> list[str]:
    """Wait for process group ``pgid`` to empty; SIGKILL and name what is still there."""
    deadline = time.monotonic() + timeout
    while True:
        members = _group_members(pgid)
        if not members:
            return []
        if time.monotonic() > deadline:
            try:
                os.killpg(pgid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            return members
        time.sleep(0.1)


def _group_members(pgid: int) -> list[str]:
    members = []
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text[text.rindex(')') + 2:].split()
        if int(fields[2]) == pgid and fields[0] != 'Z':
            members.append(text[text.index('(') + 1:text.rindex(')')])
    return members


def check_written(path: Path) -> None:
    """Check a file a block must write: there, non-empty, and for bags/JSON, with content."""
    assert path.is_file() and path.stat().st_size > 0, f'{path} missing or empty'
    if path.name == 'metadata.yaml':
        info = yaml.safe_load(path.read_text())['rosbag2_bagfile_information']
        assert info['message_count'] > 0, f'{path}: no messages'
        assert all(t['message_count'] > 0 for t in info['topics_with_message_count']
                   if t['topic_metadata']['name'] in ('/imu', '/motor_command')), info
    elif path.suffix == '.json':
        assert json.loads(path.read_text()), f'{path}: empty'


BLOCKS = readme_blocks()
RUN = [b for b in BLOCKS if b.kind == 'run']


def test_every_shell_block_is_marked() -> None:
    unmarked = [str(b) for b in BLOCKS if b.kind is None]
    assert not unmarked, ('README shell blocks without a <!-- readme-test: run|on-path|skip '
                          f'(reason) --> line before them: {unmarked}')
    reasonless = [str(b) for b in BLOCKS if b.kind == 'skip' and not b.detail.strip()]
    assert not reasonless, f'skip markers need a reason: {reasonless}'
    assert len(RUN) >= 2 and all(b.writes for b in RUN), [str(b) for b in RUN]


@pytest.mark.integration
@pytest.mark.parametrize('block', RUN, ids=[f'line{b.line}' for b in RUN])
def test_run_block_works_as_written(block: Block, tmp_path: Path, ros_domain_id: int) -> None:
    (tmp_path / 'scenarios').symlink_to(REPO_ROOT / 'scenarios')
    script = (f'set -e\ncd {shlex.quote(str(REPO_ROOT))}\nsource tools/env.sh\n'
              f'cd {shlex.quote(str(tmp_path))}\n{block.text}\n')
    started = time.monotonic()
    code, output = shell(script, tmp_path, fresh_env(ros_domain_id), BLOCK_TIMEOUT)
    print(f'{block}: exit {code} in {time.monotonic() - started:.1f} s')
    assert code == 0, f'{block} failed (exit {code}):\n{block.text}\n--- output\n{output}'
    assert 'Traceback' not in output and 'command not found' not in output, output
    for relative in block.writes:
        check_written(tmp_path / relative)


def test_on_path_block_commands_are_found(ros_domain_id: int) -> None:
    names = sorted({word for b in BLOCKS if b.kind == 'on-path' for word in commands(b.text)})
    assert names, 'no on-path block'
    script = ('cd "$1" && source tools/env.sh && shift && for c in "$@"; do '
              'command -v "$c" || echo "NOT FOUND: $c"; done')
    found = subprocess.run(['bash', '--noprofile', '--norc', '-c', script, 'bash',
                            str(REPO_ROOT), *names], env=fresh_env(ros_domain_id),
                           capture_output=True, text=True, timeout=60)
    assert 'NOT FOUND' not in found.stdout and found.returncode == 0, found
    ours = [p for p in found.stdout.split() if p.startswith(str(REPO_ROOT / 'install'))]
    assert len(ours) == len(names), found.stdout
    for path in ours:
        helped = subprocess.run([path, '--help'], env=dict(os.environ), capture_output=True,
                                text=True, timeout=60)
        assert helped.returncode == 0 and 'usage:' in helped.stdout, (path, helped)
