"""External torque disturbances, evaluated by the plant at the start of every physics step."""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence


@dataclass(frozen=True)
class TorquePulse:
    """A constant body torque [N m] applied for ``duration`` seconds from ``start``."""

    start: float
    duration: float
    torque: tuple[float, float, float]

    def __post_init__(self) -> None:
        """Reject pulses that would make the physics non-finite or never end."""
        if not (math.isfinite(self.start) and self.start >= 0.0):
            raise ValueError(f'disturbance start = {self.start}: must be >= 0')
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f'disturbance duration = {self.duration}: must be > 0')
        if len(self.torque) != 3 or not all(math.isfinite(v) for v in self.torque):
            raise ValueError(f'disturbance torque = {list(self.torque)}: must be 3 finite '
                             'numbers (N m, body FLU)')


class DisturbanceSchedule:
    """Sum of the torque pulses active at a given time."""

    def __init__(self, pulses: Sequence[TorquePulse] = ()) -> None:
        self.pulses = tuple(pulses)

    def torque_at(self, time: float) -> tuple[float, float, float]:
        """Total disturbance torque at ``time``."""
        x = y = z = 0.0
        for pulse in self.pulses:
            if pulse.start <= time < pulse.start + pulse.duration:
                x += pulse.torque[0]
                y += pulse.torque[1]
                z += pulse.torque[2]
        return x, y, z
