"""
One executable run as a child process, its output captured line by line (tests, benchmarks).

The child gets its own session (process group), so that stopping it also ends anything it
started; stdout and stderr are read on threads (a chatty node never blocks on a full pipe), each
line with its arrival time. :meth:`ChildProcess.stop` always ends it: SIGINT, then SIGTERM, then
SIGKILL of the whole group. Waiting methods return None on a timeout; the test helpers built on
this turn that into a test failure with the output attached.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from typing import Any, Callable, Optional, Pattern, Sequence, Union

STOP_TIMEOUT = 10.0


class ChildProcess:
    """An executable started in its own session, with its output captured."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str],
                 sample_cpu: bool = False) -> None:
        assert env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', 'not isolated'
        assert env.get('ROS_DOMAIN_ID'), 'no ROS_DOMAIN_ID'
        self.name = name
        self.argv = list(argv)
        self.lines: list[tuple[float, str, str]] = []  # (monotonic arrival, stream, line)
        self._cond = threading.Condition()
        self.started = time.monotonic()
        self.proc = subprocess.Popen(
            self.argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, bufsize=1, start_new_session=True)
        self._threads = [threading.Thread(target=self._read, args=(stream, label), daemon=True)
                         for stream, label in ((self.proc.stdout, 'out'),
                                               (self.proc.stderr, 'err'))]
        for thread in self._threads:
            thread.start()
        self.cpu_samples: list[tuple[float, float]] = []  # (wall time.time(), CPU s)
        if sample_cpu:
            threading.Thread(target=self._sample_cpu, daemon=True).start()

    def _read(self, stream: Any, label: str) -> None:
        for line in stream:
            with self._cond:
                self.lines.append((time.monotonic(), label, line.rstrip('\n')))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    # -- output ---------------------------------------------------------------------------
    def text(self, stream: Optional[str] = None) -> str:
        """Everything read so far (one stream, or both interleaved)."""
        with self._cond:
            return '\n'.join(line for _, label, line in self.lines
                             if stream is None or label == stream)

    @property
    def stdout(self) -> str:
        """Return the standard output read so far."""
        return self.text('out')

    @property
    def stderr(self) -> str:
        """Return the standard error read so far."""
        return self.text('err')

    def describe(self) -> str:
        """Name, command line, exit code and output, for assertion messages."""
        return (f'--- {self.name}: {" ".join(self.argv)} (exit {self.proc.poll()})\n'
                f'{self.text()}')

    def find(self, pattern: Union[str, Pattern[str]]) -> list[str]:
        """Output lines matching the regular expression ``pattern``."""
        regex = re.compile(pattern) if isinstance(pattern, str) else pattern
        with self._cond:
            return [line for _, _, line in self.lines if regex.search(line)]

    def mark(self) -> int:
        """Index of the next line to be read (for ``first_line(start=...)``)."""
        with self._cond:
            return len(self.lines)

    def first_line(self, pattern: Union[str, Pattern[str]], timeout: float, start: int = 0,
                   spin: Optional[Callable[[], None]] = None) -> Optional[str]:
        """
        Return the first line from index ``start`` on that matches ``pattern``.

        None when ``timeout`` passes or the process has exited (all its output read) first.
        ``spin`` (e.g. a probe's spin_once) is called while waiting, so that the caller's own
        node keeps serving DDS.
        """
        regex = re.compile(pattern) if isinstance(pattern, str) else pattern
        deadline = time.monotonic() + timeout
        index = start
        while True:
            with self._cond:
                while index < len(self.lines):
                    line = self.lines[index][2]
                    index += 1
                    if regex.search(line):
                        return line
                exited = self.proc.poll() is not None and not any(
                    t.is_alive() for t in self._threads)
                if not exited and spin is None:
                    self._cond.wait(timeout=min(0.1, max(0.0, deadline - time.monotonic())))
            if exited and index >= len(self.lines):
                return None
            if time.monotonic() > deadline:
                return None
            if spin is not None:
                spin()

    # -- life cycle -----------------------------------------------------------------------
    def running(self) -> bool:
        """Return True while the process has not exited."""
        return self.proc.poll() is None

    def send_signal(self, sig: int) -> None:
        """Send ``sig`` to the process itself (as Ctrl-C or `kill` would)."""
        if self.running():
            self.proc.send_signal(sig)

    def wait_exit(self, timeout: float) -> Optional[int]:
        """Exit code, or None when it is still running after ``timeout``."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        self._join()
        return code

    def _join(self) -> None:
        for thread in self._threads:
            thread.join(timeout=5.0)

    def kill(self) -> None:
        """SIGKILL the whole process group (the process and anything it started)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover - a zombie we cannot reap
            pass
        self._join()

    def stop(self, timeout: float = STOP_TIMEOUT) -> Optional[int]:
        """End the process: SIGINT, then SIGTERM, then SIGKILL of its group. Return its code."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            if not self.running():
                break
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout / 2)
            except subprocess.TimeoutExpired:
                continue
        # Anything left in the group (the process itself or a child) is killed.
        self.kill()
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()
        return self.proc.returncode

    # -- CPU ------------------------------------------------------------------------------
    def _sample_cpu(self) -> None:
        """Sample the process's user + system CPU time (/proc/<pid>/stat) every 50 ms."""
        path = f'/proc/{self.proc.pid}/stat'
        tick = os.sysconf('SC_CLK_TCK')
        while self.proc.poll() is None:
            try:
                with open(path, encoding='ascii') as stream:
                    fields = stream.read().rsplit(')', 1)[1].split()
                self.cpu_samples.append((time.time(), (int(fields[11]) + int(fields[12]))
                                         / tick))
            except (OSError, IndexError, ValueError):
                break
            time.sleep(0.05)

    def cpu_between(self, t0: float, t1: float) -> Optional[float]:
        """CPU seconds used between wall times t0 and t1 (``sample_cpu`` must be on)."""
        samples = list(self.cpu_samples)

        def at(t: float) -> Optional[float]:
            for (ta, ca), (tb, cb) in zip(samples, samples[1:]):
                if ta <= t <= tb:
                    return ca + (cb - ca) * (t - ta) / (tb - ta) if tb > ta else ca
            return None

        a, b = at(t0), at(t1)
        return None if a is None or b is None else b - a
