"""
The position-controller example's pure core (quad_control.examples.position_law) and table.

Frames are REP-103: world ENU, body FLU, so a vehicle that must go east (+x) pitches nose down
(positive pitch: body z leans to +x) and one that must go north (+y) rolls left wing down
(negative roll). Hover asks for the weight and a level attitude; every limit holds, however
large the error.
"""

from __future__ import annotations

import math

import pytest
from quad_control.examples.position_law import (PositionGains, PositionLaw, VehicleLimits,
                                                Waypoint, waypoints_from_flat,
                                                WaypointSequencer, world_velocity)
from quad_control.examples.position_parameters import (check_parameter, GAIN_PARAMETERS,
                                                       POSITION_PARAMETERS,
                                                       settings_from_values, VehicleNumbers)
from quad_msgs_util.attitude_math import quaternion_from_euler, rotation_matrix_from_quaternion

MASS, GRAVITY, MAX_THRUST = 0.65, 9.81, 17.56  # os4: four rotors at 11.1 V give 17.56 N
WEIGHT = MASS * GRAVITY
LIMITS = VehicleLimits.from_vehicle(MASS, GRAVITY, MAX_THRUST)
LEVEL = (0.0, 0.0, 0.0, 1.0)
ORIGIN = (0.0, 0.0, 0.0)


def body_z(orientation):
    """Return the body z axis in the world frame (third column of R)."""
    rotation = rotation_matrix_from_quaternion(*orientation)
    return tuple(rotation[row][2] for row in range(3))


def tilt(orientation):
    """Return the angle between body z and world z [rad]."""
    return math.acos(max(-1.0, min(1.0, body_z(orientation)[2])))


@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.5])
def test_hover_asks_for_the_weight_and_a_level_attitude(yaw):
    command = PositionLaw(LIMITS).update((1.0, 2.0, 3.0), ORIGIN, (1.0, 2.0, 3.0), yaw, 0.02,
                                         LEVEL)
    assert command.thrust == pytest.approx(WEIGHT, rel=1e-12)
    assert (command.roll, command.pitch) == (pytest.approx(0.0, abs=1e-15),
                                             pytest.approx(0.0, abs=1e-15))
    assert command.orientation == pytest.approx(quaternion_from_euler(0.0, 0.0, yaw), abs=1e-15)
    assert not (command.tilt_limited or command.thrust_limited)


@pytest.mark.parametrize('error, yaw, roll_sign, pitch_sign', [
    ((1.0, 0.0), 0.0, 0, +1),  # east, heading east: nose down
    ((-1.0, 0.0), 0.0, 0, -1),  # west: nose up
    ((0.0, 1.0), 0.0, -1, 0),  # north, heading east: left wing down (negative roll)
    ((0.0, -1.0), 0.0, +1, 0),  # south: right wing down
    ((0.0, 1.0), math.pi / 2, 0, +1),  # north, heading north: nose down
    ((1.0, 0.0), math.pi / 2, +1, 0),  # east, heading north: east is on the right
])
def test_a_lateral_error_tilts_toward_the_target(error, yaw, roll_sign, pitch_sign):
    target = (error[0], error[1], 0.0)
    command = PositionLaw(LIMITS).update(ORIGIN, ORIGIN, target, yaw, 0.0, LEVEL)
    for value, sign in ((command.roll, roll_sign), (command.pitch, pitch_sign)):
        assert value == pytest.approx(0.0, abs=1e-12) if sign == 0 else value * sign > 0.05
    z_axis = body_z(command.orientation)
    # Body z (the thrust) leans toward the target, in the world frame, whatever the heading.
    assert z_axis[0] * error[0] + z_axis[1] * error[1] > 0.05
    assert abs(z_axis[0] * error[1] - z_axis[1] * error[0]) < 1e-12
    assert command.yaw == pytest.approx(yaw)


def test_below_the_target_climbs_above_it_descends():
    law = PositionLaw(LIMITS)
    assert law.update(ORIGIN, ORIGIN, (0.0, 0.0, 0.1), 0.0, 0.0, LEVEL).thrust > WEIGHT
    assert law.update(ORIGIN, ORIGIN, (0.0, 0.0, -0.1), 0.0, 0.0, LEVEL).thrust < WEIGHT


def test_moving_toward_the_target_is_damped():
    law = PositionLaw(LIMITS)
    still = law.update(ORIGIN, ORIGIN, (1.0, 0.0, 0.0), 0.0, 0.0, LEVEL)
    fast = law.update(ORIGIN, (3.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0, 0.0, LEVEL)
    assert fast.pitch < 0.0 < still.pitch  # too fast toward it: brake


@pytest.mark.parametrize('target', [(100.0, 0.0, 0.0), (-70.0, 70.0, 0.0), (100.0, 0.0, 100.0),
                                    (100.0, 0.0, -100.0), (0.0, 0.0, 100.0), (0.0, 0.0, -100.0)])
@pytest.mark.parametrize('velocity', [ORIGIN, (-20.0, 5.0, -10.0), (0.0, 0.0, 30.0)])
def test_the_limits_hold_for_any_error(target, velocity):
    gains = PositionGains(max_tilt=0.3)
    law = PositionLaw(LIMITS, gains)
    tilted = quaternion_from_euler(0.2, -0.25, 1.0)
    for orientation in (LEVEL, tilted, None):
        command = law.update(ORIGIN, velocity, target, 0.3, 0.02, orientation)
        assert LIMITS.thrust_min <= command.thrust <= LIMITS.thrust_max
        assert tilt(command.orientation) <= gains.max_tilt + 1e-12
        assert math.isclose(math.hypot(*command.orientation[:3], command.orientation[3]), 1.0)
    assert LIMITS.thrust_max == pytest.approx(0.8 * MAX_THRUST)
    assert LIMITS.thrust_min == pytest.approx(0.3 * WEIGHT)


def test_the_horizontal_force_gives_way_to_the_vertical_at_full_thrust():
    limits = VehicleLimits(MASS, GRAVITY, 0.3 * WEIGHT, 1.05 * WEIGHT)
    command = PositionLaw(limits, PositionGains(max_tilt=1.0)).update(
        ORIGIN, ORIGIN, (100.0, 0.0, 100.0), 0.0, 0.0)
    assert command.thrust == pytest.approx(limits.thrust_max)
    assert command.tilt_limited and command.thrust_limited
    # All of the thrust goes up (fz = thrust_max): nothing is left for the horizontal.
    assert command.pitch == pytest.approx(0.0, abs=1e-6)


def test_the_integral_is_clamped_and_frozen_while_saturated():
    gains = PositionGains(horizontal_i=0.5, vertical_i=0.5, integral_limit=0.2)
    law = PositionLaw(LIMITS, gains)
    for _ in range(1000):  # 20 s below and behind a close target: the integral fills
        law.update(ORIGIN, (-0.05, 0.0, -0.05), (0.01, 0.0, 0.01), 0.0, 0.02, LEVEL)
    assert law.integral[0] * gains.horizontal_i == pytest.approx(0.2)
    assert law.integral[2] * gains.vertical_i == pytest.approx(0.2)
    law.reset()
    for _ in range(100):  # flying away fast: the output saturates, the integral must not move
        command = law.update(ORIGIN, (-5.0, 0.0, 0.0), (100.0, 0.0, 0.0), 0.0, 0.02, LEVEL)
        assert command.tilt_limited
    assert law.integral == [0.0, 0.0, 0.0]


def test_world_velocity_rotates_the_body_twist():
    heading_north = quaternion_from_euler(0.0, 0.0, math.pi / 2)
    assert world_velocity(heading_north, (1.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0))
    assert world_velocity(LEVEL, (1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)


def test_a_point_mass_with_attitude_lag_flies_three_waypoints():
    """The cascade and the sequencer together, on a point mass whose attitude lags 0.15 s."""
    waypoints = waypoints_from_flat([1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.5, 0.5, 0.0, 0.0, 1.0, 0.0])
    law, sequencer = PositionLaw(LIMITS), WaypointSequencer(waypoints, 0.05, 0.1, 0.5)
    dt, lag = 0.02, 0.15
    position, velocity, thrust_axis, thrust = [0.0] * 3, [0.0] * 3, [0.0, 0.0, 1.0], WEIGHT
    time = 0.0
    while not sequencer.finished and time < 30.0:
        sequencer.update(time, tuple(position), tuple(velocity))
        target = sequencer.target
        command = law.update(tuple(position), tuple(velocity), target.position, target.yaw, dt)
        wanted = body_z(command.orientation)
        thrust_axis = [a + (w - a) * dt / lag for a, w in zip(thrust_axis, wanted)]
        thrust += (command.thrust - thrust) * dt / lag
        norm = math.sqrt(sum(a * a for a in thrust_axis))
        for axis in range(3):
            acceleration = thrust * thrust_axis[axis] / norm / MASS - GRAVITY * (axis == 2)
            velocity[axis] += acceleration * dt
            position[axis] += velocity[axis] * dt
        time += dt
    assert sequencer.finished, f'at t={time:.1f} s: {position}, {sequencer.arrivals}'
    assert [a.index for a in sequencer.arrivals] == [0, 1, 2]
    assert all(a.error <= a.max_error <= 0.05 for a in sequencer.arrivals)
    assert time < 20.0


def test_a_waypoint_is_reached_after_dwelling_inside_the_radius():
    sequencer = WaypointSequencer([Waypoint(1.0, 0.0, 0.0, 0.0), Waypoint(2.0, 0.0, 0.0, 0.0)],
                                  arrival_radius=0.1, arrival_speed=0.2, dwell=0.5)
    still = (0.0, 0.0, 0.0)
    assert sequencer.update(0.0, (0.0, 0.0, 0.0), still) is None  # leg starts at t=0
    assert sequencer.update(1.0, (0.95, 0.0, 0.0), (0.5, 0.0, 0.0)) is None  # too fast
    assert sequencer.update(1.1, (0.95, 0.0, 0.0), still) is None  # dwell starts
    assert sequencer.update(1.3, (1.2, 0.0, 0.0), still) is None  # out again: dwell broken
    assert sequencer.update(1.4, (1.08, 0.0, 0.0), still) is None  # dwell starts again
    assert sequencer.update(1.8, (1.02, 0.0, 0.0), still) is None
    arrival = sequencer.update(1.9, (1.01, 0.0, 0.0), still)
    assert arrival is not None and arrival.index == 0 and arrival.time == 1.9
    assert arrival.error == pytest.approx(0.01) and arrival.max_error == pytest.approx(0.08)
    assert arrival.leg_time == pytest.approx(1.9)
    assert sequencer.target.x == 2.0 and not sequencer.finished
    sequencer.update(2.0, (2.0, 0.0, 0.0), still)
    last = sequencer.update(2.5, (2.0, 0.0, 0.0), still)
    assert last is not None and last.index == 1 and last.leg_time == pytest.approx(0.6)
    assert sequencer.finished and sequencer.target.x == 2.0  # the last one is held
    assert sequencer.update(3.0, (2.0, 0.0, 0.0), still) is None


@pytest.mark.parametrize('values, says', [
    ([], 'waypoints: 0 numbers: must be x, y, z, yaw per waypoint'),
    ([1.0, 2.0, 3.0, 0.0, 1.0, 2.0], 'waypoints: 6 numbers'),
    ([1.0, 2.0, 3.0, 0.0, 1.0, float('nan'), 3.0, 0.0],
     'waypoints: waypoint 1 y = nan: must be a finite'),
    ([1.0, 2.0, 3.0, True], 'waypoints: waypoint 0 yaw = True'),
    ([0.0] * 4004, 'waypoints: 1001 waypoints: at most 1000'),
])
def test_bad_waypoints_are_one_line_errors(values, says):
    with pytest.raises(ValueError, match='^' + says.replace('(', r'\(')) as error:
        waypoints_from_flat(values)
    assert '\n' not in str(error.value)


def test_the_table_and_the_core_agree_on_the_gains():
    assert {spec.name: spec.default for spec in GAIN_PARAMETERS} == vars(PositionGains())
    names = [spec.name for spec in POSITION_PARAMETERS]
    assert len(names) == len(set(names))


VEHICLE = VehicleNumbers(MASS, GRAVITY, MAX_THRUST)
DEFAULTS = {spec.name: spec.default for spec in POSITION_PARAMETERS}


def test_default_settings_fly_one_waypoint_at_50_hz():
    settings = settings_from_values(DEFAULTS, VEHICLE)
    assert settings.waypoints == (Waypoint(0.0, 0.0, 1.0, 0.0),)
    assert settings.control_period == pytest.approx(0.02)
    assert settings.limits == LIMITS


@pytest.mark.parametrize('name, value, says', [
    ('waypoints', [1.0, 2.0], 'parameter waypoints: 2 numbers'),
    ('waypoints', [1, 2, 3, 4], 'parameter waypoints = [1, 2, 3, 4]: is INTEGER_ARRAY, must be '
                                'DOUBLE_ARRAY'),
    ('waypoints', [], 'parameter waypoints = []: must be x, y, z, yaw per waypoint'),
    ('max_tilt', 2.0, 'parameter max_tilt = 2.0: out of range [0.01, 1.2] rad'),
    ('dwell', -1.0, 'parameter dwell = -1.0: out of range'),
    ('horizontal_p', 1, 'parameter horizontal_p = 1: is INTEGER, must be DOUBLE'),
    ('thrust_max_fraction', 0.3, 'parameters thrust_min_fraction = 0.3, thrust_max_fraction = '
                                 '0.3: thrust limits [1.913, 5.268] N: the weight 6.377 N must'),
])
def test_bad_parameters_are_refused_with_a_reason(name, value, says):
    with pytest.raises(ValueError) as error:
        settings_from_values({**DEFAULTS, name: value}, VEHICLE)
    assert str(error.value).startswith(says), str(error.value)
    if name != 'thrust_max_fraction':
        assert check_parameter(name, value).startswith(says)
