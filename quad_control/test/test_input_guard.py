"""
The controller's input supervision (quad_control.input_guard), unit-tested without ROS.

What used to be tested only through ControllerNode (tests/reliability/test_reliability_inputs.py)
is
tested here on the pure guard, fast: property-based (hypothesis) imu, setpoint and
trajectory inputs (nothing raises, a rejection is counted under its kind, an accepted input
is finite and within its limits), each kind of rejection once, the stale state, and the
faults of issue #12 injected one by one:

- #12.1 an IMU stamped far ahead of the controller clock is rejected as ``stamp`` (a stamp
  behind it, from a restarted plant, is still accepted; no clock yet: no bound);
- #12.2 a trajectory longer than ``max_trajectory_points`` is rejected as ``size`` from its
  point count alone (bytes that claim a million points and hold none), while the largest
  allowed one is read and checked vectorised;
- #12.9 echoed strings are capped: a 1 MB joint name gives a short ``last_error``.

Trajectory bytes are built by a small CDR writer here (no rclpy);
tests/integration/test_controller_node.py
checks the reader against rclpy's serializer. About 2 s.
"""

from __future__ import annotations

import math
import struct
from typing import Any, Optional, Sequence

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from quad_control.controller_parameters import check_value, CONTROLLER_PARAMETERS, SPECS
from quad_control.input_guard import (cap, echo, GuardSettings, imu_state, INPUT_ERRORS,
                                      InputError, InputGuard, MAX_REASON)
from quad_control.reference import ReferenceGenerator
from quad_control.trajectory_cdr import read_trajectory, TrajectoryTooLarge

NS = 1_000_000_000
NOW_NS = 1_700_000_000 * NS  # a wall-clock ROS time
LEVEL = (0.0, 0.0, 0.0, 1.0)
STILL = (0.0, 0.0, 0.0)
PROPERTY = settings(max_examples=300, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
EXTREMES = [0.0, -0.0, 1.0, -1.0, math.pi, 1.3, 1.5, 2.0, 1e6, -1e300, 5e-324, math.nan,
            math.inf, -math.inf]
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(EXTREMES),
                    st.floats(-10.0, 10.0))


Point = tuple[Sequence[float], Sequence[float], Sequence[float], Sequence[float],
              tuple[int, int]]


def encode_trajectory(names: Sequence[str], points: Sequence[Point],
                      stamp: tuple[int, int] = (0, 0), frame_id: str = '',
                      points_count: Optional[int] = None) -> bytes:
    """Classic-CDR JointTrajectory (little endian), written field by field."""
    out = bytearray(b'\x00\x01\x00\x00')

    def align(size: int) -> None:
        while (len(out) - 4) % size:
            out.append(0)

    def u32(value: int) -> None:
        align(4)
        out.extend(struct.pack('<I', value))

    def string(text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        u32(len(data))
        out.extend(data)

    out.extend(struct.pack('<iI', *stamp))
    string(frame_id)
    u32(len(names))
    for name in names:
        string(name)
    u32(len(points) if points_count is None else points_count)
    for *sequences, (sec, nanosec) in points:
        for values in sequences:
            u32(len(values))
            if values:
                align(8)
                out.extend(struct.pack(f'<{len(values)}d', *values))
        align(4)
        out.extend(struct.pack('<iI', sec, nanosec))
    return bytes(out)


def ramp(count: int, axes: Sequence[str] = ('roll', 'pitch', 'yaw'), step_ns: int = 10**7,
         rates: bool = True) -> list[Point]:
    """``count`` points 10 ms apart, small angles, with or without rates."""
    points = []
    for k in range(count):
        t = (k + 1) * step_ns
        row = [0.001 * k % 0.5] * len(axes)
        points.append((row, row if rates else [], [], [], (t // NS, t % NS)))
    return points


# -- imu -----------------------------------------------------------------------------------------
def test_future_stamp_is_rejected_and_a_past_one_accepted() -> None:
    """#12.1: now + 1000 s is refused (``stamp``); now - 1000 s (a restarted plant) is not."""
    guard = InputGuard(GuardSettings(max_stamp_jump=5.0))
    assert guard.imu(NOW_NS, LEVEL, STILL, NOW_NS, 0.0).accepted
    future = guard.imu(NOW_NS + 1000 * NS, LEVEL, STILL, NOW_NS, 0.0)
    assert not future.accepted and future.key == 'imu_stamp'
    assert 'ahead of the controller clock' in future.rejection
    assert 'max_stamp_jump 5 s' in future.rejection
    assert guard.rejected_kinds['imu_stamp'] == 1 and guard.last_state_ns == NOW_NS
    assert guard.imu(NOW_NS + 4 * NS, LEVEL, STILL, NOW_NS, 0.0).accepted  # within the bound
    past = guard.imu(NOW_NS - 1000 * NS, LEVEL, STILL, NOW_NS, 0.0)
    assert past.accepted and past.value.time == pytest.approx((NOW_NS - 1000 * NS) * 1e-9)


def test_stamp_bound_follows_the_sim_clock_and_waits_for_it() -> None:
    """use_sim_time: the clock is /clock (reads 0 before the first): no bound until then."""
    guard = InputGuard(GuardSettings(max_stamp_jump=1.0))
    assert guard.imu(1000 * NS, LEVEL, STILL, 0, 0.0).accepted  # no /clock yet
    assert guard.imu(10 * NS + 5 * 10**6, LEVEL, STILL, 10 * NS, 0.0).accepted  # clock lags
    assert not guard.imu(12 * NS, LEVEL, STILL, 10 * NS, 0.0).accepted


def test_a_rejected_imu_cannot_move_the_reference() -> None:
    """The node samples the reference only for accepted states: the ramp is not ended."""
    from quad_control.reference import SampledTrajectory
    guard, references = InputGuard(), ReferenceGenerator()
    references.set_trajectory(SampledTrajectory([0.0, 60.0], [[0.0], [1.0]], axes=('roll',)),
                              NOW_NS * 1e-9)
    sampled = []
    for stamp in (NOW_NS + NS, NOW_NS + 1000 * NS, NOW_NS + 2 * NS):
        decision = guard.imu(stamp, LEVEL, STILL, stamp if stamp < NOW_NS + 100 * NS
                             else NOW_NS + NS, 0.0)
        if decision.accepted:
            sampled.append(references.sample(decision.value.time).roll)
    assert sampled == pytest.approx([1 / 60, 2 / 60])
    assert references.trajectory is not None


@pytest.mark.parametrize('quaternion, rates, stamp, kind', [
    ((math.nan, 0.0, 0.0, 1.0), STILL, NOW_NS, 'non_finite'),
    ((0.0, 0.0, 0.0, 0.0), STILL, NOW_NS, 'quaternion'),
    ((0.0, 0.0, 0.0, 0.5), STILL, NOW_NS, 'quaternion'),
    (LEVEL, (5e3, 0.0, 0.0), NOW_NS, 'rates'),
    (LEVEL, STILL, (2**31 - 1) * NS + 2 * NS, 'stamp'),
])
def test_each_bad_imu_kind(quaternion: tuple, rates: tuple, stamp: int, kind: str) -> None:
    with pytest.raises(InputError) as info:
        imu_state(stamp, quaternion, rates)
    assert info.value.kind == kind


imu_inputs = st.tuples(st.integers(-2**62, 2**62), st.tuples(numbers, numbers, numbers, numbers),
                       st.tuples(numbers, numbers, numbers), st.integers(0, 2**62))


@PROPERTY
@given(values=st.lists(imu_inputs, min_size=1, max_size=5))
def test_imu_property(values: list) -> None:
    """Random readings: nothing raises; accepted = within every bound; rejected = counted."""
    guard = InputGuard()
    for stamp, quaternion, rates, now in values:
        before = sum(guard.rejected_kinds.values())
        decision = guard.imu(stamp, quaternion, rates, now, 1.0)
        norm = math.sqrt(sum(v * v for v in quaternion)) if all(
            math.isfinite(v) for v in quaternion) else math.nan
        valid = (-2**31 * NS <= stamp <= (2**31 - 1) * NS + NS - 1
                 and (now == 0 or stamp - now <= 5.0 * 1e9)
                 and all(math.isfinite(v) for v in quaternion + rates)
                 and abs(norm - 1.0) <= 0.1 and all(abs(v) <= 1000.0 for v in rates))
        assert decision.accepted == valid, (stamp, quaternion, rates, now, decision)
        if valid:
            assert all(math.isfinite(v) for v in decision.value.angles + decision.value.rates)
        else:
            assert sum(guard.rejected_kinds.values()) == before + 1
            assert decision.key[len('imu_'):] in INPUT_ERRORS['imu']
            assert guard.last_error.startswith('rejected imu (')
    assert sum(guard.rejected_kinds.values()) == guard.rejected['imu']


# -- setpoints -----------------------------------------------------------------------------------
@PROPERTY
@given(values=st.tuples(numbers, numbers, numbers))
def test_setpoint_property(values: tuple) -> None:
    guard = InputGuard()
    decision = guard.setpoint(values)
    if all(math.isfinite(v) for v in values):
        roll, pitch, yaw = decision.value
        assert abs(roll) <= 1.3 and abs(pitch) <= 1.3 and -math.pi <= yaw <= math.pi
        assert guard.clamped_setpoints == int(max(abs(values[0]), abs(values[1])) > 1.3)
    else:
        assert decision.key == 'setpoint_non_finite' and guard.rejected['setpoint'] == 1


def test_setpoint_clamped_and_wrapped_are_noted() -> None:
    guard = InputGuard()
    decision = guard.setpoint((3.0, -2.0, 7.0))
    assert decision.value[:2] == [1.3, -1.3]
    assert decision.value[2] == pytest.approx(7.0 - 2 * math.pi)
    assert [key for key, _ in decision.notes] == ['setpoint_clamped', 'setpoint_wrapped']
    assert guard.clamped_setpoints == guard.wrapped_setpoints == 1


# -- trajectories --------------------------------------------------------------------------------
TRAJECTORY_CASES = {
    'empty': (['roll'], []),
    'joint_names': (['roll', 'elevator'], [([0.1, 0.1], [], [], [], (1, 0))]),
    'lengths': (['roll', 'yaw'], [([0.1], [], [], [], (1, 0))]),
    'times': (['roll'], [([0.1], [], [], [], (1, 0)), ([0.2], [], [], [], (1, 0))]),
    'non_finite': (['pitch'], [([math.inf], [], [], [], (1, 0))]),
    'tilt': (['roll'], [([1.4], [], [], [], (1, 0))]),
    'limits': (['yaw'], [([0.1], [1e6], [], [], (1, 0))]),
}


@pytest.mark.parametrize('kind', sorted(TRAJECTORY_CASES))
def test_each_bad_trajectory_kind(kind: str) -> None:
    guard = InputGuard()
    decision = guard.trajectory_bytes(encode_trajectory(*TRAJECTORY_CASES[kind]))
    assert decision.key == f'trajectory_{kind}', decision
    assert guard.last_error.startswith(f'rejected trajectory ({kind})')


def test_irregular_points_are_lengths_with_the_index() -> None:
    points = ramp(5)
    points[3] = (points[3][0], [], [], [], points[3][4])
    guard = InputGuard()
    assert 'velocities on some points only' in guard.trajectory_bytes(
        encode_trajectory(('roll', 'pitch', 'yaw'), points)).rejection
    points = ramp(5)
    points[4] = (points[4][0], points[4][1], [0.0, 0.0], [], points[4][4])
    decision = guard.trajectory_bytes(encode_trajectory(('roll', 'pitch', 'yaw'), points))
    assert decision.key == 'trajectory_lengths'
    assert 'trajectory point 4: 2 accelerations, point 0 has 0' in decision.rejection


def test_too_many_points_are_refused_from_the_count_alone() -> None:
    """#12.2: a message claiming 10**6 points (and holding none) is ``size``, not malformed."""
    data = encode_trajectory(['roll'], [], points_count=10**6)
    with pytest.raises(TrajectoryTooLarge):
        read_trajectory(data, 5000)
    guard = InputGuard(GuardSettings(max_trajectory_points=5000))
    decision = guard.trajectory_bytes(data)
    assert decision.key == 'trajectory_size'
    assert 'trajectory of 1000000 points: more than max_trajectory_points 5000' in \
        decision.rejection
    exactly = encode_trajectory(['roll', 'pitch', 'yaw'], ramp(5001))
    assert guard.trajectory_bytes(exactly).key == 'trajectory_size'
    assert guard.rejected_kinds['trajectory_size'] == 2
    # Not classic CDR (left to rclpy's reader) is held to a byte budget instead.
    xcdr2 = b'\x00\x07\x00\x00' + exactly[4:]
    assert guard.trajectory_bytes(xcdr2, deserialize=lambda raw: 1 / 0).key == \
        'trajectory_malformed'
    assert guard.trajectory_bytes(xcdr2 + bytes(10**6),
                                  deserialize=lambda raw: 1 / 0).key == 'trajectory_size'


@pytest.mark.parametrize('rates', [True, False])
@pytest.mark.parametrize('axes', [('roll', 'pitch', 'yaw'), ('yaw',), ('pitch', 'roll')])
def test_largest_allowed_trajectory_is_read_exactly(axes: tuple, rates: bool) -> None:
    """Every value read vectorised equals the one written (both alignment phases of a point)."""
    limit = GuardSettings().max_trajectory_points
    points = ramp(limit, axes, rates=rates)
    for frame_id in ('', 'x', 'base_link'):  # shifts the points by 4 bytes modulo 8
        decision = InputGuard().trajectory_bytes(
            encode_trajectory(axes, points, (3, 5), frame_id))
        assert decision.accepted, decision.rejection
        trajectory, start_ns = decision.value
        assert start_ns == 3 * NS + 5 and trajectory.axes == axes
        assert trajectory.times == [sec + nanosec * 1e-9 for *_, (sec, nanosec) in points]
        assert trajectory.positions == [list(p[0]) for p in points]
        assert trajectory.velocities == ([list(p[1]) for p in points] if rates else None)


def test_echoed_strings_are_capped() -> None:
    """#12.9: a 1 MB joint name (and a 1 MB frame_id) make a short last_error."""
    huge = 'r' * 1_000_000
    guard = InputGuard()
    decision = guard.trajectory_bytes(encode_trajectory([huge], ramp(2, ('roll',)),
                                                        frame_id=huge))
    assert decision.key == 'trajectory_joint_names'
    assert len(guard.last_error) <= MAX_REASON and 'rrrr...' in guard.last_error
    assert len(cap('x' * 10**6)) == MAX_REASON and len(echo('x' * 10**6)) == 40


@st.composite
def trajectory_bytes(draw: Any) -> bytes:
    """Random JointTrajectory bytes: well-formed ones and random ones."""
    names = draw(st.one_of(st.lists(st.sampled_from(['roll', 'pitch', 'yaw']), min_size=1,
                                    max_size=3, unique=True),
                           st.lists(st.text(max_size=8), max_size=4)))
    width = draw(st.sampled_from([len(names), len(names), 0, 1, 4]))
    rates = draw(st.booleans())
    values = st.one_of(st.floats(-1.0, 1.0), numbers) if draw(st.booleans()) else \
        st.floats(-1.0, 1.0)
    points = []
    total = 0
    for _ in range(draw(st.integers(0, 6))):
        total += draw(st.integers(-10**9, 2 * 10**9))
        sec, nanosec = total // NS, total % NS
        row = draw(st.lists(values, min_size=width, max_size=width))
        points.append((row, draw(st.lists(values, min_size=width, max_size=width))
                       if rates else [], [], [], (max(-2**31, min(2**31 - 1, sec)), nanosec)))
    data = encode_trajectory(names, points, (draw(st.integers(0, 2**31 - 1)), 0))
    if draw(st.integers(0, 9)) == 0:  # truncated or garbage
        data = data[:draw(st.integers(0, len(data)))]
    return data


@PROPERTY
@given(data=trajectory_bytes())
def test_trajectory_property(data: bytes) -> None:
    """Random bytes: nothing raises; accepted ones sample finitely within max_tilt."""
    guard = InputGuard()
    decision = guard.trajectory_bytes(data)
    if decision.accepted:
        trajectory, _ = decision.value
        for t in np.linspace(-1.0, trajectory.duration + 1.0, 7):
            positions, velocities = trajectory.sample(float(t))
            assert all(math.isfinite(v) for v in positions + velocities)
            for axis, value in zip(trajectory.axes, positions):
                assert axis == 'yaw' or abs(value) <= 1.3 + 1e-9
    else:
        assert decision.key[len('trajectory_'):] in INPUT_ERRORS['trajectory'], decision
        assert guard.rejected['trajectory'] == 1 and len(guard.last_error) <= MAX_REASON


# -- stale state ---------------------------------------------------------------------------------
def test_stale_state_and_recovery() -> None:
    guard = InputGuard(GuardSettings(state_timeout=0.05))
    assert guard.check_stale(10.0) is None and guard.status() == ('OK', 'waiting for imu')
    guard.imu(NOW_NS, LEVEL, STILL, 0, 10.0)
    assert guard.check_stale(10.04) is None and guard.status() is None
    warning = guard.check_stale(10.06)
    assert 'no IMU for more than state_timeout 0.05 s' in warning
    assert guard.status() == ('WARN', 'state stale: not commanding')
    assert guard.check_stale(11.0) is None and guard.stale_entries == 1  # once per entry
    values = guard.values(11.0)
    assert values['stale'] == 'true' and values['state_age_s'] == '1.000'
    assert guard.imu(NOW_NS + 2 * 10**6, LEVEL, STILL, 0, 11.0).recovered
    assert not guard.stale and guard.values(11.0)['stale'] == 'false'


# -- parameter table -----------------------------------------------------------------------------
@pytest.mark.parametrize('name, value, reason', [
    ('k1', -0.5, 'parameter k1 = -0.5: out of range [1e-06, 100.0]'),
    ('k2', 1, 'parameter k2 = 1: is INTEGER, must be DOUBLE (write 1.0)'),
    ('k3', math.nan, 'parameter k3 = nan: must be a finite number'),
    ('controller', 'bang_bang', "parameter controller = 'bang_bang': must be one of "),
    ('max_trajectory_points', 0, 'parameter max_trajectory_points = 0: out of range [1, '),
    ('max_stamp_jump', 'soon', "parameter max_stamp_jump = 'soon': is STRING, must be DOUBLE"),
    ('fuzzy_file', 'x' * 10**6, "parameter fuzzy_file = 'xxxxxxxxx"),
])
def test_parameter_checks(name: str, value: Any, reason: str) -> None:
    found = check_value(SPECS[name], value)
    if name == 'fuzzy_file':
        assert found is None  # any path; its content is checked by the loader
        assert len(f'parameter fuzzy_file = {echo(value)}') < 80
        return
    assert found is not None and found.startswith(reason) and len(found) < 200, found
    assert check_value(SPECS[name], SPECS[name].default) is None


def test_every_default_passes_its_own_check() -> None:
    assert all(check_value(spec, spec.default) is None for spec in CONTROLLER_PARAMETERS)
    assert SPECS['max_stamp_jump'].default == GuardSettings().max_stamp_jump == 5.0
    assert SPECS['max_trajectory_points'].default == 5000
