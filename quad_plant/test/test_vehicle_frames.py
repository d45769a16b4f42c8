"""
quad_plant.vehicle_frames against the plant's own state: frames, transforms, rotor angles, arrows.

Every expected value comes from the simulation's snapshot or from quad_msgs_util.attitude_math
(the plant's rotation matrix), never from the module under test.
"""

from __future__ import annotations

import math

import pytest
from quad_msgs_util.attitude_math import rotation_matrix, rotation_matrix_from_quaternion
from quad_msgs_util.interface import ROTOR_NAMES
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.simulation import Simulation
from quad_plant.vehicle_frames import (frame_prefix, reference_axes, rotate, RotorAngles,
                                       thrust_arrows, thrust_scale, VehicleFrames,
                                       VehicleTransforms, world_pose)

VOLTS = (6.0, 6.3, 5.8, 6.1)  # unequal, so the vehicle rolls, pitches and yaws


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle(default_vehicle_file())


def flown(vehicle, mode: str) -> Simulation:
    sim = Simulation(vehicle, mode, initial_attitude=[0.2, -0.3, 1.0],
                     initial_position=[1.0, -2.0, 3.0])
    sim.advance(VOLTS, 0.25)
    return sim


def matrix_times(rows, vector):
    return tuple(sum(r * v for r, v in zip(row, vector)) for row in rows)


def close(a, b, tol=1e-12):
    return all(abs(x - y) <= tol for x, y in zip(a, b)) and len(a) == len(b)


# -- prefix and names -------------------------------------------------------------------------
@pytest.mark.parametrize('value, namespace, expected', [
    ('auto', '/', ''), ('auto', '/v0', 'v0/'), ('auto', '/fleet/v0', 'fleet/v0/'),
    ('', '/v0', ''), ('robot1', '/v0', 'robot1/'), ('a/b/', '/', 'a/b/')])
def test_frame_prefix(value, namespace, expected):
    assert frame_prefix(value, namespace) == expected


@pytest.mark.parametrize('value', ['/v0', 'v 0', 'v0//x', 'ü', 'x' * 60 + '!'])
def test_bad_frame_prefix_is_one_line(value):
    with pytest.raises(ValueError) as error:
        frame_prefix(value, '/')
    text = str(error.value)
    assert text.startswith('parameter frame_prefix = ') and '\n' not in text
    assert len(text) < 200


def test_names_are_prefixed():
    frames = VehicleFrames.named('v0/')
    assert (frames.world, frames.stand, frames.body) == ('v0/odom', 'v0/stand', 'v0/base_link')
    assert frames.rotors == tuple(f'v0/{name}' for name in ROTOR_NAMES)
    assert frames.joints == tuple(f'v0/{name}_joint' for name in ROTOR_NAMES)
    plain = VehicleFrames.named('', 'world', 'body')
    assert (plain.world, plain.body, plain.rotors[0]) == ('world', 'body', 'rotor_1')


# -- transforms against the state -------------------------------------------------------------
def test_free_flight_transforms(vehicle):
    sim = flown(vehicle, 'free_flight')
    state = sim.snapshot()
    frames = VehicleFrames.named('v0/')
    transforms = VehicleTransforms(frames, vehicle.arm_length, 'free_flight')
    assert transforms.static(123) == []
    angles = [0.1, -0.2, 3.0, -3.1]
    body, *rotors = transforms.dynamic(777, state, angles)
    assert (body.stamp_ns, body.parent, body.child) == (777, 'v0/odom', 'v0/base_link')
    assert body.translation == state.position and body.translation != (0.0, 0.0, 0.0)
    assert body.rotation == state.orientation
    # Arm positions of the "+" layout, rotor order of the mixer: front, right, rear, left.
    arm = vehicle.arm_length
    expected = [(arm, 0.0, 0.0), (0.0, -arm, 0.0), (-arm, 0.0, 0.0), (0.0, arm, 0.0)]
    spins = (1.0, -1.0, 1.0, -1.0)
    for i, rotor in enumerate(rotors):
        assert (rotor.stamp_ns, rotor.parent, rotor.child) == (777, 'v0/base_link',
                                                               f'v0/rotor_{i + 1}')
        assert close(rotor.translation, expected[i])
        x, y, z, w = rotor.rotation
        assert (x, y) == (0.0, 0.0)
        # The joint angle about the spin vector spin*z: z = spin sin(a/2), w = cos(a/2).
        assert close((z, w), (spins[i] * math.sin(angles[i] / 2), math.cos(angles[i] / 2)))


def test_rotor_tf_off(vehicle):
    state = flown(vehicle, 'free_flight').snapshot()
    transforms = VehicleTransforms(VehicleFrames.named(), vehicle.arm_length, 'free_flight',
                                   rotor_tf=False)
    assert [t.child for t in transforms.dynamic(1, state, [0.0] * 4)] == ['base_link']


def test_test_stand_transforms(vehicle):
    sim = flown(vehicle, 'attitude')
    state = sim.snapshot()
    frames = VehicleFrames.named('v1/')
    transforms = VehicleTransforms(frames, vehicle.arm_length, 'attitude')
    (static,) = transforms.static(5)
    assert (static.stamp_ns, static.parent, static.child) == (5, 'v1/odom', 'v1/stand')
    assert static.translation == (0.0, 0.0, 0.0) and static.rotation == (0.0, 0.0, 0.0, 1.0)
    body = transforms.dynamic(state.time_ns, state, [0.0] * 4)[0]
    assert (body.stamp_ns, body.parent, body.child) == (state.time_ns, 'v1/stand',
                                                        'v1/base_link')
    assert body.translation == (0.0, 0.0, 0.0)
    assert body.rotation == state.orientation
    # The attitude moved: the transform carries the state, not the initial attitude.
    assert abs(state.roll - 0.2) > 1e-3


def test_rotate_is_the_plants_rotation(vehicle):
    state = flown(vehicle, 'free_flight').snapshot()
    rows = rotation_matrix_from_quaternion(*state.orientation)
    for vector in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, -0.7, 2.0)):
        assert close(rotate(state.orientation, vector), matrix_times(rows, vector))


def test_world_pose(vehicle):
    flight = flown(vehicle, 'free_flight').snapshot()
    assert world_pose(flight, True) == (flight.position, flight.orientation)
    stand = flown(vehicle, 'attitude').snapshot()
    assert world_pose(stand, False) == ((0.0, 0.0, 0.0), stand.orientation)


# -- rotor angles -----------------------------------------------------------------------------
def test_rotor_angles_integrate_the_speeds():
    angles = RotorAngles()
    assert angles.update(1_000_000_000, (100.0, 200.0, 300.0, 0.0)) == [0.0] * 4
    # Trapezoid from 100 to 110 rad/s over 2 ms: 0.21 rad; a republished state adds nothing.
    first = list(angles.update(1_002_000_000, (110.0, 200.0, 300.0, 0.0)))
    assert close(first, [0.21, 0.4, 0.6, 0.0])
    assert angles.update(1_002_000_000, (999.0,) * 4) == first
    assert angles.update(1_001_000_000, (999.0,) * 4) == first  # earlier: ignored too
    # Wrapped to [-pi, pi): 10 s at 1 rad/s is 10 rad = 10 - 4 pi.
    slow = RotorAngles()
    slow.update(0, (1.0,) * 4)
    wrapped = slow.update(10_000_000_000, (1.0,) * 4)
    assert close(wrapped, [10.0 - 4.0 * math.pi] * 4, 1e-9)
    assert all(-math.pi <= a < math.pi for a in wrapped)


def test_rotor_angles_follow_a_flight(vehicle):
    """Summed over a run the angles are the integral of the rotor speeds (mod 2 pi)."""
    sim = Simulation(vehicle, 'attitude')
    angles = RotorAngles()
    total = [0.0] * 4
    previous = sim.snapshot()
    angles.update(previous.time_ns, previous.rotor_speeds)
    for _ in range(50):
        sim.advance(VOLTS, 0.002)
        state = sim.snapshot()
        for i in range(4):
            total[i] += 0.5 * (previous.rotor_speeds[i] + state.rotor_speeds[i]) * 0.002
        previous = state
        result = angles.update(state.time_ns, state.rotor_speeds)
    for got, want in zip(result, total):
        assert abs(math.remainder(got - want, 2.0 * math.pi)) < 1e-9


# -- thrust arrows ----------------------------------------------------------------------------
def test_thrust_arrows(vehicle):
    state = flown(vehicle, 'free_flight').snapshot()
    transforms = VehicleTransforms(VehicleFrames.named(), vehicle.arm_length, 'free_flight')
    scale = thrust_scale(vehicle.arm_length, vehicle.mass, vehicle.gravity)
    arrows = thrust_arrows(state, transforms.positions, scale, True)
    rows = rotation_matrix_from_quaternion(*state.orientation)
    body_z = tuple(row[2] for row in rows)
    arm = vehicle.arm_length
    hubs = [(arm, 0.0, 0.0), (0.0, -arm, 0.0), (-arm, 0.0, 0.0), (0.0, arm, 0.0)]
    assert [a.rotor for a in arrows] == [0, 1, 2, 3]
    for arrow, speed, hub in zip(arrows, state.rotor_speeds, hubs):
        thrust = state.thrust_coefficient * speed * speed
        assert arrow.thrust == pytest.approx(thrust, rel=1e-12)
        world_hub = tuple(p + h for p, h in zip(state.position, matrix_times(rows, hub)))
        assert close(arrow.start, world_hub)
        length = [e - s for s, e in zip(arrow.start, arrow.end)]
        assert close(length, [thrust * scale * z for z in body_z])
    # One rotor's hover thrust is an arm long.
    assert scale * vehicle.mass * vehicle.gravity / 4.0 == pytest.approx(arm)
    assert thrust_scale(0.2, 1.0, 0.0) == 0.1


def test_thrust_arrows_on_the_stand_start_at_the_pivot(vehicle):
    state = flown(vehicle, 'attitude').snapshot()
    transforms = VehicleTransforms(VehicleFrames.named(), vehicle.arm_length, 'attitude')
    arrows = thrust_arrows(state, transforms.positions, 0.1, False)
    rows = rotation_matrix_from_quaternion(*state.orientation)
    assert close(arrows[0].start, matrix_times(rows, (vehicle.arm_length, 0.0, 0.0)))


def test_unknown_mode():
    with pytest.raises(ValueError, match='mode'):
        VehicleTransforms(VehicleFrames.named(), 0.2, 'hover')


def test_reference_axes_are_the_reference_rotation():
    origin = (1.0, -2.0, 0.5)
    axes = reference_axes(origin, 0.3, -0.2, 2.0, 0.5)
    rows = rotation_matrix(0.3, -0.2, 2.0)
    for axis, (start, end) in enumerate(axes):
        assert start == origin
        assert close([e - s for s, e in zip(start, end)], [0.5 * row[axis] for row in rows])


# -- the parameters ---------------------------------------------------------------------------
def test_visualization_parameters_and_options():
    from quad_msgs_util.parameter_table import check_value
    from quad_plant.visualization_parameters import (VISUALIZATION_PARAMETERS,
                                                     VisualizationOptions)

    class Value:
        def __init__(self, value):
            self.value = value

    table = {spec.name: spec for spec in VISUALIZATION_PARAMETERS}
    assert set(table) == {'frame_prefix', 'publish_tf', 'rotor_tf', 'publish_markers',
                          'marker_rate'}
    for spec in VISUALIZATION_PARAMETERS:
        assert check_value(spec, spec.default) is None
    assert frame_prefix(table['frame_prefix'].default, '/v0') == 'v0/'
    assert check_value(table['marker_rate'], 0.0).endswith('out of range [0.5, 100.0] Hz')
    given = {'world_frame_id': 'map', 'frame_id': 'body', 'publish_tf': False,
             'rotor_tf': False, 'publish_markers': True, 'marker_rate': 5.0}
    options = VisualizationOptions.from_parameters(lambda name: Value(given[name]))
    assert options == VisualizationOptions('map', 'body', False, False, True, 5.0)
