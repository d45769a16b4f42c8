"""
An executable run as a child process by the tests and benchmarks.

It is the product's ManagedProcess (quad_msgs_util.cli.managed_process: own session, output read
on threads, always stopped) plus what only tests need: a check that the child's DDS is
isolated, and CPU sampling.

Waiting methods return None on a timeout; the test helpers built on this turn that into a
test failure with the output attached.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Optional, Sequence

import dds_profile

try:
    from quad_msgs_util.cli.managed_process import ManagedProcess, STOP_TIMEOUT  # noqa: F401
except ImportError:  # a plain checkout, nothing sourced (benchmarks): the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                    'quad_msgs_util'))
    from quad_msgs_util.cli.managed_process import ManagedProcess, STOP_TIMEOUT  # noqa: F401


class ChildProcess(ManagedProcess):
    """An executable started in its own session, its DDS isolated, its output captured."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str],
                 sample_cpu: bool = False) -> None:
        assert env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', 'not isolated'
        assert dds_profile.is_confined(env) or dds_profile.opted_out(env), \
            'DDS transports not confined: use dds_profile.confine(env) or unconfined(env)'
        assert env.get('ROS_DOMAIN_ID'), 'no ROS_DOMAIN_ID'
        super().__init__(name, argv, env)
        self.cpu_samples: list[tuple[float, float]] = []  # (wall time.time(), CPU s)
        if sample_cpu:
            threading.Thread(target=self._sample_cpu, daemon=True).start()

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
