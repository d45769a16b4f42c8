"""Setpoints, sampled trajectories and the reference generator (quad_control.reference)."""

import math

import numpy as np
import pytest
from quad_control.reference import (AttitudeReference, PAPER_TRACKING, ReferenceGenerator,
                                    SampledTrajectory, sinusoid_trajectory)


@pytest.mark.parametrize('amplitude, frequency', [(math.radians(20.0), 0.5),
                                                  (math.radians(10.0), 0.1),
                                                  (math.radians(30.0), 2.0)])
def test_hermite_reproduces_sinusoid(amplitude, frequency):
    """Sampled at 0.05 s with exact rates, Hermite interpolation gives A sin(wt) within 1e-6."""
    trajectory = sinusoid_trajectory((amplitude,), (frequency,), 20.0, 0.05, axes=('roll',))
    assert trajectory.times[1] == pytest.approx(0.05)
    assert trajectory.duration == pytest.approx(20.0)
    worst_position = worst_rate = 0.0
    for t in np.linspace(0.0, 20.0, 4001)[1:-1] + 0.0123:
        if t >= 20.0:
            continue
        (position,), (rate,) = trajectory.sample(t)
        worst_position = max(worst_position, abs(position - amplitude * math.sin(frequency * t)))
        worst_rate = max(worst_rate, abs(rate - amplitude * frequency
                                         * math.cos(frequency * t)))
    # Cubic Hermite error bound h^4 / 384 max|f''''| = 9e-8 rad at the fastest case.
    assert worst_position < 1e-6
    assert worst_position <= 0.05 ** 4 / 384.0 * amplitude * frequency ** 4 * 1.01
    assert worst_rate < 1e-4


def test_samples_hit_the_knots_exactly():
    """At the sample times the interpolant returns the samples."""
    trajectory = sinusoid_trajectory(PAPER_TRACKING['amplitudes'],
                                     PAPER_TRACKING['frequencies'], 2.0)
    for t, row, rates in zip(trajectory.times[:-1], trajectory.positions,
                             trajectory.velocities):
        positions, velocities = trajectory.sample(t + 1e-15 if t == 0.0 else t)
        assert positions == pytest.approx(row, abs=1e-13)
        assert velocities == pytest.approx(rates, abs=1e-9)


def test_linear_interpolation_without_rates():
    """Without velocities positions interpolate linearly and rates are the slopes."""
    trajectory = SampledTrajectory([0.0, 1.0, 3.0], [[0.0], [1.0], [-1.0]], axes=('pitch',))
    assert trajectory.sample(0.5) == ([0.5], [1.0])
    assert trajectory.sample(2.0) == ([0.0], [-1.0])
    assert trajectory.sample(-1.0) == ([0.0], [0.0])
    assert trajectory.sample(5.0) == ([-1.0], [0.0])


def one_line_error(match, *args, **kwargs):
    """SampledTrajectory(*args) raises a one-line ValueError matching ``match``."""
    with pytest.raises(ValueError, match=match) as info:
        SampledTrajectory(*args, **kwargs)
    assert '\n' not in str(info.value)
    return str(info.value)


@pytest.mark.parametrize('times', [[0.0, 1.0, 1.0], [0.0, 2.0, 1.0]])
def test_rejects_non_increasing_times(times):
    """Times must strictly increase; the message names the point."""
    message = one_line_error('greater than the previous', times, [[0.0]] * 3, axes=('roll',))
    assert 'point 2' in message


@pytest.mark.parametrize('times, positions, velocities, match', [
    ([0.0, float('nan')], [[0.0], [1.0]], None, 'finite'),
    ([-1.0, 1.0], [[0.0], [1.0]], None, '>= 0'),
    ([0.0, 1.0], [[0.0], [float('nan')]], None, 'positions .* finite'),
    ([0.0, 1.0], [[0.0], [float('inf')]], None, 'finite'),
    ([0.0, 1.0], [[0.0], [1.0]], [[0.0], [float('nan')]], 'velocities .* finite'),
])
def test_rejects_non_finite(times, positions, velocities, match):
    """NaN/inf times, positions or velocities are rejected."""
    one_line_error(match, times, positions, velocities, axes=('roll',))


@pytest.mark.parametrize('positions, velocities, match', [
    ([[0.0, 0.0, 0.0]], None, 'position rows'),
    ([[0.0, 0.0, 0.0]] * 2, [[0.0, 0.0, 0.0]], 'velocity rows'),
    ([[0.0, 0.0], [0.0, 0.0, 0.0]], None, '2 positions for 3 joints'),
    ([[0.0, 0.0, 0.0]] * 2, [[0.0, 0.0, 0.0], [0.0]], '1 velocities for 3 joints'),
])
def test_rejects_wrong_lengths(positions, velocities, match):
    """Row counts and row widths must match the times and the joints."""
    one_line_error(match, [0.0, 1.0], positions, velocities)


@pytest.mark.parametrize('axes', [('roll', 'thrust'), ('Roll',), ('roll', 'roll'), ()])
def test_rejects_bad_joint_names(axes):
    """Unknown, duplicated or missing joint names are rejected listing the allowed ones."""
    message = one_line_error('joint names', [0.0], [[0.0] * len(axes)], axes=axes)
    assert 'roll, pitch, yaw' in message


def test_rejects_empty():
    """A trajectory needs at least one point."""
    one_line_error('at least one', [], [])


def test_sinusoid_rejects_bad_duration_and_period():
    """sinusoid_trajectory validates its duration and sample period."""
    with pytest.raises(ValueError, match='duration'):
        sinusoid_trajectory((0.1,), (1.0,), 0.0, axes=('roll',))
    with pytest.raises(ValueError, match='sample_period'):
        sinusoid_trajectory((0.1,), (1.0,), 1.0, 2.0, axes=('roll',))


def test_generator_holds_setpoint():
    """Without a trajectory the setpoint is held with zero rates."""
    generator = ReferenceGenerator((0.1, -0.2, 0.3))
    assert generator.sample(5.0) == AttitudeReference(0.1, -0.2, 0.3)
    generator.set_setpoint(0.0, 0.2, -1.0)
    assert generator.sample(6.0) == AttitudeReference(0.0, 0.2, -1.0)


def test_generator_follows_then_holds_last_point():
    """A trajectory is followed from its start time; after its end the last point is held."""
    generator = ReferenceGenerator((0.0, 0.05, 0.0))
    amplitude, frequency = math.radians(20.0), 0.5
    trajectory = sinusoid_trajectory((amplitude,), (frequency,), 3.0, axes=('roll',))
    generator.set_trajectory(trajectory, start_time=10.0)
    reference = generator.sample(11.0)
    assert reference.roll == pytest.approx(amplitude * math.sin(frequency * 1.0), abs=1e-6)
    assert reference.roll_rate == pytest.approx(amplitude * frequency * math.cos(frequency),
                                                abs=1e-4)
    assert reference.pitch == 0.05                   # axes not in the trajectory keep the setpoint
    last = trajectory.positions[-1][0]
    for t in (13.0, 13.5, 100.0):
        held = generator.sample(t)
        assert held.roll == last and held.roll_rate == 0.0 and held.pitch == 0.05
    assert generator.trajectory is None


def test_setpoint_cancels_trajectory():
    """A new setpoint replaces a trajectory in progress."""
    generator = ReferenceGenerator()
    generator.set_trajectory(sinusoid_trajectory((0.3,), (1.0,), 5.0, axes=('yaw',)), 0.0)
    assert generator.sample(1.0).yaw != 0.0
    generator.set_setpoint(0.0, 0.0, 0.7)
    assert generator.trajectory is None
    assert generator.sample(2.0) == AttitudeReference(yaw=0.7)
