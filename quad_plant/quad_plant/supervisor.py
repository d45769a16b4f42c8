"""
The plant's supervision, with no ROS in it: what to do with each motor command, and when.

:class:`PlantSupervisor` takes times and decoded values and returns decisions; the plant node
(``plant_node``, also inside ``attitude_sim``) only decodes messages, calls it, and publishes.
It holds:

* command validation (:func:`command_voltages`) and clamping to the supply range;
* the failsafe (realtime): no valid command for longer than ``command_timeout`` (wall time)
  applies ``hover`` (the hover voltage on all motors) or ``off`` (all at ``voltage_min``) until
  the next valid command;
* the lockstep handshake: which command steps the simulation, when to re-publish an unanswered
  state, and the stall warning: no answer for longer than ``lockstep_timeout`` (wall time) is
  WARN, cleared by the next answer (the re-publish does not clear it);
* commands that answer no current state, counted as ``stale_commands`` and ignored (see below);
* more than one command source (distinct publishers on ``motor_command``, of which more than
  one sends: see :attr:`PlantSupervisor.conflict`): ERROR, and with the ``refuse`` policy every
  command is refused until one source is left;
* the per-kind counters and the status /diagnostics reports, with every echoed string capped
  (:func:`cap_text`), so that a hostile message cannot make the status or the log huge.

Time bases. ``now`` is a monotonic wall clock [s]: ``command_timeout`` and ``lockstep_timeout``
are wall-clock durations. ``clock_ns`` is the base the plant stamps its states in: ROS time
(the wall clock) in realtime, simulated time in lockstep. A command echoes the stamp of the state
it answers; its *age* is ``clock_ns - stamp`` in that base, and a command answers a current state
when:

* realtime: its age is within ``command_timeout`` either way. An older one answers a state
  the vehicle has left (a controller stopped with SIGSTOP and resumed sends its queue of answers
  to states 0.5 s old): it must neither move the motors nor release the failsafe. A stamp
  further ahead answers no state the plant has published.
* lockstep: its stamp is the awaited state's. Simulated time stands still while the plant
  waits, so the awaited state is never old, whatever the wall time (a controller resumed after
  SIGSTOP answers it and the run goes on, deterministic); every other stamp is older in
  simulated time (a second answer to a re-published state) or answers no state.

Events (log lines) are queued and taken by the caller with :meth:`PlantSupervisor.take_events`;
``diagnostics_due`` asks for an immediate /diagnostics on a transition (failsafe, stall,
sources).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from quad_msgs_util.ros.latency_histogram import LatencyHistogram

TIME_MODES = ('realtime', 'lockstep')
FAILSAFES = ('hover', 'off')
#: What to do while more than one node publishes motor commands.
SOURCE_POLICIES = ('warn', 'refuse')
#: Kinds of rejected motor commands, each counted in /diagnostics as ``rejected_<kind>``.
COMMAND_ERRORS = ('unknown_name', 'names', 'length', 'non_finite', 'malformed')
#: Longest string echoed into /diagnostics or the log (``last_error``, a status message).
MAX_ECHO = 300
#: Longest single value (a joint name, a node name) quoted inside such a string.
MAX_QUOTED = 40

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels


def cap_text(text: str, limit: int = MAX_ECHO) -> str:
    """Return ``text`` cut to ``limit`` characters, saying how much was cut."""
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text) - limit} more characters)'


def quoted(values: Sequence[object], count: int = 4) -> str:
    """Show at most ``count`` values, each repr cut to MAX_QUOTED characters."""
    shown = []
    for value in list(values[:count]):
        text = repr(value)
        shown.append(text if len(text) <= MAX_QUOTED else f'{text[:MAX_QUOTED]}...')
    more = f', ... ({len(values) - count} more)' if len(values) > count else ''
    return f'[{", ".join(shown)}{more}]'


class CommandError(ValueError):
    """A motor command that cannot be applied; ``kind`` is one of COMMAND_ERRORS."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(cap_text(reason))
        self.kind = kind


def command_voltages(names: Sequence[str], efforts: Sequence[float],
                     rotors: Sequence[str]) -> list[float]:
    """
    Return the motor voltages of a rotor JointState's names and efforts, in ``rotors`` order.

    Names, when given, must be the rotor names in any order, each once, with one effort
    each; without names there must be exactly one effort per rotor (rotor order). Raises
    :class:`CommandError` (one capped line, with its kind) otherwise or for NaN/Inf efforts.
    """
    names = list(names)
    efforts = list(efforts)
    if len(names) == len(efforts) == len(rotors) and tuple(names) == tuple(rotors):
        pass  # in rotor order, as our controller sends it: valid names, nothing to reorder
    elif names:
        allowed = ', '.join(rotors)
        unknown = [n for n in names if n not in rotors]
        if unknown:
            raise CommandError('unknown_name', f'motor command joint names {quoted(unknown)} '
                               f'unknown: must be {allowed}')
        if sorted(names) != sorted(rotors):
            raise CommandError('names', f'motor command names {quoted(names, 8)}: must be '
                               f'{allowed}, each once')
        if len(efforts) != len(names):
            raise CommandError('length', f'motor command with {len(names)} names and '
                               f'{len(efforts)} efforts: must have one effort per name')
        by_name = dict(zip(names, efforts))
        efforts = [by_name[name] for name in rotors]
    elif len(efforts) != len(rotors):
        raise CommandError('length', f'motor command with {len(efforts)} efforts and no '
                           f'names: must have {len(rotors)} ({rotors[0]}..{rotors[-1]} order)')
    if not all(math.isfinite(v) for v in efforts):
        raise CommandError('non_finite', f'motor command efforts {quoted(efforts)}: must be '
                           'finite volts')
    return [float(v) for v in efforts]


@dataclass
class SupervisorSettings:
    """The run-time parameters the supervision depends on (validated by the caller)."""

    command_timeout: float = 0.1  # s wall: realtime failsafe, and the age bound of a command
    lockstep_timeout: float = 0.5  # s wall: lockstep re-publish and stall warning
    failsafe: str = 'hover'
    multiple_command_sources: str = 'warn'


@dataclass(frozen=True)
class Event:
    """A line for the log: ``level`` info, warning or error; ``kind`` groups throttled lines."""

    level: str
    text: str
    kind: str = ''  # non-empty: throttle per kind (a flood of one kind hides no other)


@dataclass(frozen=True)
class CommandDecision:
    """What to do with one motor command."""

    outcome: str  # 'applied', 'step' (lockstep: advance now), 'rejected', 'stale', 'refused'
    voltages: Optional[tuple[float, ...]] = None

    @property
    def step(self) -> bool:
        """Tell whether the lockstep simulation advances one control period now."""
        return self.outcome == 'step'


@dataclass(frozen=True)
class Status:
    """What /diagnostics reports: a level, a message and the key/values (all strings)."""

    level: int
    message: str
    values: dict[str, str]


class PlantSupervisor:
    """Supervision of one plant: commands in, decisions and status out (see module doc)."""

    def __init__(self, time_mode: str, rotors: Sequence[str], voltage_min: float,
                 voltage_max: float, hover_voltage: float, settings: SupervisorSettings,
                 now: float) -> None:
        if time_mode not in TIME_MODES:
            raise ValueError(f'time_mode = {time_mode!r}: must be one of {", ".join(TIME_MODES)}')
        self.time_mode = time_mode
        self.lockstep = time_mode == 'lockstep'
        self.rotors = tuple(rotors)
        self.voltage_min, self.voltage_max = voltage_min, voltage_max
        self.hover_voltage = hover_voltage
        self.settings = settings
        self.voltages = [hover_voltage] * len(self.rotors)
        # counters
        self.commands_received = 0  # valid (decoded, checked) commands, applied or not
        self.bad_commands = 0
        self.rejected = dict.fromkeys(COMMAND_ERRORS, 0)
        self.clamped_commands = 0
        self.stale_commands = 0
        self.refused_commands = 0
        self.lockstep_timeouts = 0
        self.failsafe_entries = 0
        self.stall_entries = 0
        self.latencies = LatencyHistogram()
        # state
        self.failsafe_active = False
        self.stalled = False
        self.done = False
        self.started = not self.lockstep
        self.last_error = ''
        self.last_command_time = now  # wall time of the last applied command (or the start)
        self.awaiting_ns: Optional[int] = None
        self.published_time = now
        self.command_sources = 0  # publishers in the graph
        self.source_names: tuple[str, ...] = ()
        self._last_sequence: Optional[int] = None
        self._jumps_back = 0
        self._sequence_unknown = False
        self._conflict_reported = False
        self.diagnostics_due = False
        self._events: list[Event] = []

    # -- events ---------------------------------------------------------------------------
    @property
    def has_news(self) -> bool:
        """Tell whether log lines are queued or /diagnostics is due (a cheap check per step)."""
        return bool(self._events) or self.diagnostics_due

    def take_events(self) -> list[Event]:
        """Return and forget the log lines queued since the last call."""
        events, self._events = self._events, []
        return events

    def _error(self, text: str, kind: str = '', level: str = 'warning') -> None:
        self.last_error = cap_text(text)
        self._events.append(Event(level, self.last_error, kind))

    def _info(self, text: str) -> None:
        self._events.append(Event('info', cap_text(text)))

    # -- commands -------------------------------------------------------------------------
    def reject_malformed(self, reason: str) -> CommandDecision:
        """Count bytes that are no JointState (``reason`` says why; it is capped)."""
        return self._reject(CommandError('malformed', reason))

    def _reject(self, error: CommandError) -> CommandDecision:
        self.bad_commands += 1
        self.rejected[error.kind] += 1
        self._error(f'rejected motor command ({error.kind}): {error}', error.kind)
        return CommandDecision('rejected')

    def _clamp(self, voltages: list[float]) -> list[float]:
        """Clamp finite voltages to the supply range (as the supply would); count it."""
        low, high = self.voltage_min, self.voltage_max
        clamped = [min(max(v, low), high) for v in voltages]
        if clamped != voltages:
            self.clamped_commands += 1
            self._error(f'motor command voltages {quoted(voltages)} outside [{low:g}, '
                        f'{high:g}] V: clamped', 'clamped')
        return clamped

    def on_command(self, now: float, clock_ns: int, stamp_ns: int, names: Sequence[str],
                   efforts: Sequence[float], sim_time: float = 0.0) -> CommandDecision:
        """
        Decide about one decoded motor command received at ``now`` (see the module doc).

        ``clock_ns`` is the plant's current stamp time (ROS time in realtime, simulated time
        in lockstep); ``sim_time`` only goes into log lines. An applied realtime command
        replaces the held voltages; a lockstep answer to the awaited state returns ``step``:
        advance one control period with its voltages, then publish the next state
        (:meth:`state_published`). Only applied commands are clamped (and counted so).
        """
        try:
            voltages = command_voltages(names, efforts, self.rotors)
        except CommandError as error:
            return self._reject(error)
        self.commands_received += 1
        if self.commands_received == 1:
            self._info(f'first motor command at t={sim_time:.3f} s')
        if self.settings.multiple_command_sources == 'refuse' and self.conflict:
            self.refused_commands += 1
            return CommandDecision('refused')
        if not self._answers_current_state(clock_ns, stamp_ns):
            self.stale_commands += 1
            return CommandDecision('stale')
        voltages = self._clamp(voltages)
        self.voltages = voltages
        self.last_command_time = now
        if self.stalled:
            self.stalled = False
            self.diagnostics_due = True
            self._info(f'lockstep: commands are back at t={sim_time:.3f} s')
        if self.failsafe_active:
            self.failsafe_active = False
            self.diagnostics_due = True
            self._info('motor commands are back: failsafe released')
        if not self.lockstep:
            latency = (clock_ns - stamp_ns) * 1e-9
            if latency >= 0.0:
                self.latencies.append(latency)
            return CommandDecision('applied', tuple(voltages))
        self.latencies.append(now - self.published_time)
        self.awaiting_ns = None
        return CommandDecision('step', tuple(voltages))

    def _answers_current_state(self, clock_ns: int, stamp_ns: int) -> bool:
        if self.lockstep:
            return not self.done and self.awaiting_ns is not None and stamp_ns == self.awaiting_ns
        age = (clock_ns - stamp_ns) * 1e-9
        if abs(age) <= self.settings.command_timeout:
            return True
        where = 'older' if age > 0 else 'ahead'
        self._error(f'ignored a motor command stamped {abs(age):.3f} s {where} than the plant '
                    f'clock (> command_timeout {self.settings.command_timeout:g} s): it '
                    'answers no current state', 'stale')
        return False

    # -- realtime ---------------------------------------------------------------------------
    def realtime_voltages(self, now: float) -> list[float]:
        """Return the voltages to hold now: the last command's, or the failsafe's when stale."""
        age = now - self.last_command_time
        if age > self.settings.command_timeout and not self.failsafe_active:
            self.failsafe_active = True
            self.failsafe_entries += 1
            self.diagnostics_due = True
            self._error(f'no motor command for {age:.3f} s (> command_timeout '
                        f'{self.settings.command_timeout:g} s): failsafe '
                        f'{self.settings.failsafe}')
        return self.failsafe_voltages() if self.failsafe_active else self.voltages

    def failsafe_voltages(self) -> list[float]:
        """Voltages of the documented safe behaviour."""
        if self.settings.failsafe == 'hover':
            return [self.hover_voltage] * len(self.rotors)
        return [self.voltage_min] * len(self.rotors)

    # -- lockstep ---------------------------------------------------------------------------
    def start(self, now: float) -> None:
        """Lockstep: the subscribers are there; the first state goes out now."""
        self.started = True
        self.last_command_time = now

    def state_published(self, now: float, stamp_ns: int) -> None:
        """Lockstep: the state stamped ``stamp_ns`` was published at ``now``; await its answer."""
        self.awaiting_ns = stamp_ns
        self.published_time = now

    def lockstep_watchdog(self, now: float, sim_time: float) -> bool:
        """Lockstep: update the stall warning; return True to re-publish the awaited state."""
        if not self.started or self.done:
            return False
        timeout = self.settings.lockstep_timeout
        silent = now - self.last_command_time
        if silent > timeout and not self.stalled:
            self.stalled = True
            self.stall_entries += 1
            self.diagnostics_due = True
            self._error(f'lockstep stalled at t={sim_time:.3f} s: no command for {silent:.3f} s '
                        f'(> lockstep_timeout {timeout:g} s)')
        if self.awaiting_ns is not None and now - self.published_time > timeout:
            self.lockstep_timeouts += 1
            self.last_error = (f'no command for the state at t={sim_time:.3f} s within '
                               f'{timeout:g} s; re-published')
            self._events.append(Event('warning', self.last_error, 'republish'))
            return True
        return False

    def finish(self) -> None:
        """max_sim_time is reached: no more steps, no more stall warnings."""
        self.done = True
        self.stalled = False

    # -- command sources --------------------------------------------------------------------
    @property
    def conflict(self) -> bool:
        """
        Tell whether more than one command source is live: ERROR, and ``refuse`` refuses.

        More than one publisher in the graph, and either no publication sequence numbers to
        tell them apart, or at least two jumps back since the count went up: each writer
        numbers its messages 1, 2, 3, ... so two writers sending interleave, while a writer
        started after a crashed one jumps back once. A crashed (SIGKILL) or stopped
        controller stays in the DDS graph until its participant's lease ends (about 20 s with
        Fast DDS' defaults); it is still counted in ``command_sources`` but, sending nothing,
        is no conflict: a replacement is not refused meanwhile.
        """
        return self.command_sources > 1 and (self._sequence_unknown
                                             or self._jumps_back >= 2)

    def observe_sources(self, names: Sequence[str]) -> None:
        """
        Take the nodes that publish motor commands now (one entry per publisher, by gid).

        Counted as distinct publishers, not as answers per state: in lockstep a re-published
        state makes one slow controller answer twice.
        """
        count = len(names)
        if count > self.command_sources:
            self._jumps_back = 0  # a new publisher: look at the sequence numbers afresh
        if count > 1 and count != self.command_sources and not self.conflict:
            self._info(f'{count} motor command publishers {quoted(list(names))}, one sending '
                       'so far (a stopped or crashed controller stays in the DDS graph until '
                       'its lease ends)')
        self.command_sources = count
        self.source_names = tuple(names)
        self._update_conflict()

    def note_publication(self, sequence: Optional[int]) -> None:
        """Take the publication sequence number of a motor command (None: not available)."""
        if sequence is None:
            self._sequence_unknown = True
        else:
            if self._last_sequence is not None and sequence <= self._last_sequence:
                self._jumps_back += 1
            self._last_sequence = sequence
        if self.command_sources > 1:
            self._update_conflict()

    def _update_conflict(self) -> None:
        conflict = self.conflict
        if conflict == self._conflict_reported:
            return
        self._conflict_reported = conflict
        self.diagnostics_due = True
        policy = self.settings.multiple_command_sources
        if conflict:
            action = ('every command refused until one is left' if policy == 'refuse'
                      else 'commands from all of them applied')
            self._error(f'{self.command_sources} motor command sources '
                        f'{quoted(list(self.source_names))}: {action} '
                        f'(multiple_command_sources {policy})', level='error')
        else:
            self._info(f'one motor command source again ({self.command_sources} publishers)')

    # -- status -----------------------------------------------------------------------------
    def status(self, now: float, sim_time: float) -> Status:
        """Level, message and values for /diagnostics."""
        settings = self.settings
        if self.conflict:
            level = ERROR
            message = cap_text(f'{self.command_sources} motor command sources: '
                               + ('refusing commands'
                                  if settings.multiple_command_sources == 'refuse'
                                  else 'applying all'))
        elif self.failsafe_active:
            level, message = WARN, f'failsafe {settings.failsafe}: motor commands stale'
        elif self.stalled:
            level, message = WARN, f'lockstep stalled at t={sim_time:.3f} s: no command'
        elif self.done:
            level, message = OK, 'finished (max_sim_time reached)'
        else:
            level = OK
            message = 'running' if self.commands_received else 'waiting for commands'
        p50, p99, worst = self.latency_percentiles()
        values = {
            'sim_time': f'{sim_time:.6f}', 'time_mode': self.time_mode,
            'commands_received': str(self.commands_received),
            'failsafe': 'true' if self.failsafe_active else 'false',
            'failsafe_mode': settings.failsafe,
            'lockstep_stalled': 'true' if self.stalled else 'false',
            'command_age_s': f'{now - self.last_command_time:.3f}',
            'command_sources': str(self.command_sources),
            'command_source_nodes': cap_text(', '.join(self.source_names)),
            'command_sources_conflict': 'true' if self.conflict else 'false',
            'multiple_command_sources': settings.multiple_command_sources,
            'bad_commands': str(self.bad_commands),
            'stale_commands': str(self.stale_commands),
            'refused_commands': str(self.refused_commands),
            'lockstep_timeouts': str(self.lockstep_timeouts),
            'stall_entries': str(self.stall_entries),
            'failsafe_entries': str(self.failsafe_entries),
            'latency_p50_ms': f'{p50 * 1e3:.3f}', 'latency_p99_ms': f'{p99 * 1e3:.3f}',
            'latency_max_ms': f'{worst * 1e3:.3f}', 'last_error': cap_text(self.last_error),
            'clamped_commands': str(self.clamped_commands),
        }
        values.update({f'rejected_{kind}': str(n) for kind, n in self.rejected.items()})
        return Status(level, message, values)

    def latency_percentiles(self) -> tuple[float, float, float]:
        """p50, p99 and max of the command latencies since the start [s] (to 0.01 ms)."""
        return self.latencies.percentiles(0.5, 0.99, 1.0)

    def summary(self, sim_time: float) -> str:
        """One line for the log at shutdown."""
        p50, p99, worst = self.latency_percentiles()
        return (f'plant stopped at t={sim_time:.3f} s: {self.commands_received} commands, '
                f'{self.bad_commands} bad, {self.stale_commands} stale, '
                f'{self.refused_commands} refused, {self.lockstep_timeouts} lockstep timeouts, '
                f'{self.failsafe_entries} failsafe entries; latency p50 {p50 * 1e3:.3f} ms '
                f'p99 {p99 * 1e3:.3f} ms max {worst * 1e3:.3f} ms')
