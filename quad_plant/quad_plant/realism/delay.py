"""
Transport delay in whole physics steps.

A sensor sample taken at physics step ``k`` leaves the delay line at step ``k + delay``:
time is counted in steps (integers), never in accumulated float seconds, so a lockstep run
releases the same samples at the same steps every time.
"""

from __future__ import annotations

from collections import deque
from typing import Deque, Generic, TypeVar

from quad_plant.realism.checks import integer

Item = TypeVar('Item')


class DelayLine(Generic[Item]):
    """First-in first-out queue that releases each item ``delay_steps`` after it entered."""

    def __init__(self, delay_steps: int) -> None:
        self.delay_steps = integer('delay_steps', delay_steps, 0)
        self._queue: Deque[tuple[int, Item]] = deque()
        self._last_step: int | None = None

    def __len__(self) -> int:
        """Return the number of items still in flight."""
        return len(self._queue)

    def push(self, step: int, item: Item) -> None:
        """Enter ``item`` taken at physics step ``step`` (steps must not go backwards)."""
        if self._last_step is not None and step < self._last_step:
            raise ValueError(f'step = {step}: must be >= the previous step {self._last_step}')
        self._last_step = step
        self._queue.append((step + self.delay_steps, item))

    def pop_due(self, step: int) -> list[Item]:
        """Return (and remove) every item due at or before ``step``, oldest first."""
        due = []
        while self._queue and self._queue[0][0] <= step:
            due.append(self._queue.popleft()[1])
        return due

    def next_due_step(self) -> int | None:
        """Step at which the oldest item in flight is released (None when empty)."""
        return self._queue[0][0] if self._queue else None
