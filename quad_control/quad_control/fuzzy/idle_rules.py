"""
Detect "the fuzzy law is active, the error is large, and no rule fires": a silent rule base.

With the paper's rule base no rule fires at e_dot = 0, so a vehicle at rest with a new
setpoint gets U = 0 and stays where it is, with nothing saying why (issue 13). This pure
detector turns per-axis samples into events the controller node logs and puts on
/diagnostics:

    detector = IdleRuleDetector()
    for event in detector.update(t, errors, max_strengths, active=law_is_fuzzy):
        log(event.level, event.message)          # 'started' -> WARN, 'cleared' -> INFO

``max_strengths`` per axis is the largest firing strength of that axis' rules at this update
(``max(FuzzySystem.last_strengths)`` while recording, or ``max(rule_strengths(e, e_dot))``);
0 means no rule fired. The condition per axis: ``active`` and ``|error| > error_threshold``
(2 deg) and no rule fired, held without a break for ``hold_time`` (1 s). 'started' is
reported once when it has held that long; 'cleared' once when it stops holding (a rule
fires, the error falls to the threshold, or the fuzzy law is switched off). Time going
backwards (a simulation reset) starts every axis afresh and clears what was reported.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

AXES = ('roll', 'pitch', 'yaw')
DEFAULT_REMEDY = ("the rule base gives U = 0 here (the paper's rules do not act at "
                  'e_dot = 0); for moves from rest use '
                  'fuzzy_file:=<share>/quad_control/config/fuzzy_lyapunov_from_rest.yaml')


@dataclass(frozen=True)
class IdleRuleEvent:
    """One change of an axis' condition."""

    kind: str          # 'started' or 'cleared'
    axis: str
    time: float        # time of the update that changed it [s]
    since: float       # start of the no-rule interval [s]
    error: float       # the axis error at ``time`` [rad]
    message: str

    @property
    def level(self) -> str:
        """Diagnostic level name: WARN while the condition holds, OK once it clears."""
        return 'WARN' if self.kind == 'started' else 'OK'


class IdleRuleDetector:
    """Per-axis timer of "active, |error| > threshold, no rule fired"; see the module doc."""

    def __init__(self, error_threshold: float = math.radians(2.0), hold_time: float = 1.0,
                 axes: Sequence[str] = AXES, remedy: str = DEFAULT_REMEDY) -> None:
        if not (math.isfinite(error_threshold) and error_threshold >= 0.0):
            raise ValueError(f'error_threshold {error_threshold!r}: must be finite and >= 0')
        if not (math.isfinite(hold_time) and hold_time >= 0.0):
            raise ValueError(f'hold_time {hold_time!r}: must be finite and >= 0')
        self.error_threshold = float(error_threshold)
        self.hold_time = float(hold_time)
        self.axes = tuple(axes)
        self.remedy = remedy
        self._since: list[Optional[float]] = [None] * len(self.axes)
        self._reported = [False] * len(self.axes)
        self._last_time: Optional[float] = None

    @property
    def warning_axes(self) -> tuple[str, ...]:
        """Axes whose 'started' has been reported and not yet cleared."""
        return tuple(a for a, on in zip(self.axes, self._reported) if on)

    def reset(self) -> list[IdleRuleEvent]:
        """Forget all timers; no events (use ``update(..., active=False)`` to clear loudly)."""
        self._since = [None] * len(self.axes)
        self._reported = [False] * len(self.axes)
        self._last_time = None
        return []

    def update(self, t: float, errors: Sequence[float], max_strengths: Sequence[float],
               active: bool = True) -> list[IdleRuleEvent]:
        """Feed one controller update; return the events it causes (usually none)."""
        if len(errors) != len(self.axes) or len(max_strengths) != len(self.axes):
            raise ValueError(f'need {len(self.axes)} errors and strengths '
                             f'({", ".join(self.axes)})')
        events: list[IdleRuleEvent] = []
        if self._last_time is not None and t < self._last_time:
            for k, axis in enumerate(self.axes):
                if self._reported[k]:
                    events.append(self._event('cleared', k, t, errors[k],
                                              'time went backwards (reset)'))
            self._since = [None] * len(self.axes)
            self._reported = [False] * len(self.axes)
        self._last_time = t
        for k in range(len(self.axes)):
            error, strength = errors[k], max_strengths[k]
            idle = (active and abs(error) > self.error_threshold and not strength > 0.0)
            if not idle:
                if self._reported[k]:
                    why = ('fuzzy law no longer active' if not active else
                           'a rule fires again' if strength > 0.0 else
                           'error back within the threshold')
                    events.append(self._event('cleared', k, t, error, why))
                self._since[k] = None
                self._reported[k] = False
                continue
            if self._since[k] is None:
                self._since[k] = t
            if not self._reported[k] and t - self._since[k] >= self.hold_time:
                self._reported[k] = True
                events.append(self._event('started', k, t, error, ''))
        return events

    def _event(self, kind: str, k: int, t: float, error: float, why: str) -> IdleRuleEvent:
        axis = self.axes[k]
        since = self._since[k] if self._since[k] is not None else t
        if kind == 'started':
            message = (f'{axis}: no fuzzy rule has fired for {t - since:.1f} s with an error of '
                       f'{math.degrees(error):.1f} deg (threshold '
                       f'{math.degrees(self.error_threshold):.1f} deg): {self.remedy}')
        else:
            message = f'{axis}: fuzzy rules act again ({why})'
        return IdleRuleEvent(kind, axis, t, since, error, message)
