"""
A plain progress line for long studies: redrawn on a terminal, a line per tenth in a log.

Why not tqdm: a study reports per optimiser generation (evaluations, cached, best cost,
ETA), a dozen to a few hundred updates, which one redrawn line does; the project's other
long runs (run_scenario) show the same kind of line, and no new runtime dependency is
needed for it.
"""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO


class LineProgress:
    """``label [####......] 40 % 12/30 text, 10.2 s, ETA 15 s`` on ``stream`` (stderr)."""

    def __init__(self, label: str, total: Optional[int], stream: Optional[TextIO] = None,
                 enabled: bool = True) -> None:
        self.label = label
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.started = time.monotonic()
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())
        self.last_tenth = -1
        self.done = 0

    def update(self, done: int, text: str = '') -> None:
        """Show ``done`` of ``total`` with ``text``."""
        self.done = done
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.started
        if self.total:
            fraction = min(done / self.total, 1.0)
            eta = elapsed / fraction - elapsed if fraction > 0 else float('nan')
            bar = '#' * int(20 * fraction) + '.' * (20 - int(20 * fraction))
            head = f'{self.label} [{bar}] {100 * fraction:3.0f} % {done}/{self.total}'
            tail = f'{elapsed:.1f} s, ETA {eta:.0f} s'
        else:
            fraction, head, tail = 0.0, f'{self.label} {done}', f'{elapsed:.1f} s'
        line = f'{head} {text}, {tail}' if text else f'{head}, {tail}'
        if self.tty:
            self.stream.write('\r' + line[:150].ljust(150))
            self.stream.flush()
            return
        tenth = int(10 * fraction) if self.total else done
        if tenth > self.last_tenth:
            self.last_tenth = tenth
            self.stream.write(line + '\n')
            self.stream.flush()

    def close(self, text: str = '') -> None:
        """End the line (and say ``text``)."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write('\n')
        if text:
            self.stream.write(f'{self.label}: {text}\n')
        self.stream.flush()
