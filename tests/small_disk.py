"""A small file system (tmpfs) mounted for one test, to fill a disk for real."""

from __future__ import annotations

from contextlib import contextmanager
import os
from pathlib import Path
import subprocess
from typing import Iterator

import pytest


@contextmanager
def small_disk(where: Path, size_kib: int) -> Iterator[Path]:
    """Mount a tmpfs of ``size_kib`` KiB at ``where`` (created), yield it, unmount it."""
    if os.geteuid() != 0:
        pytest.skip('mounting a tmpfs needs root')
    where.mkdir(parents=True)
    res = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size_kib}k,mode=0755',
                          'quad_test_small_disk', str(where)],
                         capture_output=True, text=True, timeout=30)
    if res.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs: {res.stderr.strip()}')
    try:
        yield where
    finally:
        subprocess.run(['umount', '-l', str(where)], capture_output=True, timeout=30)
