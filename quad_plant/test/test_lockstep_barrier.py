"""
The many-vehicle lockstep barrier as a pure module (quad_plant.lockstep_barrier), without rclpy.

Times are given explicitly, so nothing sleeps:

- ordering: no command goes on before every vehicle has answered the step; then all of them
  go at once, after the common time (/clock), which only moves forward and is rate-limited;
  vehicles with different control periods go on smallest stamp first;
- a vehicle that never answers: the lockstep is stalled (WARN naming it) after stall_timeout,
  once, and clear again at the next step;
- duplicates: a second answer to a held stamp is dropped (the first kept); an answer to the
  stamp last sent on is sent again (its first payload); older answers are stale; a newer one
  supersedes the held one;
- a vehicle leaving lets the others go on; it can join again, afresh, without the clock going
  back;
- the vehicles parameter is checked (one line naming the entry).
"""

from __future__ import annotations

import random

import pytest
from quad_plant.lockstep_barrier import LockstepBarrier, MAX_NAMED, named, OUTCOMES, \
    vehicle_names
from quad_plant.lockstep_parameters import check_value, COORDINATOR_PARAMETERS, SPECS

MS = 1_000_000
PERIOD = 2 * MS
VEHICLES = ('v0', 'v1', 'v2', 'v3')


def barrier(vehicles=VEHICLES, timeout: float = 0.5, clock_period_ns: int = 0
            ) -> LockstepBarrier:
    return LockstepBarrier(vehicles, timeout, 100.0, clock_period_ns)


def answer_all(b: LockstepBarrier, stamp: int, now: float = 100.0,
               order=VEHICLES) -> list:
    return [b.answer(v, stamp, f'{v}@{stamp}', now) for v in order]


# -- ordering -----------------------------------------------------------------------------------
def test_nothing_goes_on_before_every_vehicle_has_answered() -> None:
    b = barrier()
    releases = answer_all(b, 0)
    assert [r.outcome for r in releases] == ['held', 'held', 'held', 'released']
    assert all(not r.forwards and r.clock_ns is None for r in releases[:3])
    last = releases[-1]
    assert last.clock_ns == 0
    assert [(f.vehicle, f.stamp_ns, f.payload) for f in last.forwards] == [
        (v, 0, f'{v}@0') for v in VEHICLES]
    assert b.clock_ns == 0 and b.counters.releases == 1


@pytest.mark.parametrize('seed', range(5))
def test_any_arrival_order_releases_each_step_once_in_step_order(seed: int) -> None:
    shuffle = random.Random(seed).shuffle
    b = barrier()
    clocks, sent = [], []
    for step in range(50):
        order = list(VEHICLES)
        shuffle(order)
        for release in answer_all(b, step * PERIOD, order=order):
            sent.extend((f.vehicle, f.stamp_ns) for f in release.forwards)
            if release.clock_ns is not None:
                clocks.append(release.clock_ns)
    assert clocks == [step * PERIOD for step in range(50)]
    assert sorted(sent) == sorted((v, s * PERIOD) for v in VEHICLES for s in range(50))
    assert b.counters.commands_forwarded == 200 and b.counters.outcomes['released'] == 50


def test_clock_is_rate_limited_in_simulated_time() -> None:
    b = barrier(clock_period_ns=10 * MS)  # /clock at 100 Hz, steps at 500 Hz
    clocks = [r.clock_ns for step in range(12) for r in answer_all(b, step * PERIOD)
              if r.clock_ns is not None]
    assert clocks == [0, 10 * MS, 20 * MS]
    assert b.clock_ns == 11 * PERIOD  # the common time is known even when not published


def test_different_periods_go_on_smallest_stamp_first_and_the_clock_never_goes_back() -> None:
    # v0 steps every 2 ms, v1 every 5 ms: v0 goes on alone until it is no longer behind.
    b = barrier(('v0', 'v1'))
    next_stamp = {'v0': 0, 'v1': 0}
    periods = {'v0': 2 * MS, 'v1': 5 * MS}
    clocks, order = [], []
    waiting = ['v0', 'v1']
    for _ in range(40):
        vehicle = waiting.pop(0)
        release = b.answer(vehicle, next_stamp[vehicle], None, 100.0)
        for forward in release.forwards:
            order.append((forward.stamp_ns, forward.vehicle))
            next_stamp[forward.vehicle] += periods[forward.vehicle]
            waiting.append(forward.vehicle)
        if release.clock_ns is not None:
            clocks.append(release.clock_ns)
    assert clocks == sorted(set(clocks)), 'the clock went back or repeated'
    assert [s for s, _ in order] == sorted(s for s, _ in order), 'released out of time order'
    # Never more than one of its own periods ahead of the common time.
    for stamp, vehicle in order:
        assert stamp - max(c for c in clocks if c <= stamp) < periods[vehicle]


# -- a vehicle that never answers: stall ----------------------------------------------------------
def test_a_vehicle_that_never_answers_stalls_the_lockstep_with_a_warning_naming_it() -> None:
    b = barrier()
    answer_all(b, 0)
    answer_all(b, PERIOD, order=VEHICLES[:3], now=100.1)  # v3 never answers its second state
    b.watchdog(100.5)
    assert not b.stalled and not b.take_events()  # within stall_timeout of the last step
    b.watchdog(100.7)
    assert b.stalled and b.counters.stall_entries == 1
    (event,) = b.take_events()
    assert event.level == 'warning'
    assert event.text.startswith('lockstep stalled at t=0.000 s: no answer from v3 for 0.700 s')
    assert 'v0, v1, v2 wait' in event.text
    level, message, values = b.status()
    assert (level, values['lockstep_stalled'], values['awaited']) == (1, 'true', 'v3')
    assert 'v3' in message
    b.watchdog(105.0)
    assert not b.take_events() and b.counters.stall_entries == 1  # once per stall
    release = b.answer('v3', PERIOD, 'late', 105.1)
    assert release.outcome == 'released' and release.clock_ns == PERIOD
    assert not b.stalled
    (event,) = b.take_events()
    assert event.level == 'info' and 'answered again at t=0.002 s' in event.text
    assert b.status()[0] == 0


def test_no_stall_before_the_first_answer() -> None:
    b = barrier()
    b.watchdog(1000.0)
    assert not b.stalled and b.status()[1] == 'waiting for the first answers'


def test_a_vehicle_that_never_answered_at_all_is_named() -> None:
    b = barrier()
    answer_all(b, 0, order=VEHICLES[:3])
    b.watchdog(101.0)
    assert 'no answer from v3 for 1.000 s' in b.take_events()[0].text
    assert 'at the start' in b.status()[1] or 'v3' in b.status()[1]


# -- duplicates ---------------------------------------------------------------------------------
def test_a_second_answer_to_a_held_stamp_is_dropped_and_the_first_kept() -> None:
    b = barrier(('v0', 'v1'))
    assert b.answer('v0', 0, 'first', 100.0).outcome == 'held'
    assert b.answer('v0', 0, 'second', 100.6).outcome == 'duplicate'  # the plant re-published
    release = b.answer('v1', 0, 'v1', 100.7)
    assert [f.payload for f in release.forwards] == ['first', 'v1']
    assert b.counters.outcomes['duplicate'] == 1


def test_an_answer_to_the_stamp_sent_on_is_sent_again_with_its_first_payload() -> None:
    b = barrier(('v0', 'v1'))
    answer_all(b, 0, order=('v0', 'v1'))
    # v0's command was lost or is slow: its plant re-published state 0 and got a new answer.
    release = b.answer('v0', 0, 'recomputed', 101.0)
    assert release.outcome == 'resent' and release.clock_ns is None
    assert [(f.vehicle, f.payload) for f in release.forwards] == [('v0', 'v0@0')]
    assert b.counters.commands_forwarded == 3


def test_older_answers_are_stale_and_newer_ones_supersede() -> None:
    b = barrier(('v0', 'v1'))
    answer_all(b, 0, order=('v0', 'v1'))
    answer_all(b, PERIOD, order=('v0', 'v1'))
    assert b.answer('v0', 0, 'old', 100.0).outcome == 'stale'
    assert b.answer('v0', 2 * PERIOD, 'held', 100.0).outcome == 'held'
    assert b.answer('v0', PERIOD, 'old', 100.0).outcome == 'stale'
    # Another node stepped v0's plant: its newer state replaces the held answer.
    assert b.answer('v0', 3 * PERIOD, 'newer', 100.0).outcome == 'held'
    assert b.counters.outcomes['superseded'] == 1
    release = b.answer('v1', 2 * PERIOD, 'v1', 100.0)
    assert [(f.vehicle, f.payload) for f in release.forwards] == [('v1', 'v1')]
    assert b.answer('v1', 3 * PERIOD, 'v1b', 100.0).forwards[0].payload == 'newer'


def test_unknown_vehicle_is_counted_not_taken() -> None:
    b = barrier(('v0',))
    assert b.answer('v9', 0, None, 100.0).outcome == 'unknown'
    assert b.counters.outcomes['unknown'] == 1 and not b.started
    assert set(b.counters.outcomes) == set(OUTCOMES)


# -- a vehicle leaving ---------------------------------------------------------------------------
def test_a_vehicle_leaving_lets_the_others_go_on() -> None:
    b = barrier()
    answer_all(b, 0)
    answer_all(b, PERIOD, order=VEHICLES[:3])
    release = b.leave('v3', 'its plant gone', 101.0)
    assert release.outcome == 'released' and release.clock_ns == PERIOD
    assert [f.vehicle for f in release.forwards] == ['v0', 'v1', 'v2']
    (event,) = b.take_events()
    assert event.level == 'warning'
    assert event.text == 'lockstep: vehicle v3 left (its plant gone); 3 go on: v0, v1, v2'
    assert b.answer('v3', PERIOD, None, 101.0).outcome == 'absent'
    assert answer_all(b, 2 * PERIOD, order=VEHICLES[:3])[-1].clock_ns == 2 * PERIOD
    assert b.status()[2]['left_vehicles'] == 'v3'
    assert b.leave('v3', 'again', 101.0).outcome == 'held' and not b.take_events()


def test_a_vehicle_that_joins_again_starts_afresh_and_the_clock_holds() -> None:
    b = barrier(('v0', 'v1'))
    for step in range(3):
        answer_all(b, step * PERIOD, order=('v0', 'v1'))
    b.leave('v1', 'its plant gone', 100.0)
    b.join('v1', 100.0)
    assert 'joined again' in b.take_events()[-1].text
    assert b.answer('v0', 3 * PERIOD, 'v0', 100.0).outcome == 'held'
    # The restarted plant starts at 0: it goes on alone, behind the clock, which does not move.
    for step in range(3):
        release = b.answer('v1', step * PERIOD, 'v1', 100.0)
        assert [f.vehicle for f in release.forwards] == ['v1'] and release.clock_ns is None
    release = b.answer('v1', 3 * PERIOD, 'v1', 100.0)
    assert [f.vehicle for f in release.forwards] == ['v0', 'v1']
    assert release.clock_ns == 3 * PERIOD


def test_no_stall_once_the_plants_have_stopped_at_max_sim_time() -> None:
    b = LockstepBarrier(('v0', 'v1'), 0.5, 100.0, end_ns=2 * PERIOD)
    answer_all(b, PERIOD, order=('v0', 'v1'))
    b.watchdog(101.0)
    assert b.stalled  # before the end: a stall
    b.take_events()
    answer_all(b, 2 * PERIOD, 102.0, order=('v0', 'v1'))  # the final states, answered
    assert 'answered again' in b.take_events()[0].text
    b.watchdog(200.0)
    assert not b.stalled and not b.take_events()
    assert b.status()[:2] == (0, 'finished (max_sim_time reached)')


def test_every_vehicle_gone() -> None:
    b = barrier(('v0', 'v1'))
    answer_all(b, 0, order=('v0', 'v1'))
    b.leave('v0', 'done', 100.0)
    b.leave('v1', 'done', 100.0)
    b.watchdog(200.0)
    assert not b.stalled
    assert b.status()[:2] == (0, 'every vehicle has left')


# -- parameters ---------------------------------------------------------------------------------
def test_vehicle_names_are_checked() -> None:
    assert vehicle_names(['v0', '/fleet/uav_1']) == ('v0', '/fleet/uav_1')
    for bad, reason in (([], 'give at least one'), (['v0', 'v1', 'v0'], 'vehicles[2]'),
                        (['v0', '/v0'], 'given twice'), (['0v'], 'must be a ROS namespace'),
                        (['a b'], 'vehicles[0]'), (['v0/'], 'must be'), (['-' * 500], "'-----"),
                        (['x' * 201], 'at most 200')):
        with pytest.raises(ValueError, match='^parameter vehicles') as error:
            vehicle_names(bad)
        assert reason in str(error.value) and len(str(error.value)) < 200


def test_long_lists_of_names_are_cut() -> None:
    names = [f'v{i}' for i in range(20)]
    assert named(names).endswith(f'and {20 - MAX_NAMED} more')
    assert len(named(names).split(', ')) == MAX_NAMED


def test_parameter_table() -> None:
    assert [s.name for s in COORDINATOR_PARAMETERS] == list(SPECS)
    assert check_value(SPECS['clock_rate'], 0.0).endswith('out of range [1.0, 10000.0]')
    assert 'must be STRING_ARRAY' in check_value(SPECS['vehicles'], 'v0')
    assert check_value(SPECS['stall_timeout'], 2.0) is None
