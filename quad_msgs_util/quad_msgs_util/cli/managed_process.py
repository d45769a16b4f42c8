"""
One executable run as a child process, its output captured line by line, always stopped.

Used by the scenario runner (quad_control.simulation.scenario_runner) and, through a
subclass that adds
the DDS-isolation checks and CPU sampling, by the tests and benchmarks (tests/child_process.py).

The child gets its own session (process group) unless told otherwise, so that stopping it
also ends anything it started; stdout and stderr are read on threads (a chatty node never
blocks on a full pipe), each line kept with its arrival time and, when a log file is given,
written there as it arrives. :meth:`ManagedProcess.stop` always ends it: SIGINT, then SIGTERM,
then SIGKILL (of the whole group when it has its own). Waiting methods return None on a
timeout; callers turn that into their own error (a RunnerError, a test failure) with the
output attached.

``own_session=False`` keeps the child in the caller's session, as a shell does: a Ctrl-C on
the terminal reaches it too, and the kernel's per-session CPU scheduling (autogroup) shares
one slice between the caller's children. The scenario runner uses it: with a session each,
a lockstep plant got a CPU share of its own and outran the recorder, which then lost
messages on a loaded machine.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from typing import Any, Callable, Optional, Pattern, Sequence, TextIO, Union

#: Seconds :meth:`ManagedProcess.stop` waits in all (half after SIGINT, half after SIGTERM).
STOP_TIMEOUT = 10.0


class ManagedProcess:
    """An executable started in its own session, with its output captured."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str],
                 log_path: Optional[str] = None, own_session: bool = True) -> None:
        self.name = name
        self.own_session = own_session
        self.argv = list(argv)
        self.log_path = log_path
        self.lines: list[tuple[float, str, str]] = []  # (monotonic arrival, stream, line)
        self._cond = threading.Condition()
        self._log: Optional[TextIO] = (open(log_path, 'w', encoding='utf-8')  # noqa: SIM115
                                       if log_path else None)
        self.started = time.monotonic()
        self.proc = subprocess.Popen(
            self.argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, bufsize=1, start_new_session=own_session,
            errors='replace')
        self._threads = [threading.Thread(target=self._read, args=(stream, label), daemon=True)
                         for stream, label in ((self.proc.stdout, 'out'),
                                               (self.proc.stderr, 'err'))]
        for thread in self._threads:
            thread.start()

    def _read(self, stream: Any, label: str) -> None:
        for line in stream:
            with self._cond:
                self.lines.append((time.monotonic(), label, line.rstrip('\n')))
                if self._log is not None:
                    self._log.write(line)
                    self._log.flush()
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

    def last_line(self) -> str:
        """Return the last non-empty line it printed (for error messages)."""
        with self._cond:
            for _, _, line in reversed(self.lines):
                if line.strip():
                    return line
        return '(no output)'

    def describe(self) -> str:
        """Name, command line, exit code and output, for error messages."""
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
    @property
    def returncode(self) -> Optional[int]:
        """Exit code (negative: the signal that ended it), None while running."""
        return self.proc.poll()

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
        """SIGKILL the process group (the process and anything it started), or the process."""
        try:
            if self.own_session:
                os.killpg(self.proc.pid, signal.SIGKILL)
            elif self.proc.poll() is None:
                self.proc.kill()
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
        with self._cond:
            if self._log is not None:
                self._log.close()
                self._log = None
        return self.proc.returncode
