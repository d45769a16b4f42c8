"""
quad_msgs_util.cli.managed_process, the one process manager of the scenario runner and the tests.

Plain Python children (no DDS): output captured per line and teed to the log file, waits
that end on the line, on exit or on timeout, and a stop that always ends the whole group
(SIGINT, then SIGTERM, then SIGKILL), however the child treats the signals.
"""

from __future__ import annotations

import os
import signal
import sys
import time

from quad_msgs_util.cli.managed_process import ManagedProcess

IGNORES = ('import signal, sys, time\n'
           'for s in {signals}: signal.signal(s, signal.SIG_IGN)\n'
           'print("ready", flush=True)\n'
           'time.sleep(60)\n')


def _python(code: str) -> list[str]:
    return [sys.executable, '-c', code]


def test_output_is_captured_per_stream_and_written_to_the_log(tmp_path):
    log = tmp_path / 'child.log'
    child = ManagedProcess('child', _python(
        'import sys\nprint("one")\nprint("two", file=sys.stderr)\nprint("three")\n'),
        dict(os.environ), log_path=str(log))
    assert child.wait_exit(10.0) == 0
    assert child.stdout == 'one\nthree' and child.stderr == 'two'
    assert child.last_line() in ('three', 'two')
    assert child.first_line('^t', 1.0) in ('two', 'three')
    assert child.first_line('four', 1.0) is None  # exited: no wait for the timeout
    child.stop()
    assert sorted(log.read_text(encoding='utf-8').splitlines()) == ['one', 'three', 'two']
    assert child.returncode == 0


def test_stop_ends_a_child_that_stops_on_sigint():
    child = ManagedProcess('sleeper', _python('import time\nprint("ready", flush=True)\n'
                                              'time.sleep(60)\n'), dict(os.environ))
    assert child.first_line('ready', 10.0) == 'ready'
    assert child.running()
    assert child.stop(timeout=10.0) == -signal.SIGINT  # KeyboardInterrupt, re-raised as SIGINT


def test_stop_escalates_to_sigterm_then_sigkill_of_the_group():
    stubborn = ManagedProcess('stubborn', _python(IGNORES.format(
        signals='(signal.SIGINT,)')), dict(os.environ))
    assert stubborn.first_line('ready', 10.0)
    assert stubborn.stop(timeout=1.0) == -signal.SIGTERM
    deaf = ManagedProcess('deaf', _python(
        'import subprocess, sys\n'
        'subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])\n'
        + IGNORES.format(signals='(signal.SIGINT, signal.SIGTERM)')), dict(os.environ))
    assert deaf.first_line('ready', 10.0)
    group = os.getpgid(deaf.proc.pid)
    assert deaf.stop(timeout=1.0) == -signal.SIGKILL
    deadline = time.monotonic() + 10.0  # SIGKILL was sent to the group; its delivery is async
    while _living_members(group) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _living_members(group) == [], 'a grandchild survived the stop'


def _living_members(group: int) -> list[int]:
    """Pids of the process group that are not zombies (an orphan is reaped by init, later)."""
    living = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat', encoding='ascii') as stream:
                    fields = stream.read().rsplit(')', 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == group and fields[0] != 'Z':
                living.append(int(entry))
    return living


def test_the_scenario_runner_and_the_tests_use_it():
    """One process manager: the runner's children and the tests' are the same class."""
    from child_process import ChildProcess
    from quad_control.simulation import scenario_runner
    assert issubclass(ChildProcess, ManagedProcess)
    assert scenario_runner.ManagedProcess is ManagedProcess
