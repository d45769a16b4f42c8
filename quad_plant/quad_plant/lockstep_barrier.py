"""
Many lockstep vehicles on one simulated clock: the barrier, with no ROS in it.

One lockstep plant owns its simulated time: it publishes a state, waits for the motor command
that answers it, steps. Several of them each publishing ``/clock`` make simulated time jump
backwards for every ``use_sim_time`` node. The lockstep coordinator
(``quad_plant.lockstep_coordinator``) sits between each vehicle's controller and its plant
(the controller's ``motor_command`` remapped to ``pending_motor_command``, the plant's
``/clock`` remapped away) and publishes the one ``/clock``. :class:`LockstepBarrier` decides,
from the answers' stamps alone (the payload is carried, never read), which commands go on to
the plants and what simulated time every vehicle has reached:

* an answer waits (*pending*) until every vehicle that takes part has one pending; then the
  pending answers with the smallest stamp go on together, and that stamp is the common
  simulated time (``/clock``): every vehicle has published its state at that time. With equal
  control periods all vehicles go on at once; with different periods the ones behind go first,
  so no vehicle's state is ever more than one of its own periods ahead of the clock. The clock
  only moves forward (a stamp that is not ahead of it is released but not published);
* a second answer to a pending stamp (the plant re-published a state the barrier was holding)
  is a *duplicate*: dropped, the first answer is kept, as the plant itself keeps the first;
* an answer to the stamp last sent on (the plant re-published because that command has not
  reached it, or is slow) is sent on again at once, the first answer's payload (*resent*);
* an answer older than that is *stale*: dropped;
* an answer newer than the pending one (the plant stepped without the barrier: another node
  commands it) replaces it (*superseded*);
* stall: once answers have come, no release for longer than ``stall_timeout`` (wall time) is
  WARN, naming the vehicles that have not answered, until the next release; like the single
  plant's lockstep stall;
* the end: once the common time reaches ``end_ns`` (the plants' ``max_sim_time``, when given)
  the run is *finished*: no stall is reported while the stopped plants no longer step;
* a vehicle *leaves* (its plant or its controller is gone: the node watches the graph), and the
  others go on without it; it may *join* again later and starts afresh (its own stamps, e.g.
  a restarted plant's from 0; the clock holds until it is no longer the one behind).

Times: ``now`` is a monotonic wall clock [s]; stamps are integer nanoseconds of simulated time.
Events (log lines) are queued like quad_plant.supervisor's and taken by the node.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import re
from typing import Any, Optional, Sequence

#: The outcomes of :meth:`LockstepBarrier.answer`, each counted in /diagnostics.
OUTCOMES = ('held', 'released', 'duplicate', 'resent', 'stale', 'superseded', 'unknown',
            'absent')
#: A vehicle name: a ROS namespace (relative or absolute), e.g. ``v0``, ``/fleet/uav_1``.
NAMESPACE = re.compile(r'/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')
#: Most vehicles one coordinator takes.
MAX_VEHICLES = 256
#: Longest vehicle namespace [characters] (rmw limits a topic name to about 256).
MAX_NAME = 200
#: Vehicle names quoted in one log line at most.
MAX_NAMED = 8


def vehicle_names(values: Sequence[str]) -> tuple[str, ...]:
    """
    Return the vehicles' namespaces, checked: valid ROS namespaces, at least one, each once.

    Raises a one-line ValueError (what, which entry, what is allowed).
    """
    names = list(values)
    if not names:
        raise ValueError('parameter vehicles = []: give at least one vehicle namespace')
    if len(names) > MAX_VEHICLES:
        raise ValueError(f'parameter vehicles: {len(names)} namespaces, at most {MAX_VEHICLES}')
    seen: set[str] = set()
    for index, name in enumerate(names):
        if not isinstance(name, str) or len(name) > MAX_NAME or not NAMESPACE.fullmatch(name):
            shown = repr(name) if len(repr(name)) <= 40 else repr(name)[:40] + '...'
            raise ValueError(f'parameter vehicles[{index}] = {shown}: must be a ROS namespace '
                             f'(letters, digits, _ in /-separated tokens, e.g. v0 or /fleet/v0; '
                             f'at most {MAX_NAME} characters)')
        if name.lstrip('/') in seen:
            raise ValueError(f'parameter vehicles[{index}] = {name!r}: given twice')
        seen.add(name.lstrip('/'))
    return tuple(names)


def named(vehicles: Sequence[str]) -> str:
    """Return at most MAX_NAMED vehicle names for a log line, saying how many more."""
    shown = ', '.join(vehicles[:MAX_NAMED])
    more = len(vehicles) - MAX_NAMED
    return f'{shown} and {more} more' if more > 0 else shown


@dataclass(frozen=True)
class Forward:
    """One command to send on to its vehicle's plant (``payload`` as it came, e.g. bytes)."""

    vehicle: str
    stamp_ns: int
    payload: Any


@dataclass(frozen=True)
class Release:
    """What to do now: publish ``clock_ns`` on /clock (if not None), then send ``forwards``."""

    outcome: str = 'held'
    forwards: tuple[Forward, ...] = ()
    clock_ns: Optional[int] = None


@dataclass(frozen=True)
class Event:
    """A line for the log: ``level`` info or warning; ``kind`` groups throttled lines."""

    level: str
    text: str
    kind: str = ''


@dataclass
class _Vehicle:
    """What the barrier knows of one vehicle."""

    name: str
    active: bool = True
    pending: Optional[Forward] = None
    released: Optional[Forward] = None
    answers: int = 0
    last_answer: Optional[float] = None  # wall time


@dataclass
class Counters:
    """Answers by outcome, releases, stalls, vehicles that left; all since the start."""

    outcomes: dict[str, int] = field(default_factory=lambda: dict.fromkeys(OUTCOMES, 0))
    releases: int = 0
    commands_forwarded: int = 0
    clocks_published: int = 0
    stall_entries: int = 0
    vehicles_left: int = 0


class LockstepBarrier:
    """The lockstep barrier of N vehicles (see the module doc)."""

    def __init__(self, vehicles: Sequence[str], stall_timeout: float, now: float,
                 clock_period_ns: int = 0, end_ns: int = 0) -> None:
        """
        Start with every vehicle taking part and none answered.

        ``clock_period_ns``: publish /clock at most once per this much simulated time;
        ``end_ns``: the simulated time the plants stop at (0: they run on).
        """
        self.vehicles = {name: _Vehicle(name) for name in vehicle_names(vehicles)}
        self.stall_timeout = stall_timeout
        self.clock_period_ns = clock_period_ns
        self.end_ns = end_ns
        self.clock_ns: Optional[int] = None  # the common simulated time reached
        self.published_clock_ns: Optional[int] = None
        self.started = False
        self.stalled = False
        self.last_progress = now
        self.counters = Counters()
        self._events: list[Event] = []

    # -- events ---------------------------------------------------------------------------
    def take_events(self) -> list[Event]:
        """Return and forget the log lines queued since the last call."""
        events, self._events = self._events, []
        return events

    @property
    def has_news(self) -> bool:
        """Tell whether log lines are queued (a cheap check per answer)."""
        return bool(self._events)

    # -- answers --------------------------------------------------------------------------
    def answer(self, vehicle: str, stamp_ns: int, payload: Any, now: float) -> Release:
        """Take the controller's answer of ``vehicle`` to its state at ``stamp_ns``."""
        state = self.vehicles.get(vehicle)
        if state is None:
            return self._count(Release('unknown'))
        if not state.active:
            return self._count(Release('absent'))
        state.answers += 1
        state.last_answer = now
        if not self.started:
            self.started = True
            self.last_progress = now
        pending, released = state.pending, state.released
        if pending is not None:
            if stamp_ns == pending.stamp_ns:
                return self._count(Release('duplicate'))
            if stamp_ns < pending.stamp_ns:
                return self._count(Release('stale'))
            state.pending = Forward(vehicle, stamp_ns, payload)
            self._count(Release('superseded'))
            return self._release(now, counted=False)
        if released is not None and stamp_ns <= released.stamp_ns:
            if stamp_ns < released.stamp_ns:
                return self._count(Release('stale'))
            self.counters.commands_forwarded += 1
            return self._count(Release('resent', (released,)))
        state.pending = Forward(vehicle, stamp_ns, payload)
        return self._release(now)

    def _count(self, release: Release) -> Release:
        self.counters.outcomes[release.outcome] += 1
        return release

    def _release(self, now: float, counted: bool = True) -> Release:
        """Send on the pending answers with the smallest stamp once every vehicle has one."""
        active = [v for v in self.vehicles.values() if v.active]
        if not active or any(v.pending is None for v in active):
            return self._count(Release('held')) if counted else Release('held')
        common = min(v.pending.stamp_ns for v in active)  # type: ignore[union-attr]
        forwards = []
        for v in active:
            if v.pending.stamp_ns == common:  # type: ignore[union-attr]
                forwards.append(v.pending)
                v.released, v.pending = v.pending, None
        self.counters.releases += 1
        self.counters.commands_forwarded += len(forwards)
        self.last_progress = now
        if self.stalled:
            self.stalled = False
            self._events.append(Event('info', f'lockstep: every vehicle answered again at '
                                      f't={common * 1e-9:.3f} s'))
        clock = None
        if self.clock_ns is None or common > self.clock_ns:
            self.clock_ns = common
            due = (self.published_clock_ns is None
                   or common >= self.published_clock_ns + self.clock_period_ns)
            if due:
                clock = common
                self.published_clock_ns = common
                self.counters.clocks_published += 1
        if counted:
            self.counters.outcomes['released'] += 1
        return Release('released', tuple(forwards), clock)

    # -- vehicles coming and going --------------------------------------------------------
    def leave(self, vehicle: str, reason: str, now: float) -> Release:
        """``vehicle`` is gone (``reason`` says why); the others go on without it."""
        state = self.vehicles[vehicle]
        if not state.active:
            return Release('held')
        state.active = False
        state.pending = None
        self.counters.vehicles_left += 1
        left = [v.name for v in self.vehicles.values() if v.active]
        self._events.append(Event('warning', f'lockstep: vehicle {vehicle} left ({reason}); '
                                  f'{len(left)} go on' + (f': {named(left)}' if left else '')))
        return self._release(now, counted=False)

    def join(self, vehicle: str, now: float) -> None:
        """``vehicle`` is back (after :meth:`leave`); its stamps start afresh."""
        state = self.vehicles[vehicle]
        if state.active:
            return
        self.vehicles[vehicle] = _Vehicle(vehicle)
        self.last_progress = now
        self._events.append(Event('info', f'lockstep: vehicle {vehicle} joined again'))

    # -- watchdog -------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """Tell whether the common time has reached ``end_ns`` (the plants have stopped)."""
        return bool(self.end_ns) and self.clock_ns is not None and self.clock_ns >= self.end_ns

    def awaited(self) -> list[str]:
        """Return the active vehicles whose answer the next release waits for."""
        return [v.name for v in self.vehicles.values() if v.active and v.pending is None]

    def watchdog(self, now: float) -> None:
        """Update the stall warning: no release for longer than ``stall_timeout``."""
        if not self.started or self.stalled or self.finished \
                or not any(v.active for v in self.vehicles.values()):
            return
        silent = now - self.last_progress
        if silent <= self.stall_timeout:
            return
        self.stalled = True
        self.counters.stall_entries += 1
        at = f't={self.clock_ns * 1e-9:.3f} s' if self.clock_ns is not None else 'the start'
        waiting = [v.name for v in self.vehicles.values() if v.active and v.pending is not None]
        self._events.append(Event(
            'warning', f'lockstep stalled at {at}: no answer from {named(self.awaited())} for '
            f'{silent:.3f} s (> stall_timeout {self.stall_timeout:g} s)'
            + (f'; {named(waiting)} wait' if waiting else '')))

    # -- status ---------------------------------------------------------------------------
    def status(self) -> tuple[int, str, dict[str, str]]:
        """Level (0 OK, 1 WARN), message and key/values for /diagnostics."""
        active = [v.name for v in self.vehicles.values() if v.active]
        left = [v.name for v in self.vehicles.values() if not v.active]
        clock = f'{self.clock_ns * 1e-9:.6f}' if self.clock_ns is not None else 'none'
        if self.stalled:
            level, message = 1, f'lockstep stalled: no answer from {named(self.awaited())}'
        elif self.finished:
            level, message = 0, 'finished (max_sim_time reached)'
        elif not active:
            level, message = 0, 'every vehicle has left'
        elif not self.started:
            level, message = 0, 'waiting for the first answers'
        else:
            level, message = 0, f'running: {len(active)} vehicles'
        counters = self.counters
        values = {'vehicles': named(list(self.vehicles)), 'active_vehicles': str(len(active)),
                  'left_vehicles': named(left) or 'none', 'sim_time': clock,
                  'lockstep_stalled': 'true' if self.stalled else 'false',
                  'releases': str(counters.releases),
                  'commands_forwarded': str(counters.commands_forwarded),
                  'clocks_published': str(counters.clocks_published),
                  'stall_entries': str(counters.stall_entries),
                  'awaited': named(self.awaited()) if self.started else 'all'}
        values.update({f'answers_{k}': str(n) for k, n in counters.outcomes.items()})
        return level, message, values
