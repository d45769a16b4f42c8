"""BEMT propeller coefficients and the motor model (propeller_model, motor_model)."""

import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import pytest
from quad_msgs_util.propeller_model import (blade_element_coefficients, hover_coefficients,
                                            rotor_factors, solve_inflow)
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.integrator import rk4_step

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
ROTOR = VEHICLE.rotor
MOTOR = VEHICLE.motor
DRAG = VEHICLE.drag_coefficient


def momentum_residual(advance, climb, inflow):
    """Glauert momentum theory residual with C_T taken from blade element theory."""
    c_t, _ = blade_element_coefficients(ROTOR, advance, inflow)
    return inflow - climb - c_t / (2.0 * math.hypot(advance, inflow))


def test_os4_hover_b_and_d_match_tabulated_values():
    """BEMT on the OS4 blade gives b, d within 3 % of 3.13e-5 N s^2 and 7.5e-7 N m s^2."""
    c_t, c_q, inflow = hover_coefficients(ROTOR)
    assert inflow == pytest.approx(0.087, abs=1e-3)
    assert c_t == pytest.approx(0.0154, rel=0.01)
    assert c_q == pytest.approx(0.00243, rel=0.01)
    b = ROTOR.thrust_factor(c_t)
    d = ROTOR.torque_factor(c_q)
    assert b == pytest.approx(3.13e-5, rel=0.03)
    assert d == pytest.approx(7.5e-7, rel=0.03)
    assert VEHICLE.thrust_coefficient == b and VEHICLE.drag_coefficient == d


def test_hover_inflow_closed_form():
    """Hover: 2 lambda^2 = A - B lambda has the closed-form root the solver must find."""
    sa = ROTOR.solidity * ROTOR.lift_slope
    a = sa * (ROTOR.pitch_root / 6.0 - ROTOR.twist / 8.0)
    b = sa / 4.0
    root = (-b + math.sqrt(b * b + 8.0 * a)) / 4.0
    assert hover_coefficients(ROTOR)[2] == pytest.approx(root, rel=1e-13)


@pytest.mark.parametrize('advance', [0.0, 0.02, 0.05, 0.1, 0.2])
@pytest.mark.parametrize('climb', [0.0, 0.005, 0.02, 0.05])
def test_inflow_satisfies_momentum_theory(advance, climb):
    """The returned inflow makes BET thrust and momentum theory agree (residual ~0)."""
    c_t, c_q, inflow = solve_inflow(ROTOR, advance, climb)
    assert c_t > 0.0
    assert (c_t, c_q) == blade_element_coefficients(ROTOR, advance, inflow)
    assert abs(momentum_residual(advance, climb, inflow)) < 1e-14


def test_thrust_coefficient_decreases_with_climb():
    """C_T falls strictly as the climb ratio grows, and the inflow grows."""
    climbs = [0.0, 0.005, 0.01, 0.02, 0.04, 0.06, 0.08]
    results = [solve_inflow(ROTOR, 0.0, c) for c in climbs]
    thrusts = [r[0] for r in results]
    inflows = [r[2] for r in results]
    assert all(a > b for a, b in zip(thrusts, thrusts[1:]))
    assert all(a < b for a, b in zip(inflows, inflows[1:]))


def test_windmill_clamps_thrust_to_zero():
    """A climb faster than the blade can push gives zero (not negative) thrust."""
    c_t, _, inflow = solve_inflow(ROTOR, 0.0, 0.5)
    assert c_t == 0.0 and inflow == 0.5


def test_rotor_factors_at_rest_equal_hover_and_below_min_tip_speed():
    """rotor_factors in still air equals the hover b, d, also for a stopped rotor."""
    hover = (VEHICLE.thrust_coefficient, VEHICLE.drag_coefficient)
    assert rotor_factors(ROTOR, 225.0, 0.0, 0.0) == pytest.approx(hover, rel=1e-14)
    assert rotor_factors(ROTOR, 0.0, 3.0, 1.0) == hover
    climbing_b, _ = rotor_factors(ROTOR, 225.0, 0.0, 2.0)
    assert climbing_b < hover[0]


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 450.0))
def test_steady_voltage_and_speed_are_inverses(speed):
    """steady_speed(steady_voltage(w)) == w and propeller_acceleration is zero there."""
    voltage = MOTOR.steady_voltage(speed, DRAG)
    assert voltage >= 0.0
    assert MOTOR.steady_speed(voltage, DRAG) == pytest.approx(speed, rel=1e-11, abs=1e-9)
    scale = MOTOR.torque_constant / MOTOR.resistance * max(voltage, 1.0) / (
        MOTOR.gear_ratio * MOTOR.reflected_inertia)
    assert abs(MOTOR.propeller_acceleration(voltage, speed, DRAG)) < 1e-12 * scale


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 11.1))
def test_steady_speed_then_voltage(voltage):
    """steady_voltage(steady_speed(u)) == u."""
    speed = MOTOR.steady_speed(voltage, DRAG)
    assert speed > 0.0
    assert MOTOR.steady_voltage(speed, DRAG) == pytest.approx(voltage, rel=1e-11)


def test_steady_speed_of_non_positive_voltage_is_zero():
    """No reverse drive: zero or negative voltage gives zero speed."""
    assert MOTOR.steady_speed(0.0, DRAG) == 0.0
    assert MOTOR.steady_speed(-1.0, DRAG) == 0.0


def test_propeller_acceleration_sign():
    """Above the steady voltage the propeller speeds up, below it slows down."""
    speed = VEHICLE.hover_rotor_speed
    voltage = MOTOR.steady_voltage(speed, DRAG)
    assert MOTOR.propeller_acceleration(voltage + 0.1, speed, DRAG) > 0.0
    assert MOTOR.propeller_acceleration(voltage - 0.1, speed, DRAG) < 0.0


@pytest.mark.parametrize('speed', [150.0, 225.0, 300.0])
def test_time_constant_matches_step_response(speed):
    """A small voltage step reaches 63.2 % of its speed change after time_constant."""
    start_voltage = MOTOR.steady_voltage(speed, DRAG)
    end_speed = speed * 1.002
    end_voltage = MOTOR.steady_voltage(end_speed, DRAG)
    tau = MOTOR.time_constant(speed, DRAG)
    assert 0.03 < tau < 0.15

    def derivative(x, voltage):
        return [MOTOR.propeller_acceleration(voltage, x[0], DRAG)]

    step = tau / 2000.0
    state, time, previous = [speed], 0.0, speed
    target = speed + (1.0 - math.exp(-1.0)) * (end_speed - speed)
    while state[0] < target:
        previous = state[0]
        state = rk4_step(derivative, state, step, end_voltage)
        time += step
        assert time < 5.0 * tau
    crossing = time - step * (state[0] - target) / (state[0] - previous)
    # A 0.2 % step keeps the quadratic drag's nonlinearity below 0.1 % of tau.
    assert crossing == pytest.approx(tau, rel=2e-3)
    assert start_voltage < end_voltage
