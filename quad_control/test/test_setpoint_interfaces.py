"""
The standard setpoint interfaces of issue #16, pure cores (no rclpy): guard, reference, laws.

- ``attitude_setpoint_quaternion``: decoded to roll, pitch, yaw, then the Euler setpoint's
  own path (same values, same clamp and counters); garbage refused per kind;
- ``thrust_setpoint``: force.z only, 0 .. what the rotors give; replaces the hover
  feed-forward while fresh (states' time since receipt), then the feed-forward is back;
- ``rate_setpoint``: finite, within max_rate_setpoint; tracked by pid (rate loop alone) and
  geometric (Lee's e_W loop alone, |e_W| decays exactly as exp(-k_Omega t) on the rigid
  body); refused under the laws that take none; expiry levels the vehicle at its heading;
- the reference ghost: arrows along the reference's axes, in the body frame.
"""

from __future__ import annotations

import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import pytest
from quad_control.attitude_controller import AttitudeController, BODY_RATE_LAWS, LAWS
from quad_control.input_guard import (body_rate_setpoint, collective_thrust,
                                      euler_from_setpoint_quaternion, GuardSettings,
                                      INPUT_ERRORS, InputError, InputGuard)
from quad_control.laws.geometric import GeometricLaw
from quad_control.laws.pid import PidLaw
from quad_control.measured_state import AttitudeState
from quad_control.reference import (AttitudeReference, ghost_triad, multiply,
                                    ReferenceGenerator, sinusoid_trajectory)
from quad_msgs_util.attitude_math import quaternion_from_euler
from quad_msgs_util.vehicle_parameters import load_vehicle

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
WEIGHT = VEHICLE.mass * VEHICLE.gravity
MAX_THRUST = AttitudeController(VEHICLE).max_thrust


def guard(**settings: float) -> InputGuard:
    return InputGuard(GuardSettings(**settings))


def rejected(g: InputGuard) -> dict[str, int]:
    return {k: v for k, v in g.rejected_kinds.items() if v}


# -- attitude_setpoint_quaternion ----------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-3.1, 3.1))
def test_a_quaternion_setpoint_holds_what_its_euler_angles_hold(roll: float, pitch: float,
                                                                yaw: float) -> None:
    euler, quaternion = guard(), guard()
    expected = euler.setpoint((roll, pitch, yaw)).value
    held = quaternion.quaternion_setpoint(quaternion_from_euler(roll, pitch, yaw)).value
    assert held == pytest.approx(expected, abs=1e-9)


def test_a_steep_quaternion_takes_the_euler_clamp_and_its_counter() -> None:
    g = guard(max_tilt=0.5)
    decision = g.quaternion_setpoint(quaternion_from_euler(0.9, -0.2, 1.0))
    assert decision.accepted and decision.value[0] == 0.5
    assert decision.value[1:] == pytest.approx([-0.2, 1.0])
    assert g.clamped_setpoints == 1 and decision.notes[0][0] == 'setpoint_clamped'


def test_a_quaternion_is_normalised_within_the_tolerance() -> None:
    q = quaternion_from_euler(0.3, 0.1, -0.4)
    assert euler_from_setpoint_quaternion([1.05 * v for v in q]) == \
        pytest.approx((0.3, 0.1, -0.4))
    # four decimals typed by hand: z = w = 0.7071
    assert euler_from_setpoint_quaternion((0.0, 0.0, 0.7071, 0.7071))[2] == \
        pytest.approx(math.pi / 2)


@pytest.mark.parametrize('quaternion, kind', [
    ((0.0, 0.0, 0.0, 0.0), 'norm'),  # what a zero-filled message holds
    ((0.0, 0.0, 0.0, 2.0), 'norm'),
    ((0.0, 0.0, 0.0, 0.85), 'norm'),
    ((math.nan, 0.0, 0.0, 1.0), 'non_finite'),
    ((0.0, math.inf, 0.0, 1.0), 'non_finite'),
])
def test_bad_quaternions_are_refused_and_counted_per_kind(quaternion: tuple, kind: str) -> None:
    g = guard()
    decision = g.quaternion_setpoint(quaternion)
    assert not decision.accepted and decision.key == f'quaternion_setpoint_{kind}'
    assert rejected(g) == {f'quaternion_setpoint_{kind}': 1}
    assert g.rejected['quaternion_setpoint'] == 1 and g.rejected['setpoint'] == 0
    assert decision.rejection.startswith(f'rejected quaternion_setpoint ({kind}): quaternion')
    assert kind in INPUT_ERRORS['quaternion_setpoint']
    values = g.values(0.0)
    assert values[f'rejected_quaternion_setpoint_{kind}'] == '1'


# -- thrust_setpoint -----------------------------------------------------------------------------
@pytest.mark.parametrize('force, torque, kind', [
    ((0.0, 0.0, -0.1), (0.0, 0.0, 0.0), 'negative'),
    ((0.0, 0.0, math.nan), (0.0, 0.0, 0.0), 'non_finite'),
    ((0.0, 0.0, 5.0), (0.0, 0.0, math.inf), 'non_finite'),
    ((0.1, 0.0, 5.0), (0.0, 0.0, 0.0), 'components'),
    ((0.0, 0.0, 5.0), (0.0, 0.0, 0.01), 'components'),
    ((0.0, 0.0, 17.6), (0.0, 0.0, 0.0), 'limit'),
    ((0.0, 0.0, 6376.5), (0.0, 0.0, 0.0), 'limit'),  # grams sent for newtons... times ten
])
def test_bad_thrust_setpoints_are_refused_and_counted_per_kind(force: tuple, torque: tuple,
                                                               kind: str) -> None:
    g = guard(max_thrust=MAX_THRUST)
    decision = g.thrust_setpoint(force, torque)
    assert not decision.accepted and rejected(g) == {f'thrust_setpoint_{kind}': 1}
    assert decision.rejection.startswith(f'rejected thrust_setpoint ({kind}): thrust setpoint')


def test_thrust_bounds_are_what_the_rotors_give() -> None:
    controller = AttitudeController(VEHICLE)
    top = controller.max_thrust
    mixer = controller.mixer
    assert top == pytest.approx(4 * mixer.b * mixer.max_speed ** 2)
    assert 2.0 * WEIGHT < top < 3.0 * WEIGHT  # the OS4: 17.6 N for a 6.4 N weight
    for value in (0.0, -0.0, WEIGHT, top):
        assert collective_thrust((0.0, 0.0, value), (0.0, 0.0, 0.0), top) == value
    with pytest.raises(InputError):
        collective_thrust((0.0, 0.0, math.nextafter(top, math.inf)), (0.0,) * 3, top)


def test_a_fresh_thrust_replaces_the_feed_forward_then_the_feed_forward_is_back() -> None:
    references = ReferenceGenerator(thrust_timeout=0.5)
    controller = AttitudeController(VEHICLE)
    state = AttitudeState(10.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0)
    hover = WEIGHT / math.cos(0.2)
    assert controller.update(state, references.sample(10.0)).thrust == pytest.approx(hover)
    references.set_thrust(8.0, now=10.0)
    for t in (10.0, 10.25, 10.5):  # fresh up to and with the timeout
        reference = references.sample(t)
        assert reference.thrust == 8.0
        assert controller.update(AttitudeState(t, 0.2, 0, 0, 0, 0, 0), reference).thrust == 8.0
    assert not references.events
    reference = references.sample(10.51)
    assert reference.thrust is None and references.thrust.expiries == 1
    assert references.events == ['thrust_setpoint: none for more than thrust_timeout 0.5 s '
                                 "(states' time): back to the hover feed-forward"]
    assert controller.update(AttitudeState(10.51, 0.2, 0, 0, 0, 0, 0),
                             reference).thrust == pytest.approx(hover)
    references.sample(12.0)
    assert len(references.events) == 1, 'an expiry is said once'


def test_the_thrust_age_starts_at_the_first_state_and_again_when_time_goes_back() -> None:
    references = ReferenceGenerator(thrust_timeout=0.5)
    references.set_thrust(7.0, now=None)  # before any state: counted from the next one
    assert references.sample(100.0).thrust == 7.0
    assert references.sample(100.4).thrust == 7.0
    assert references.thrust.age(100.4) == pytest.approx(0.4)
    assert references.sample(3.0).thrust == 7.0  # a restarted simulation: age from 3.0
    assert references.sample(3.5).thrust == 7.0
    assert references.sample(3.6).thrust is None


def test_the_thrust_is_independent_of_the_attitude_source() -> None:
    references = ReferenceGenerator()
    references.set_thrust(9.0, now=0.0)
    references.set_setpoint(0.1, 0.0, 0.0)
    references.set_trajectory(sinusoid_trajectory((0.1, 0.0, 0.0), (1.0, 0.0, 0.0), 1.0), 0.0)
    references.set_body_rates((0.1, 0.0, 0.0), now=0.0)
    assert references.sample(0.1).thrust == 9.0


# -- rate_setpoint -------------------------------------------------------------------------------
@pytest.mark.parametrize('rates, kind', [
    ((math.nan, 0.0, 0.0), 'non_finite'),
    ((0.0, 0.0, -math.inf), 'non_finite'),
    ((0.0, 10.5, 0.0), 'limit'),
    ((57.3, 0.0, 0.0), 'limit'),  # deg/s for rad/s
])
def test_bad_rate_setpoints_are_refused_and_counted_per_kind(rates: tuple, kind: str) -> None:
    g = guard(max_rate_setpoint=10.0)
    decision = g.rate_setpoint(rates)
    assert not decision.accepted and rejected(g) == {f'rate_setpoint_{kind}': 1}


def test_rate_setpoints_under_a_law_without_them_are_refused_as_unsupported() -> None:
    g = guard()
    decision = g.rate_setpoint((0.1, 0.0, 0.0), unsupported_by='lqr')
    assert decision.key == 'rate_setpoint_unsupported'
    assert decision.rejection == ('rejected rate_setpoint (unsupported): law lqr takes no '
                                  'body-rate setpoints (pid and geometric do): ignored')
    assert '\n' not in decision.rejection
    assert g.rate_setpoint((0.1, -0.2, 0.3)).value == (0.1, -0.2, 0.3)
    assert body_rate_setpoint((10.0, -10.0, 0.0), 10.0) == (10.0, -10.0, 0.0)


def test_which_laws_take_body_rates() -> None:
    controller = AttitudeController(VEHICLE)
    assert BODY_RATE_LAWS == ('pid', 'geometric')
    assert [law for law in LAWS if controller.supports_body_rates(law)] == list(BODY_RATE_LAWS)


def test_body_rates_are_tracked_with_the_measured_attitude_then_levelled_at_the_heading() -> None:
    references = ReferenceGenerator((0.2, 0.1, 1.0), rate_timeout=0.5)
    references.set_trajectory(sinusoid_trajectory((0.1, 0.0, 0.0), (1.0, 0.0, 0.0), 5.0), 0.0)
    references.set_body_rates((0.5, -0.1, 0.2), now=1.0)
    assert references.trajectory is None, 'the latest command wins'
    reference = references.sample(1.2, (0.3, -0.2, 2.0))
    assert reference.body_rates == (0.5, -0.1, 0.2)
    assert reference.angles == (0.3, -0.2, 2.0) and reference.rates == (0.0, 0.0, 0.0)
    reference = references.sample(1.6, (0.35, -0.25, 2.1))
    assert reference.body_rates is None and reference.angles == (0.0, 0.0, 2.1)
    assert references.events[-1] == ('rate_setpoint: none for more than rate_timeout 0.5 s '
                                     "(states' time): levelled at yaw 2.100 rad")
    assert references.setpoint == (0.0, 0.0, 2.1)


def test_a_setpoint_ends_body_rates_and_a_law_switch_can_too() -> None:
    references = ReferenceGenerator()
    references.set_body_rates((0.5, 0.0, 0.0), now=0.0)
    references.set_setpoint(0.1, 0.2, 0.3)
    assert references.sample(0.1, (0.0, 0.0, 0.0)).body_rates is None
    assert references.setpoint == (0.1, 0.2, 0.3) and not references.events
    references.set_body_rates((0.5, 0.0, 0.0), now=0.0)
    assert references.end_body_rates(heading=-1.0)
    assert references.setpoint == (0.0, 0.0, -1.0) and not references.end_body_rates(0.0)


def test_pid_takes_body_rates_as_its_rate_setpoints() -> None:
    law = PidLaw(VEHICLE)
    state = AttitudeState(0.0, 0.4, -0.3, 1.0, 0.1, 0.0, -0.2)
    reference = AttitudeReference(0.4, -0.3, 1.0, body_rates=(1.0, -50.0, 0.5))
    assert law.rate_setpoints(state, reference) == (1.0, -3.0, 0.5)  # clamped to max_rate
    torques = law.torques(state, reference)  # first update: P only
    assert torques == pytest.approx((0.06 * 0.9, 0.06 * -3.0, 0.08 * 0.7))


def test_geometric_tracks_body_rates_with_its_angular_velocity_loop() -> None:
    """Rigid body, RK4: |e_W| = |e_W(0)| exp(-k_Omega t) exactly, whatever the attitude."""
    law = GeometricLaw(VEHICLE)
    inertia = law.inertia
    desired = (0.8, -0.5, 0.3)
    reference = AttitudeReference(body_rates=desired)
    assert law.lyapunov(AttitudeState(0.0, 0.3, 0.2, 0.1, 0, 0, 0), reference) == (0, 0, 0)

    def acceleration(w: tuple) -> tuple:
        state = AttitudeState(0.0, 0.3, 0.2, 0.1, *w)
        torque = law.torques(state, reference)
        jw = tuple(j * v for j, v in zip(inertia, w))
        gyro = (w[1] * jw[2] - w[2] * jw[1], w[2] * jw[0] - w[0] * jw[2],
                w[0] * jw[1] - w[1] * jw[0])
        return tuple((t - g) / j for t, g, j in zip(torque, gyro, inertia))

    w, dt = (0.0, 0.0, 0.0), 1e-3
    start = math.dist(w, desired)
    for _ in range(500):
        k1 = acceleration(w)
        k2 = acceleration(tuple(a + 0.5 * dt * b for a, b in zip(w, k1)))
        k3 = acceleration(tuple(a + 0.5 * dt * b for a, b in zip(w, k2)))
        k4 = acceleration(tuple(a + dt * b for a, b in zip(w, k3)))
        w = tuple(a + dt / 6 * (b + 2 * c + 2 * d + e)
                  for a, b, c, d, e in zip(w, k1, k2, k3, k4))
    assert math.dist(w, desired) == pytest.approx(start * math.exp(-law.k_omega * 0.5),
                                                  rel=1e-6)


# -- the reference ghost -------------------------------------------------------------------------
def rotate(q: tuple, v: tuple) -> tuple:
    x, y, z, w = multiply(multiply(q, (*v, 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return x, y, z


def test_the_ghost_arrows_point_along_the_reference_axes_seen_from_the_body() -> None:
    body = quaternion_from_euler(0.2, -0.1, 0.7)
    reference = (0.0, 0.3, -0.5)
    q_ref = quaternion_from_euler(*reference)
    for arrow, axis in zip(ghost_triad(body, reference), ((1, 0, 0), (0, 1, 0), (0, 0, 1))):
        in_world = rotate(body, rotate(arrow, (1.0, 0.0, 0.0)))  # body frame -> world
        assert in_world == pytest.approx(rotate(q_ref, axis), abs=1e-12)
    level = ghost_triad((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    assert [rotate(q, (1.0, 0.0, 0.0)) for q in level] == \
        [pytest.approx(a, abs=1e-15) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]


def test_the_marker_frame_prefix_is_the_plants() -> None:
    # One rule for plant and controller: the plant re-exports the interface's function, so
    # the controller's marker frames are the plant's TF frames in every namespace (its values
    # are tested in quad_plant/test/test_vehicle_frames.py).
    from quad_msgs_util.interface import frame_prefix
    from quad_plant.vehicle_frames import frame_prefix as plant_prefix
    assert plant_prefix is frame_prefix
