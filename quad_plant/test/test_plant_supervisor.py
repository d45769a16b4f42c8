"""
The plant's supervision as a pure module (quad_plant.supervisor), without rclpy.

Every fault is injected with explicit times, so nothing here sleeps or depends on load:

- motor commands: random and extreme names and efforts (hypothesis) never raise, a valid one
  is applied within the supply range, a bad one is counted under its kind; each kind once,
  its counter, its reason, one throttle kind per kind; clamping;
- the realtime failsafe (hover and off) and its release by the next command;
- commands that answer no current state: after SIGSTOP/SIGCONT of the controller, queued
  commands answering states 0.47-0.49 s old neither move the motors nor release the failsafe
  (issue #12 item 8); the lockstep handshake steps only on the awaited stamp, whatever its
  wall-clock age;
- a stalled lockstep is WARN while no command has come for longer than lockstep_timeout, even
  though the watchdog re-publishes, and OK again at the next answer (issue #12 item 8);
- more than one command source is ERROR; ``refuse`` refuses every command until one is left; a
  slow controller that answers a re-published state twice is one source, and so is a
  replacement of a crashed controller that DDS still lists (issue #12 item 7);
- every string that reaches /diagnostics or the log is capped (issue #12 item 9: a 1 MB joint
  name made a 1,000,121-character ``last_error``);
- the parameter table: every check (the README table and config/plant.yaml: in
  tests/repository/test_parameter_tables.py).
"""

from __future__ import annotations

import math
import os
from typing import Any

from hypothesis import given, settings, strategies as st
import pytest
from quad_plant.plant_parameters import check_value, PLANT_PARAMETERS, SPECS
from quad_plant.supervisor import (cap_text, COMMAND_ERRORS, command_voltages, ERROR, MAX_ECHO,
                                   OK, PlantSupervisor, SupervisorSettings, WARN)

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
V_MIN, V_MAX, HOVER = 0.0, 12.0, 5.888
NS = 1_000_000_000
WALL_NS = 1_797_000_000 * NS  # a plant clock reading in realtime (ROS time = wall clock)
CAPPED = MAX_ECHO + 40  # the cap plus its '... (N more characters)'
EXAMPLES = int(os.environ.get('QUAD_PROPERTY_EXAMPLES', '200')) * 2  # tools/soak.sh raises it


def supervisor(time_mode: str = 'realtime', now: float = 100.0, **settings: Any
               ) -> PlantSupervisor:
    return PlantSupervisor(time_mode, ROTORS, V_MIN, V_MAX, HOVER,
                           SupervisorSettings(**settings), now)


def command(s: PlantSupervisor, now: float, age: float = 0.001, volts: float = 6.0,
            names: Any = ROTORS, efforts: Any = None) -> str:
    """Give a realtime command answering the state of ``age`` s before now; its outcome."""
    efforts = [volts] * 4 if efforts is None else efforts
    return s.on_command(now, WALL_NS, WALL_NS - round(age * NS), names, efforts).outcome


# -- commands -----------------------------------------------------------------------------------
EXTREMES = [0.0, -0.0, 1.0, -1.0, 6.0, 1e6, -1e6, 1e300, 1.7976931348623157e308, 5e-324,
            math.nan, math.inf, -math.inf]
efforts_lists = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                   st.sampled_from(EXTREMES), st.floats(0.0, 12.0)),
                         max_size=8)
name_lists = st.one_of(st.just([]), st.permutations(list(ROTORS)),
                       st.lists(st.one_of(st.sampled_from(ROTORS + ('', 'rotor_5', 'x')),
                                          st.text(max_size=12)), max_size=8))


def is_valid(names: list[str], efforts: list[float]) -> bool:
    if names:
        if sorted(names) != sorted(ROTORS) or len(efforts) != 4:
            return False
    elif len(efforts) != 4:
        return False
    return all(math.isfinite(v) for v in efforts)


@settings(max_examples=EXAMPLES, deadline=None, database=None)
@given(names=name_lists, efforts=efforts_lists)
def test_any_command_is_applied_in_range_or_counted_under_its_kind(names: list[str],
                                                                   efforts: list[float]
                                                                   ) -> None:
    s = supervisor()
    outcome = command(s, 100.0, names=names, efforts=efforts)
    if is_valid(names, efforts):
        assert outcome == 'applied' and s.commands_received == 1 and s.bad_commands == 0
        assert all(V_MIN <= v <= V_MAX for v in s.voltages)
        if names:
            by_name = dict(zip(names, efforts))
            assert s.voltages == [min(max(by_name[r], V_MIN), V_MAX) for r in ROTORS]
    else:
        assert outcome == 'rejected' and s.bad_commands == 1 and s.commands_received == 0
        assert sum(s.rejected.values()) == 1
        assert s.last_error.startswith('rejected motor command ('), s.last_error
        assert s.voltages == [HOVER] * 4, 'a bad command moved the motors'
    status = s.status(100.0, 0.0)
    assert all(len(v) <= CAPPED for v in status.values.values())


def test_each_kind_is_counted_and_throttled_on_its_own() -> None:
    cases = {
        'unknown_name': (['rotor_1', 'rotor_2', 'rotor_3', 'propeller'], [6.0] * 4),
        'names': (['rotor_1', 'rotor_1', 'rotor_3', 'rotor_4'], [6.0] * 4),
        'length': ([], [6.0, 6.0, 6.0]),
        'non_finite': ([], [6.0, math.nan, 6.0, math.inf]),
    }
    s = supervisor()
    assert command(s, 100.0, volts=7.0) == 'applied'
    s.take_events()
    for kind, (names, efforts) in cases.items():
        for _ in range(50):
            assert command(s, 100.0, names=names, efforts=efforts) == 'rejected'
        assert s.rejected[kind] == 50
        assert s.last_error.startswith(f'rejected motor command ({kind})')
        events = s.take_events()
        assert len(events) == 50 and {e.kind for e in events} == {kind}  # throttled per kind
    s.reject_malformed('undecodable JointState of 3 bytes (truncated)')
    assert s.rejected['malformed'] == 1
    assert s.voltages == [7.0] * 4, 'a bad command replaced the good one'
    assert command(s, 100.0, volts=1e9) == 'applied'  # finite, beyond the supply: clamped
    assert s.voltages == [V_MAX] * 4 and s.clamped_commands == 1
    assert 'clamped' in s.last_error and s.take_events()[-1].kind == 'clamped'
    values = s.status(100.0, 0.0).values
    for kind in cases:
        assert values[f'rejected_{kind}'] == '50', values
    assert values['bad_commands'] == '201' and values['clamped_commands'] == '1'
    assert set(COMMAND_ERRORS) == {k[len('rejected_'):] for k in values if
                                   k.startswith('rejected_')}


def test_command_voltages_orders_by_name() -> None:
    assert command_voltages(['rotor_3', 'rotor_1', 'rotor_4', 'rotor_2'], [3.0, 1.0, 4.0, 2.0],
                            ROTORS) == [1.0, 2.0, 3.0, 4.0]
    assert command_voltages([], [1.0, 2.0, 3.0, 4.0], ROTORS) == [1.0, 2.0, 3.0, 4.0]


# -- failsafe -----------------------------------------------------------------------------------
@pytest.mark.parametrize('failsafe', ['hover', 'off'])
def test_failsafe_and_recovery(failsafe: str) -> None:
    s = supervisor(now=100.0, failsafe=failsafe, command_timeout=0.05)
    assert command(s, 100.0, volts=7.0) == 'applied'
    assert s.realtime_voltages(100.04) == [7.0] * 4 and not s.failsafe_active
    s.take_events()
    expected = HOVER if failsafe == 'hover' else V_MIN
    assert s.realtime_voltages(100.06) == [expected] * 4
    assert s.failsafe_active and s.failsafe_entries == 1 and s.diagnostics_due
    assert 'failsafe ' + failsafe in s.take_events()[0].text
    status = s.status(100.06, 0.0)
    assert status.level == WARN and status.message == f'failsafe {failsafe}: motor commands stale'
    assert status.values['failsafe'] == 'true' and status.values['failsafe_entries'] == '1'
    assert s.realtime_voltages(101.0) == [expected] * 4 and s.failsafe_entries == 1
    assert command(s, 101.0, volts=6.5) == 'applied'  # commands are back
    assert not s.failsafe_active
    assert s.take_events()[-1].text == 'motor commands are back: failsafe released'
    assert s.realtime_voltages(101.01) == [6.5] * 4
    assert s.status(101.01, 0.0).level == OK


def test_failsafe_at_start_without_any_command() -> None:
    s = supervisor(now=100.0)
    assert s.realtime_voltages(100.05) == [HOVER] * 4 and not s.failsafe_active
    s.realtime_voltages(100.2)
    assert s.failsafe_active


# -- commands that answer no current state ------------------------------------------------------
def test_queued_commands_after_sigstop_do_not_release_the_failsafe() -> None:
    """The controller stopped 0.5 s, then sent answers to the states it had queued."""
    s = supervisor(now=100.0, command_timeout=0.1)
    assert command(s, 100.0, volts=7.0) == 'applied'
    s.realtime_voltages(100.5)
    assert s.failsafe_active
    for index in range(10):  # answers to states 0.49 .. 0.47 s old
        age = 0.49 - 0.002 * index
        assert command(s, 100.5 + 0.0001 * index, age=age, volts=9.0) == 'stale'
    assert command(s, 100.501, age=0.48, volts=1e9) == 'stale'
    assert s.failsafe_active, 'old commands released the failsafe'
    assert s.realtime_voltages(100.51) == [HOVER] * 4
    assert s.stale_commands == 11 and s.commands_received == 12
    assert s.clamped_commands == 0, 'an ignored command counted as clamped'
    assert 'older than the plant clock' in s.last_error
    assert command(s, 100.52, age=0.002, volts=6.5) == 'applied'  # a fresh answer
    assert not s.failsafe_active and s.realtime_voltages(100.53) == [6.5] * 4


def test_command_stamped_ahead_of_the_plant_clock_is_ignored() -> None:
    s = supervisor(command_timeout=0.1)
    assert command(s, 100.0, age=-5.0) == 'stale' and 'ahead' in s.last_error
    assert command(s, 100.0, age=-0.01) == 'applied'  # a clock a little ahead: within bound


def test_lockstep_steps_only_on_the_awaited_state() -> None:
    s = supervisor('lockstep', now=10.0, lockstep_timeout=0.5)
    s.start(10.0)
    s.state_published(10.0, 0)
    decision = s.on_command(10.001, 0, 0, ROTORS, [7.0] * 4)
    assert decision.step and decision.voltages == (7.0,) * 4
    s.state_published(10.001, 2_000_000)
    assert s.on_command(10.002, 2_000_000, 0, ROTORS, [7.0] * 4).outcome == 'stale'  # twice
    assert s.on_command(10.002, 2_000_000, 4_000_000, ROTORS, [7.0] * 4).outcome == 'stale'
    # The controller was stopped 30 s (SIGSTOP): its answer to the awaited state still steps,
    # since simulated time stood still (the run stays deterministic).
    assert s.on_command(40.0, 2_000_000, 2_000_000, ROTORS, [6.0] * 4).step
    s.state_published(40.0, 4_000_000)
    s.finish()
    assert s.on_command(40.001, 4_000_000, 4_000_000, ROTORS, [6.0] * 4).outcome == 'stale'
    assert s.stale_commands == 3 and s.status(40.001, 0.004).message.startswith('finished')


# -- a stalled lockstep -------------------------------------------------------------------------
def test_stalled_lockstep_warns_until_the_next_command() -> None:
    s = supervisor('lockstep', now=10.0, lockstep_timeout=0.5)
    assert not s.lockstep_watchdog(20.0, 0.0), 'watchdog active before the start'
    s.start(20.0)
    s.state_published(20.0, 0)
    assert s.on_command(20.001, 0, 0, ROTORS, [6.0] * 4).step
    s.state_published(20.001, 2_000_000)
    assert not s.lockstep_watchdog(20.3, 0.002) and s.status(20.3, 0.002).level == OK
    # The controller is killed: re-published every lockstep_timeout, and WARN throughout.
    republished = 0
    for tick in range(1, 600):  # 6 s of watchdog ticks at 100 Hz
        now = 20.001 + 0.01 * tick
        if s.lockstep_watchdog(now, 0.002):
            republished += 1
            s.state_published(now, 2_000_000)
        if now > 20.001 + 0.5 + 0.01:
            status = s.status(now, 0.002)
            assert status.level == WARN and s.stalled, (now, status)
    assert republished >= 10 and s.lockstep_timeouts == republished
    assert s.stall_entries == 1
    assert status.message == 'lockstep stalled at t=0.002 s: no command'
    assert status.values['lockstep_stalled'] == 'true'
    assert float(status.values['command_age_s']) > 5.0
    assert s.on_command(26.1, 2_000_000, 2_000_000, ROTORS, [6.0] * 4).step
    assert not s.stalled and s.diagnostics_due and s.status(26.1, 0.004).level == OK


def test_waiting_for_subscribers_is_no_stall() -> None:
    s = supervisor('lockstep', now=10.0, lockstep_timeout=0.5)
    assert not s.lockstep_watchdog(100.0, 0.0)
    assert s.status(100.0, 0.0).level == OK


# -- command sources ----------------------------------------------------------------------------
def interleave(s: PlantSupervisor, *starts: int, count: int = 3) -> None:
    """Commands from writers whose sequence numbers start at ``starts``, interleaved."""
    for index in range(count):
        for start in starts:
            s.note_publication(start + index)


def test_second_source_is_an_error_and_warn_applies_both() -> None:
    s = supervisor(multiple_command_sources='warn')
    s.observe_sources(['/controller'])
    interleave(s, 1000)
    assert s.status(100.0, 0.0).level == OK and not s.take_events()
    s.observe_sources(['/controller', '/uav2/controller'])
    assert s.status(100.0, 0.0).level == OK, 'a second publisher that has not sent yet'
    interleave(s, 1003, 1)  # both send
    event = [e for e in s.take_events() if e.level == 'error'][0]
    assert '2 motor command sources' in event.text and "'/uav2/controller'" in event.text
    assert s.diagnostics_due and s.conflict
    status = s.status(100.0, 0.0)
    assert status.level == ERROR and status.values['command_sources'] == '2'
    assert status.values['command_sources_conflict'] == 'true'
    assert command(s, 100.0, volts=7.0) == 'applied'
    s.observe_sources(['/controller'])
    assert s.status(100.0, 0.0).level == OK and s.take_events()[-1].level == 'info'


def test_refuse_policy_refuses_every_command_until_one_source_is_left() -> None:
    s = supervisor(multiple_command_sources='refuse', command_timeout=0.1)
    assert command(s, 100.0, volts=7.0) == 'applied'
    s.observe_sources(['/a', '/b', '/c'])
    interleave(s, 50, 1, 700)
    for index in range(5):
        assert command(s, 100.01 * index, volts=9.0) == 'refused'
    assert s.refused_commands == 5 and s.voltages == [7.0] * 4
    assert s.realtime_voltages(100.2) == [HOVER] * 4, 'no failsafe while refusing'
    status = s.status(100.2, 0.0)
    assert status.level == ERROR and 'refusing' in status.message
    s.observe_sources(['/a'])
    assert command(s, 100.3, volts=6.5) == 'applied' and not s.failsafe_active


def test_a_crashed_controller_still_in_the_graph_is_no_conflict() -> None:
    """SIGKILL leaves the dead writer in the DDS graph for its lease; the new one sends."""
    s = supervisor(multiple_command_sources='refuse')
    s.observe_sources(['/controller'])
    interleave(s, 4000)  # the first controller, then SIGKILL
    s.observe_sources(['/controller', '/controller'])  # its replacement, the dead one listed
    interleave(s, 1, count=50)  # one jump back (4002 -> 1), then increasing
    assert not s.conflict and s.status(100.0, 0.0).level == OK
    assert command(s, 100.0, volts=6.5) == 'applied', 'the replacement was refused'
    assert 'one sending so far' in s.take_events()[0].text


def test_without_sequence_numbers_the_graph_count_decides() -> None:
    s = supervisor()
    s.observe_sources(['/a', '/b'])
    s.note_publication(None)
    assert s.conflict and s.status(100.0, 0.0).level == ERROR


def test_one_slow_controller_answering_twice_is_one_source() -> None:
    s = supervisor('lockstep', now=10.0, lockstep_timeout=0.5)
    s.observe_sources(['/controller'])
    s.start(10.0)
    s.state_published(10.0, 0)
    assert s.lockstep_watchdog(10.6, 0.0)  # re-published: the slow controller answers twice
    s.state_published(10.6, 0)
    s.note_publication(1)
    assert s.on_command(10.7, 0, 0, ROTORS, [6.0] * 4).step
    s.state_published(10.7, 2_000_000)
    s.note_publication(2)
    assert s.on_command(10.7, 2_000_000, 0, ROTORS, [6.0] * 4).outcome == 'stale'
    assert s.status(10.7, 0.002).level == OK


# -- capped strings -----------------------------------------------------------------------------
def test_huge_strings_are_capped_in_status_and_log() -> None:
    s = supervisor()
    huge = 'x' * 1_000_000
    command(s, 100.0, names=[huge, 'rotor_2', 'rotor_3', 'rotor_4'])
    assert s.rejected['unknown_name'] == 1 and len(s.last_error) <= CAPPED, len(s.last_error)
    command(s, 100.0, names=['rotor_1'] * 100_000)
    assert s.rejected['names'] == 1 and len(s.last_error) <= CAPPED
    s.reject_malformed(huge)
    s.observe_sources([huge, huge])
    s.note_publication(None)
    events = s.take_events()
    assert len(events) == 5 and all(len(e.text) <= CAPPED for e in events)
    status = s.status(100.0, 0.0)
    assert len(status.message) <= CAPPED
    assert all(len(v) <= CAPPED for v in status.values.values())
    assert cap_text('abc', 2) == 'ab... (1 more characters)'


# -- parameters ---------------------------------------------------------------------------------
def test_parameter_checks() -> None:
    for spec in PLANT_PARAMETERS:
        assert check_value(spec, spec.default) is None, spec.name
    reasons = [
        ('failsafe', 'parachute', "parameter failsafe = 'parachute': must be one of hover, off"),
        ('publish_rate', 500, 'parameter publish_rate = 500: is INTEGER, must be DOUBLE (write '
                              '500.0)'),
        ('command_timeout', 0.0, 'parameter command_timeout = 0.0: out of range [0.001, 60.0]'),
        ('command_timeout', math.nan, 'parameter command_timeout = nan: must be a finite '
                                      'number'),
        ('min_subscribers', 1.0, 'parameter min_subscribers = 1.0: is DOUBLE, must be INTEGER'),
        ('mode', 'flying', "parameter mode = 'flying': must be one of attitude, free_flight"),
        ('initial_attitude', [0.0, 1.0], 'parameter initial_attitude = [0.0, 1.0]: must be 3 '
                                         'finite numbers'),
        ('multiple_command_sources', 'ignore', "parameter multiple_command_sources = 'ignore': "
                                               'must be one of warn, refuse'),
        ('exit_when_done', 'yes', "parameter exit_when_done = 'yes': is STRING, must be BOOL"),
    ]
    for name, value, reason in reasons:
        assert check_value(SPECS[name], value) == reason
    long = check_value(SPECS['vehicle_file'], ['a' * 10_000])
    assert long is not None and len(long) < 200
