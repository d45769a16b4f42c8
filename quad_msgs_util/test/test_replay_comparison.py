"""The replay comparison core: alignment by stamp, bit-for-bit identity, the difference report."""

from __future__ import annotations

import json
import math

import pytest
from quad_msgs_util.analysis.replay_comparison import (Command, compare_commands,
                                                       compare_references,
                                                       write_difference_figure)

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
PERIOD_NS = 2_000_000


def commands(n: int = 6) -> list[Command]:
    """Return ``n`` distinct commands at 500 Hz."""
    return [Command(k * PERIOD_NS, (400.0 + k, 401.0, 402.0, 403.0 - k),
                    (5.0 + 0.1 * k, 5.1, 5.2, 5.3)) for k in range(n)]


def changed(command: Command, rotor: int, velocity: float = 0.0,
            effort: float = 0.0) -> Command:
    """Return ``command`` with ``velocity``/``effort`` added to one rotor."""
    v, e = list(command.velocity), list(command.effort)
    v[rotor] += velocity
    e[rotor] += effort
    return Command(command.stamp_ns, tuple(v), tuple(e))


def test_the_same_commands_are_identical_in_any_arrival_order() -> None:
    recorded = commands()
    report = compare_commands(recorded, list(reversed(recorded)), ROTORS)
    assert report.identical and not report.exceeded
    assert report.identical_steps == report.recorded_steps == report.compared_steps == 6
    assert report.first_divergence is None
    assert report.summary() == 'identical: 6 steps, every velocity and effort bit for bit'
    assert report.differences['velocity'].max_abs == [0.0] * 4


def test_a_difference_gives_its_first_step_and_per_rotor_max_and_rms() -> None:
    recorded = commands()
    replayed = list(recorded)
    replayed[3] = changed(recorded[3], 1, velocity=0.5)
    replayed[4] = changed(recorded[4], 1, velocity=-1.5, effort=0.25)
    report = compare_commands(recorded, replayed, ROTORS)
    assert not report.identical and report.exceeded
    first = report.first_divergence
    where = (first.step, first.stamp_ns, first.field, first.rotor)
    assert where == (3, 3 * PERIOD_NS, 'velocity', 'rotor_2')
    assert first.replayed - first.recorded == pytest.approx(0.5)
    assert report.differences['velocity'].max_abs == [0.0, 1.5, 0.0, 0.0]
    assert report.differences['velocity'].rms[1] == pytest.approx(
        math.sqrt((0.5 ** 2 + 1.5 ** 2) / 6))
    assert report.differences['effort'].max_abs[1] == pytest.approx(0.25)
    assert report.identical_steps == 4
    summary = report.summary()
    assert summary.startswith('6 of 6 steps compared, 2 differ; first at step 3 (t=0.006 s, '
                              'velocity rotor_2); max |d velocity| 1.5 rad/s (rotor_2)')
    assert summary.endswith('exceeded tolerance 0')


def test_the_tolerance_decides_the_verdict() -> None:
    recorded = commands()
    replayed = [changed(c, 0, velocity=1e-7) if k >= 2 else c for k, c in enumerate(recorded)]
    within = compare_commands(recorded, replayed, ROTORS, tolerance=1e-6)
    assert not within.identical and not within.exceeded
    assert within.first_divergence.step == 2 and within.first_exceeding is None
    assert within.summary().endswith('within tolerance 1e-06')
    above = compare_commands(recorded, replayed, ROTORS, tolerance=1e-8)
    assert above.exceeded and above.first_exceeding.step == 2
    with pytest.raises(ValueError, match='tolerance'):
        compare_commands(recorded, replayed, ROTORS, tolerance=-1.0)


def test_the_first_exceeding_step_can_come_after_the_first_divergent_one() -> None:
    recorded = commands()
    replayed = list(recorded)
    replayed[1] = changed(recorded[1], 2, effort=1e-9)
    replayed[4] = changed(recorded[4], 3, effort=0.1)
    report = compare_commands(recorded, replayed, ROTORS, tolerance=1e-6)
    assert report.first_divergence.step == 1 and report.first_exceeding.step == 4
    assert report.first_exceeding.rotor == 'rotor_4'


def test_an_unanswered_step_is_missing_and_exceeds_any_tolerance() -> None:
    recorded = commands()
    replayed = [c for k, c in enumerate(recorded) if k != 2]
    report = compare_commands(recorded, replayed, ROTORS, tolerance=1e3)
    assert report.missing == [2 * PERIOD_NS] and report.compared_steps == 5
    assert report.exceeded and not report.identical
    assert report.first_exceeding.field == 'missing' and report.first_exceeding.step == 2
    assert '1 recorded steps not answered' in report.summary()


def test_answers_the_recording_lacks_are_extra_and_repeated_stamps_counted() -> None:
    recorded = commands(4)
    later = Command(99 * PERIOD_NS, (1.0,) * 4, (1.0,) * 4)
    repeat = changed(recorded[1], 0, velocity=7.0)  # a second answer to step 1: not used
    report = compare_commands(recorded, recorded + [repeat, later], ROTORS)
    assert report.extra == [99 * PERIOD_NS] and report.duplicates == 1
    assert report.identical_steps == 4 and not report.exceeded
    assert not report.identical  # an answer too many is not the recording


def test_bits_decide_identity_values_decide_the_tolerance() -> None:
    zero = Command(0, (0.0, 1.0, math.nan, 1.0), (1.0,) * 4)
    negative_zero = Command(0, (-0.0, 1.0, math.nan, 1.0), (1.0,) * 4)
    report = compare_commands([zero], [negative_zero], ROTORS)
    assert not report.identical and not report.exceeded  # 0.0 vs -0.0: equal values
    assert compare_commands([zero], [zero], ROTORS).identical  # NaN of the same bits
    number = Command(0, (0.0, 1.0, 2.0, 1.0), (1.0,) * 4)
    nan_report = compare_commands([zero], [number], ROTORS, tolerance=1e9)
    assert nan_report.exceeded and nan_report.differences['velocity'].max_abs[2] == math.inf


def test_the_json_report_is_strict_json_with_every_figure() -> None:
    recorded = commands()
    replayed = [changed(c, 3, effort=0.01) for c in recorded[:-1]]
    data = compare_commands(recorded, replayed, ROTORS).as_dict()
    text = json.dumps(data, allow_nan=False)
    again = json.loads(text)
    assert again['identical'] is False and again['tolerance_exceeded'] is True
    assert again['missing_steps'] == 1 and again['first_missing_stamps_s'] == [0.01]
    assert again['difference']['effort']['rotor_4']['max_abs'] == pytest.approx(0.01)
    assert again['first_divergence']['step'] == 0
    assert again['units'] == {'velocity': 'rad/s', 'effort': 'V'}
    empty = compare_commands(recorded, [], ROTORS).as_dict()
    json.dumps(empty, allow_nan=False)  # no step compared: null, not NaN
    assert empty['difference']['velocity']['rotor_1']['max_abs'] is None


def test_the_figure_is_written(tmp_path) -> None:
    recorded = commands()
    report = compare_commands(recorded, [changed(c, 0, velocity=0.1) for c in recorded],
                              ROTORS, tolerance=0.05)
    path = tmp_path / 'difference.png'
    write_difference_figure(report, str(path))
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_the_reference_check_tells_an_input_problem_from_a_law_change() -> None:
    recorded = {k * PERIOD_NS: (0.2 if k else 0.0, 0.0, 0.0) for k in range(5)}
    same = compare_references(recorded, dict(recorded))
    assert (same.compared, same.differing, same.first_step, same.summary()) == (5, 0, None, '')
    late = dict(recorded)
    late[PERIOD_NS] = (0.0, 0.0, 0.0)  # the setpoint taken one step late
    del late[4 * PERIOD_NS]  # not received: not compared
    check = compare_references(recorded, late)
    assert (check.compared, check.differing, check.first_step) == (4, 1, 1)
    assert check.as_dict()['first_differing_stamp_s'] == 0.002
    assert check.summary() == ('the reference differs from the recorded one at 1 steps from '
                               'step 1: the inputs were not replayed as recorded')
