"""
The receive times a recorder writes into a bag: never earlier than one already written.

rosbag2 stamps each message with the recorder's clock when it arrives; under
``use_sim_time`` that is the last ``/clock`` message. A second, rogue ``/clock`` publisher
(or a restarted simulation) makes that clock run backwards, and a bag whose times jump back
from 1e9 s to 0 claims a duration of 1e9 s, plays in the wrong order with ``ros2 bag play``
and breaks every plot.

Decision: a message that arrives while the clock reads earlier than the latest time already
recorded is stamped with that latest time: it did arrive after the message recorded then,
and no later time is known. Each backward jump is counted (the recorder warns on the first
and reports the counts at the end); the messages so stamped are counted too, so a user knows
how many of a bag's times were held. When the clock passes the held time again, stamps follow
it as before. Header stamps inside the messages are never touched.

Not covered: a rogue clock that jumps *forward* cannot be told from a real one here, and holds
every later stamp at its time until the real clock catches up; the backward jump that follows
it (the real clock again) is warned about as above.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ReceiveTimes:
    """Monotonic (non-decreasing) receive times, with the count of backward clock jumps."""

    latest_ns: int = -1
    backward_jumps: int = 0
    held_messages: int = 0
    largest_jump_ns: int = 0
    #: (held time, clock reading) of the first backward jump
    first_jump: tuple[int, int] = (0, 0)
    _behind: bool = False

    def stamp(self, now_ns: int) -> int:
        """Return the time to record for a message received when the clock read ``now_ns``."""
        if now_ns >= self.latest_ns:
            self.latest_ns = now_ns
            self._behind = False
            return now_ns
        return self.hold(now_ns)

    def hold(self, now_ns: int) -> int:
        """Count a message received while the clock is behind; return the held time."""
        if not self._behind:
            self._behind = True
            if not self.backward_jumps:
                self.first_jump = (self.latest_ns, now_ns)
            self.backward_jumps += 1
            self.largest_jump_ns = max(self.largest_jump_ns, self.latest_ns - now_ns)
        self.held_messages += 1
        return self.latest_ns

    def summary(self) -> str:
        """Return a one-line account of the backward jumps ('' when there were none)."""
        if not self.backward_jumps:
            return ''
        return (f'the clock went backwards {self.backward_jumps} time(s) (largest '
                f'{self.largest_jump_ns * 1e-9:.3f} s); {self.held_messages} message(s) were '
                'stamped with the latest time already recorded')
