"""Rotor allocation inverse and voltages (quad_control.mixer)."""

import dataclasses
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import pytest
from quad_control.mixer import Mixer
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.dynamics import body_torques

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
TABULATED = dataclasses.replace(VEHICLE, thrust_model='tabulated')


def allocation(vehicle, speeds):
    """Recompute T, U1, U2, U3 from rotor speeds with the vehicle's b and d."""
    b, d = vehicle.thrust_coefficient, vehicle.drag_coefficient
    s1, s2, s3, s4 = (w * w for w in speeds)
    return (b * (s1 + s2 + s3 + s4), b * (s4 - s2), b * (s3 - s1),
            d * (s1 - s2 + s3 - s4))


@pytest.mark.parametrize('vehicle', [VEHICLE, TABULATED], ids=['bemt', 'tabulated'])
@settings(max_examples=150, deadline=None)
@given(thrust=st.floats(3.0, 9.0), u1=st.floats(-0.3, 0.3), u2=st.floats(-0.3, 0.3),
       u3=st.floats(-0.01, 0.01))
def test_mix_is_exact_inverse(vehicle, thrust, u1, u2, u3):
    """Unsaturated: the returned speeds reproduce T, U1, U2, U3 exactly."""
    mixer = Mixer(vehicle)
    out = mixer.mix(thrust, u1, u2, u3)
    assert not out.saturated
    t, v1, v2, v3 = allocation(vehicle, out.rotor_speeds)
    assert t == pytest.approx(thrust, rel=1e-12)
    assert v1 == pytest.approx(u1, abs=1e-12 * thrust)
    assert v2 == pytest.approx(u2, abs=1e-12 * thrust)
    assert v3 == pytest.approx(u3, abs=1e-12 * thrust * vehicle.drag_coefficient
                               / vehicle.thrust_coefficient)
    # Body torques: tau = (l U1, l U2, -U3).
    tau = body_torques(vehicle, out.rotor_speeds, mixer.b, mixer.d)
    arm = vehicle.arm_length
    assert tau == pytest.approx((arm * u1, arm * u2, -u3), abs=1e-11)


@settings(max_examples=100, deadline=None)
@given(thrust=st.floats(0.0, 25.0), u1=st.floats(-3.0, 3.0), u2=st.floats(-3.0, 3.0),
       u3=st.floats(-0.1, 0.1))
def test_voltages_are_the_motor_steady_voltages(thrust, u1, u2, u3):
    """Voltages equal motor.steady_voltage(w, d) and speeds stay within the motor's range."""
    mixer = Mixer(VEHICLE)
    out = mixer.mix(thrust, u1, u2, u3)
    motor = VEHICLE.motor
    for w, u in zip(out.rotor_speeds, out.voltages):
        assert mixer.min_speed <= w <= mixer.max_speed * (1 + 1e-12)
        expected = min(max(motor.steady_voltage(w, VEHICLE.drag_coefficient),
                           motor.voltage_min), motor.voltage_max)
        assert u == pytest.approx(expected, rel=1e-14, abs=1e-14)
        assert motor.voltage_min <= u <= motor.voltage_max


def test_hover_mix():
    """Thrust m g and zero U give the hover speed and the hover voltage on every rotor."""
    mixer = Mixer(VEHICLE)
    out = mixer.mix(VEHICLE.mass * VEHICLE.gravity, 0.0, 0.0, 0.0)
    assert out.rotor_speeds == pytest.approx((VEHICLE.hover_rotor_speed,) * 4, rel=1e-14)
    voltage = VEHICLE.motor.steady_voltage(VEHICLE.hover_rotor_speed, VEHICLE.drag_coefficient)
    assert out.voltages == pytest.approx((voltage,) * 4, rel=1e-14)
    assert not out.saturated


def test_saturation_high_is_flagged_and_clamped():
    """More thrust than four rotors at voltage_max can give: clamped at the top speed."""
    mixer = Mixer(VEHICLE)
    top = mixer.max_speed
    assert top == pytest.approx(VEHICLE.motor.steady_speed(VEHICLE.motor.voltage_max,
                                                           VEHICLE.drag_coefficient))
    out = mixer.mix(4.0 * VEHICLE.thrust_coefficient * top ** 2 * 1.1, 0.0, 0.0, 0.0)
    assert out.saturated
    assert out.rotor_speeds == pytest.approx((top,) * 4, rel=1e-14)
    assert out.voltages == pytest.approx((VEHICLE.motor.voltage_max,) * 4, rel=1e-12)


def test_saturation_low_is_flagged_and_clamped():
    """A roll demand beyond the collective drives one rotor to zero: flagged, not negative."""
    mixer = Mixer(VEHICLE)
    thrust = VEHICLE.mass * VEHICLE.gravity
    out = mixer.mix(thrust, thrust, 0.0, 0.0)    # U1 = T needs w2^2 < 0
    assert out.saturated
    assert out.rotor_speeds[1] == 0.0
    assert out.voltages[1] == VEHICLE.motor.voltage_min
    assert all(not math.isnan(w) for w in out.rotor_speeds)


def test_just_inside_limits_is_not_saturated():
    """A command whose largest rotor sits just below the top speed is not flagged."""
    mixer = Mixer(VEHICLE)
    b = VEHICLE.thrust_coefficient
    top = mixer.max_speed * (1.0 - 1e-9)
    thrust = 4.0 * b * top ** 2
    assert not mixer.mix(thrust, 0.0, 0.0, 0.0).saturated
    assert mixer.mix(thrust * (1.0 + 1e-6), 0.0, 0.0, 0.0).saturated


def test_signs_of_the_allocation():
    """Positive U1 speeds up rotor 4 (left), U2 rotor 3 (rear), U3 the CCW pair 1 and 3."""
    mixer = Mixer(VEHICLE)
    thrust = VEHICLE.mass * VEHICLE.gravity
    hover = mixer.mix(thrust, 0.0, 0.0, 0.0).rotor_speeds[0]
    w = mixer.mix(thrust, 0.05, 0.0, 0.0).rotor_speeds
    assert w[3] > hover > w[1] and w[0] == pytest.approx(hover) == w[2]
    w = mixer.mix(thrust, 0.0, 0.05, 0.0).rotor_speeds
    assert w[2] > hover > w[0]
    w = mixer.mix(thrust, 0.0, 0.0, 0.001).rotor_speeds
    assert w[0] > hover and w[2] > hover and w[1] < hover and w[3] < hover


@settings(max_examples=200, deadline=None)
@given(thrust=st.floats(0.0, 25.0), u1=st.floats(-3.0, 3.0), u2=st.floats(-3.0, 3.0),
       u3=st.floats(-0.3, 0.3))
def test_desaturation_keeps_roll_and_pitch_before_thrust_and_yaw(thrust, u1, u2, u3):
    """Saturated: within limits; roll/pitch given in full when they fit the motors' range."""
    mixer = Mixer(VEHICLE)
    b = mixer.b
    out = mixer.mix(thrust, u1, u2, u3)
    low, high = mixer.min_speed ** 2, mixer.max_speed ** 2
    assert all(low * (1 - 1e-12) <= w * w <= high * (1 + 1e-12) for w in out.rotor_speeds)
    t, v1, v2, v3 = allocation(VEHICLE, out.rotor_speeds)
    assert out.achieved == pytest.approx((t, v1, v2, v3), rel=1e-9, abs=1e-9)
    if not out.saturated:
        assert out.axis_saturation == (0, 0, 0)
        return
    if max(abs(u1), abs(u2)) / b <= (high - low) * (1 - 1e-9):
        # Roll and pitch fit: the collective moved instead, they are given exactly.
        assert v1 == pytest.approx(u1, abs=1e-9) and v2 == pytest.approx(u2, abs=1e-9)
        assert out.axis_saturation[:2] == (0, 0)
    else:
        # Scaled together: the direction of (U1, U2) is kept.
        assert v1 * u2 == pytest.approx(v2 * u1, abs=1e-9)
    # Yaw is only ever reduced toward zero, never reversed or increased.
    assert v3 * u3 >= -1e-15 and abs(v3) <= abs(u3) * (1 + 1e-9) + 1e-15
    # The signs say which way each input was cut (what an integrator's anti-windup needs).
    for want, got, sign in zip((u1, u2, u3), (v1, v2, v3), out.axis_saturation):
        assert (sign == 1 and want > got) or (sign == -1 and want < got) or (
            sign == 0 and abs(want - got) < 1e-6)


def test_saturated_upside_down_thrust_leaves_roll_authority():
    """Tilt compensation at its cap (2.76 m g) saturates every rotor: thrust gives way to roll."""
    mixer = Mixer(VEHICLE)
    thrust = VEHICLE.mass * VEHICLE.gravity / math.cos(1.2)
    out = mixer.mix(thrust, -0.3, 0.0, 0.0)
    assert out.saturated
    t, v1, v2, v3 = allocation(VEHICLE, out.rotor_speeds)
    assert v1 == pytest.approx(-0.3, rel=1e-9) and abs(v2) < 1e-9 and abs(v3) < 1e-12
    assert t < thrust
    assert out.axis_saturation == (0, 0, 0)
