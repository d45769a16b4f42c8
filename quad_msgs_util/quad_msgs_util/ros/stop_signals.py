"""
The stop-signal handler of every node process, importable before anything heavy.

It imports only the standard library, so a node's entry point can install it before importing
rclpy and the node (quad_plant.entry_points, quad_control.entry_points): a SIGINT or SIGTERM
during those seconds of imports is recorded, and :func:`quad_msgs_util.ros.node_runtime.run_nodes`
takes the installed handler over and stops at its first check (exit 0, no traceback).
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any, Optional

#: The signals that stop a node (launch sends SIGINT, then SIGTERM).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """
    The Python-level SIGINT/SIGTERM handler of :func:`run_nodes`: it records a stop.

    Installed before rclpy's handlers, so that they chain to it. It never raises: a stop is
    taken where start-up and spinning look for it, never in the middle of rclpy's or a
    node's code. While ``starting``, a second signal exits at once.
    """

    def __init__(self) -> None:
        self.received: Optional[int] = None
        self.starting = True
        for number in STOP_SIGNALS:
            signal.signal(number, self._handle)

    def requested(self) -> bool:
        """
        Say whether a stop signal has come, once every pending Python-level handler has run.

        A signal that lands in another thread (a DDS thread, say) trips Python's flag but
        may not make the main thread run the handler before it next checks for signals;
        pthread_sigmask (changing nothing here) makes that check. Without it a start-up
        step could miss a signal whose effects it already sees.
        """
        signal.pthread_sigmask(signal.SIG_BLOCK, ())
        return self.received is not None

    def _handle(self, number: int, frame: Any) -> None:
        """Record the first signal; exit at once on another one during start-up."""
        if self.received is None:
            self.received = number
        elif self.starting:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)

    def close(self) -> None:
        """From now on: SIGINT is ignored, SIGTERM ends the process at once."""
        self.starting = False
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


_early: Optional[StopSignals] = None


def install_early_stop_signals() -> None:
    """Install the handler now, before the node's imports; run_nodes takes it over."""
    global _early
    if _early is None:
        _early = StopSignals()


def take_early_stop_signals() -> Optional[StopSignals]:
    """Return the handler installed early (and forget it), or None."""
    global _early
    taken, _early = _early, None
    return taken
