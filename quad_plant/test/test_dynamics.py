"""Rigid body, rotor model, RK4 and the Simulation loop (quad_plant.dynamics, .simulation)."""

import dataclasses
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from quad_msgs_util.attitude_math import (normalized_quaternion, quaternion_from_euler,
                                          rotation_matrix, rotation_matrix_from_quaternion)
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.dynamics import body_torques, LAYOUTS, make_derivative
from quad_plant.integrator import rk4_step
from quad_plant.simulation import Simulation
from scipy.integrate import solve_ivp

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
TABULATED = dataclasses.replace(VEHICLE, thrust_model='tabulated')
NO_DISTURBANCE = (0.0, 0.0, 0.0)


def inertia(vehicle):
    """Diagonal inertia matrix."""
    return np.diag([vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz])


def manoeuvre_voltages(vehicle, x, t):
    """
    Deterministic PD-like voltage command: steps in roll, pitch and yaw setpoints.

    ``x`` holds (roll, pitch, yaw, p, q, r) first. Self-contained (no controller package) so
    that the plant tests do not depend on quad_control. Returns four voltages, held for 0.1 s
    by the callers.
    """
    target = (math.radians(20.0) * (1 if t % 4.0 < 2.0 else -1),
              math.radians(-15.0) if t > 3.0 else 0.0,
              math.radians(30.0) if t > 5.0 else 0.0)
    stiffness = (vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz)
    damping = (0.0115, 0.0115, 0.02)
    tau = [-k * (x[i] - target[i]) - c * x[3 + i]
           for i, (k, c) in enumerate(zip(stiffness, damping))]
    b, d, arm = vehicle.thrust_coefficient, vehicle.drag_coefficient, vehicle.arm_length
    thrust = vehicle.mass * vehicle.gravity / (math.cos(x[0]) * math.cos(x[1]))
    u1, u2, u3 = tau[0] / arm, tau[1] / arm, -tau[2]
    s13, s24 = 0.5 * (thrust / b + u3 / d), 0.5 * (thrust / b - u3 / d)
    squares = (0.5 * (s13 - u2 / b), 0.5 * (s24 - u1 / b), 0.5 * (s13 + u2 / b),
               0.5 * (s24 + u1 / b))
    return tuple(vehicle.motor.steady_voltage(math.sqrt(max(s, 0.0)), d) for s in squares)


def outputs(simulation):
    """Snapshot as the Euler-model state vector (angles, rates, rotors, position, velocity)."""
    snap = simulation.snapshot()
    row = [snap.roll, snap.pitch, snap.yaw, *snap.angular_velocity, *snap.rotor_speeds]
    if simulation.free_flight:
        row += [*snap.position, *snap.velocity]
    return row


def reference_solution(derivative, x0, voltages, b, d, segment, rtol):
    """Integrate the same derivative with DOP853, restarting at every voltage change."""
    y = np.array(x0, dtype=float)
    out = [y]
    for k, held in enumerate(voltages):
        solution = solve_ivp(lambda _t, s, held=held: derivative(s, held, b, d, NO_DISTURBANCE),
                             (k * segment, (k + 1) * segment), y, method='DOP853',
                             rtol=rtol, atol=rtol)
        assert solution.success
        y = solution.y[:, -1]
        out.append(y)
    return np.array(out)


def rk4_run(derivative, x0, voltages, b, d, segment, step):
    """Fixed-step RK4 over the same segments; states at the segment ends."""
    per = round(segment / step)
    x = list(x0)
    out = [x]
    for held in voltages:
        for _ in range(per):
            x = rk4_step(derivative, x, step, held, b, d, NO_DISTURBANCE)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize('mode', ['attitude', 'free_flight'])
@pytest.mark.parametrize('model', ['euler', 'quaternion'])
def test_rk4_matches_dop853(model, mode):
    """
    Simulation (RK4, 1 ms) of either attitude model agrees with DOP853 over 10 s.

    The reference integrates the Euler-angle equations (an independent formulation for the
    quaternion model) with rtol 1e-13, restarting at every voltage change; the run stays
    away from pitch +-90 degrees, where the reference itself is singular.
    """
    free_flight = mode == 'free_flight'
    simulation = Simulation(TABULATED, mode, initial_attitude=(0.1, -0.05, 0.2),
                            initial_rates=(0.3, -0.2, 0.1), attitude_model=model)
    derivative = make_derivative(TABULATED, free_flight)
    x0 = outputs(simulation)
    voltages, states = [], [x0]
    for k in range(100):
        held = manoeuvre_voltages(TABULATED, states[-1], 0.1 * k)
        voltages.append(held)
        simulation.advance(held, 0.1)
        states.append(outputs(simulation))
    rk4 = np.array(states)
    assert np.ptp(np.array(voltages)) > 0.3      # the voltages really vary
    assert np.abs(rk4[:, 0]).max() > math.radians(15.0)  # and the vehicle really moves
    b, d = TABULATED.thrust_coefficient, TABULATED.drag_coefficient
    reference = reference_solution(derivative, x0, voltages, b, d, 0.1, 1e-13)
    error = np.abs(rk4 - reference).max(axis=0)
    print(f'\n{model} {mode} |RK4 - DOP853|: angles {error[:3].max():.2e} rad, rates '
          f'{error[3:6].max():.2e} rad/s, rotors {error[6:10].max():.2e} rad/s')
    # Measured (both models, both modes): angles 1.6-1.9e-12 rad, rates 8.3e-12 rad/s,
    # rotors 7.3e-10 rad/s; free flight position 2.8e-10 m. Bounds ~5x the measurement.
    assert error[:3].max() < 1e-11
    assert error[3:6].max() < 5e-11
    assert error[6:10].max() < 5e-9
    if free_flight:
        assert np.abs(rk4[:, 10:13]).max() > 0.5     # it really flies somewhere
        assert error[10:13].max() < 2e-9
        assert error[13:16].max() < 5e-10
    if model == 'euler' and not free_flight:
        # RK4 really is 4th order: against the tight reference, halving the step cuts the
        # error ~16x (measured 7.7e-10 -> 4.7e-11 rad/s on the rotors).
        half = rk4_run(derivative, x0, voltages, b, d, 0.1, 5e-4)
        coarse_error = np.abs(rk4[:, 6:10] - reference[:, 6:10]).max()
        fine_error = np.abs(half[:, 6:10] - reference[:, 6:10]).max()
        assert 10.0 < coarse_error / fine_error < 24.0


def test_euler_model_is_the_first_release_model():
    """attitude_model euler steps exactly the Euler derivative with plain RK4 (bit for bit)."""
    simulation = Simulation(TABULATED, 'free_flight', initial_attitude=(0.1, -0.05, 0.2),
                            initial_rates=(0.3, -0.2, 0.1), attitude_model='euler')
    derivative = make_derivative(TABULATED, True)
    x = list(simulation.state)
    b, d = TABULATED.thrust_coefficient, TABULATED.drag_coefficient
    held = manoeuvre_voltages(TABULATED, x, 0.0)
    simulation.advance_steps(held, 200)
    for _ in range(200):
        x = rk4_step(derivative, x, 1e-3, held, b, d, NO_DISTURBANCE)
    assert simulation.state == x


def torque_free_errors(vehicle, step, duration=10.0, model='euler'):
    """
    Max relative drift of kinetic energy and world angular momentum, rotors stopped.

    Euler model: a tumble that stays away from pitch +-90 degrees. Quaternion model: a
    tumble that passes through pitch +-90 degrees (where the Euler model cannot go);
    returns also the largest |sin(pitch)| met.
    """
    derivative = make_derivative(vehicle, False, model)
    inertia_matrix = inertia(vehicle)
    if model == 'euler':
        x = [0.2, -0.1, 0.3, 0.5, 0.4, 2.0, 0.0, 0.0, 0.0, 0.0]
    else:
        x = [*quaternion_from_euler(0.01, -0.1, 0.3), 0.1, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    rates = LAYOUTS[model].rates

    def invariants(state):
        w = np.array(state[rates])
        rotation = (rotation_matrix(*state[:3]) if model == 'euler'
                    else rotation_matrix_from_quaternion(*state[:4]))
        return 0.5 * w @ inertia_matrix @ w, np.array(rotation) @ (inertia_matrix @ w), \
            abs(rotation[2][0])

    energy0, momentum0, _ = invariants(x)
    energy_error = momentum_error = steepest = 0.0
    for k in range(round(duration / step)):
        x = rk4_step(derivative, x, step, (0.0,) * 4, vehicle.thrust_coefficient,
                     vehicle.drag_coefficient, NO_DISTURBANCE)
        if model == 'quaternion':
            x[:4] = normalized_quaternion(*x[:4])
        if k % 10 == 9:
            energy, momentum, sin_pitch = invariants(x)
            steepest = max(steepest, sin_pitch)
            energy_error = max(energy_error, abs(energy - energy0) / energy0)
            momentum_error = max(momentum_error,
                                 np.linalg.norm(momentum - momentum0) / np.linalg.norm(momentum0))
    assert x[LAYOUTS[model].rotors] == [0.0] * 4
    return energy_error, momentum_error, steepest


TRIAXIAL = dataclasses.replace(VEHICLE, inertia_xx=5e-3, inertia_yy=8e-3)


@pytest.mark.parametrize('model', ['euler', 'quaternion'])
@pytest.mark.parametrize('vehicle', [VEHICLE, TRIAXIAL], ids=['os4', 'triaxial'])
def test_torque_free_rotation_conserves_energy_and_momentum(vehicle, model):
    """Rotors stopped: kinetic energy and R I w are conserved over 10 s at 1 ms."""
    energy_error, momentum_error, steepest = torque_free_errors(vehicle, 1e-3, model=model)
    print(f'\ntorque-free {model} {vehicle.inertia_xx}: energy {energy_error:.1e}, '
          f'momentum {momentum_error:.1e}, max |sin pitch| {steepest:.6f}')
    # Measured: energy 1e-14 (rounding), momentum 2.3e-13 (triaxial) / 3.9e-13 (os4) with the
    # Euler model; the quaternion model tumbles through pitch +-90 degrees (3 rad/s about y).
    assert energy_error < 1e-11
    assert momentum_error < 1e-11
    if model == 'quaternion':
        assert steepest > math.sin(math.radians(88.0))


@pytest.mark.parametrize('model', ['euler', 'quaternion'])
def test_torque_free_momentum_error_is_fourth_order(model):
    """Halving the step cuts the angular momentum drift ~16x (RK4, not a lower order)."""
    _, coarse, _ = torque_free_errors(TRIAXIAL, 2e-3, 5.0, model)
    _, fine, _ = torque_free_errors(TRIAXIAL, 1e-3, 5.0, model)
    assert coarse / fine > 10.0


def test_quaternion_model_takes_any_initial_attitude():
    """120 deg pitch and upside down are accepted; the outputs are the same rotation."""
    for attitude in ((0.0, math.radians(120.0), 0.0), (math.pi, 0.0, 0.0),
                     (0.3, math.radians(-95.0), -2.0)):
        simulation = Simulation(VEHICLE, initial_attitude=attitude)
        snapshot = simulation.snapshot()
        expected = np.array(rotation_matrix(*attitude))
        assert np.allclose(rotation_matrix(snapshot.roll, snapshot.pitch, snapshot.yaw),
                           expected, atol=1e-12)
        assert np.allclose(simulation.rotation(), expected, atol=1e-12)
        assert snapshot.orientation == quaternion_from_euler(*attitude)
        # Test stand: the accelerometer reads R^T (0, 0, g).
        assert np.allclose(snapshot.specific_force, expected.T @ [0.0, 0.0, VEHICLE.gravity],
                           atol=1e-12)
    snapshot = Simulation(VEHICLE, initial_attitude=(0.0, math.radians(120.0), 0.0)).snapshot()
    assert (snapshot.roll, snapshot.pitch, snapshot.yaw) == pytest.approx(
        (math.pi, math.radians(60.0), math.pi), abs=1e-12)
    with pytest.raises(ValueError, match='attitude_model'):
        Simulation(VEHICLE, attitude_model='matrix')


def test_tabulated_hover_speed():
    """With the tabulated model the hover speed is sqrt(m g / 4 b) = 225.7 rad/s."""
    assert TABULATED.hover_rotor_speed == pytest.approx(225.678, abs=1e-3)


@pytest.mark.parametrize('vehicle', [TABULATED, VEHICLE], ids=['tabulated', 'bemt'])
@pytest.mark.parametrize('mode', ['attitude', 'free_flight'])
def test_hover_holds(vehicle, mode):
    """Started at hover with the hover voltage, attitude and altitude drift < 1e-9 over 5 s."""
    simulation = Simulation(vehicle, mode, initial_position=(1.0, 2.0, 3.0))
    hover = vehicle.hover_rotor_speed
    assert simulation.snapshot().rotor_speeds == (hover,) * 4
    voltage = vehicle.motor.steady_voltage(hover, vehicle.drag_coefficient)
    assert simulation.hover_voltage == pytest.approx(voltage, rel=1e-15)
    simulation.advance((simulation.hover_voltage,) * 4, 5.0)
    snapshot = simulation.snapshot()
    assert snapshot.time == pytest.approx(5.0, abs=1e-12)
    if mode == 'free_flight':
        assert abs(snapshot.position[2] - 3.0) < 1e-9, f'altitude drift {snapshot.position}'
        assert max(abs(v) for v in snapshot.velocity) < 1e-9
        assert snapshot.position[:2] == (1.0, 2.0)
        # The plant must use the thrust model the vehicle file selects.
        assert snapshot.thrust_coefficient == pytest.approx(vehicle.thrust_coefficient,
                                                            rel=1e-12)
    assert max(abs(a) for a in snapshot.angular_velocity) < 1e-9
    assert max(abs(a) for a in (snapshot.roll, snapshot.pitch, snapshot.yaw)) < 1e-9
    assert max(abs(w - hover) for w in snapshot.rotor_speeds) < 1e-9 * hover


@pytest.mark.parametrize('roll, pitch, yaw', [(10.0, 0.0, 0.0), (-10.0, 0.0, 0.0),
                                              (0.0, 10.0, 0.0), (10.0, 0.0, 30.0)])
def test_tilted_free_flight_accelerates_along_the_thrust(roll, pitch, yaw):
    """Held tilted with thrust cos(tilt) = m g: horizontal g tan(tilt), vertical ~0."""
    vehicle = TABULATED
    roll, pitch, yaw = (math.radians(a) for a in (roll, pitch, yaw))
    b, d = vehicle.thrust_coefficient, vehicle.drag_coefficient
    tilt = math.cos(roll) * math.cos(pitch)
    speed = math.sqrt(vehicle.mass * vehicle.gravity / (4.0 * b * tilt))
    voltage = vehicle.motor.steady_voltage(speed, d)
    derivative = make_derivative(vehicle, True)
    x = [roll, pitch, yaw, 0.0, 0.0, 0.0] + [speed] * 4 + [0.0] * 6
    g = vehicle.gravity
    # Thrust direction R e3: ENU, positive roll about +x tilts body +z toward -y world,
    # positive pitch (nose down) tilts it toward +x.
    direction = np.array(rotation_matrix(roll, pitch, yaw))[:, 2]
    expected = g / tilt * direction - np.array([0.0, 0.0, g])
    if pitch == 0.0 and yaw == 0.0:
        assert expected[1] == pytest.approx(-math.copysign(g * math.tan(abs(roll)), roll))
    if roll == 0.0:
        assert expected[0] == pytest.approx(g * math.tan(pitch))
    assert abs(expected[2]) < 1e-12
    rates = derivative(x, (voltage,) * 4, b, d, NO_DISTURBANCE)
    assert np.allclose(rates[13:16], expected, atol=1e-12)
    assert np.allclose(rates[:10], 0.0, atol=1e-9)
    duration = 0.5
    for _ in range(500):
        x = rk4_step(derivative, x, 1e-3, (voltage,) * 4, b, d, NO_DISTURBANCE)
    assert np.allclose(x[13:16], expected * duration, atol=1e-9)
    assert np.allclose(x[10:13], 0.5 * expected * duration ** 2, atol=1e-9)
    assert np.allclose(x[:3], (roll, pitch, yaw), atol=1e-12)
    horizontal = math.hypot(*x[13:15]) / duration
    assert horizontal == pytest.approx(g * math.tan(math.acos(tilt)), rel=1e-9)


def independent_derivative(vehicle, x, voltages, b, d):
    """Body-rate and rotor derivatives from I^-1 (tau - w x (I w + h_r)), written in numpy."""
    motor = vehicle.motor
    speeds = np.array(x[6:10])
    spin = np.array([1.0, -1.0, 1.0, -1.0])   # rotors 1, 3 spin +z, rotors 2, 4 spin -z
    clipped = np.clip(voltages, motor.voltage_min, motor.voltage_max)
    r = motor.gear_ratio
    motor_torque = motor.torque_constant / motor.resistance * (
        clipped - motor.back_emf_constant * r * speeds)
    load = d * speeds ** 2 / (motor.gearbox_efficiency * r)
    rotor_acceleration = (motor_torque - load) / (r * motor.reflected_inertia)
    arm = vehicle.arm_length
    positions = np.array([[arm, 0, 0], [0, -arm, 0], [-arm, 0, 0], [0, arm, 0]])
    forces = np.outer(b * speeds ** 2, [0.0, 0.0, 1.0])
    tau = np.cross(positions, forces).sum(axis=0)
    tau[2] += -(spin * d * speeds ** 2).sum()                      # drag reacts on the body
    tau[2] += -(spin * vehicle.rotor_inertia * rotor_acceleration).sum()  # spin-up reaction
    w = np.array(x[3:6])
    h_r = vehicle.rotor_inertia * (spin * speeds).sum() * np.array([0.0, 0.0, 1.0])
    inertia_matrix = inertia(vehicle)
    body = np.linalg.solve(inertia_matrix, tau - np.cross(w, inertia_matrix @ w + h_r))
    return body, rotor_acceleration, h_r


def test_gyroscopic_sign():
    """Residual Omega > 0 with a pitch rate gives the roll acceleration of -w x h_r."""
    vehicle = VEHICLE
    b, d = vehicle.thrust_coefficient, vehicle.drag_coefficient
    speeds = [200.0, 260.0, 200.0, 240.0]           # Omega = w2 + w4 - w1 - w3 = 100
    x = [0.1, 0.05, 0.3, 0.0, 0.5, 0.0] + speeds
    voltages = [vehicle.motor.steady_voltage(w, d) for w in speeds]
    rates = make_derivative(vehicle, False)(x, voltages, b, d, NO_DISTURBANCE)
    body, _, h_r = independent_derivative(vehicle, x, voltages, b, d)
    assert h_r[2] == pytest.approx(-vehicle.rotor_inertia * 100.0)
    gyro = -np.cross(x[3:6], h_r)
    assert gyro[0] > 0.0          # -(q hz) with hz = -Jr Omega < 0 and q > 0
    tau_x = vehicle.arm_length * b * (speeds[3] ** 2 - speeds[1] ** 2)
    roll_from_gyro = rates[3] - tau_x / vehicle.inertia_xx
    assert roll_from_gyro == pytest.approx(gyro[0] / vehicle.inertia_xx, rel=1e-12)
    assert roll_from_gyro > 0.0
    assert np.allclose(rates[3:6], body, rtol=1e-12, atol=1e-12)
    # Flip the residual: the sign follows.
    x_flipped = [0.1, 0.05, 0.3, 0.0, 0.5, 0.0] + [260.0, 200.0, 240.0, 200.0]
    flipped = make_derivative(vehicle, False)(x_flipped, voltages, b, d, NO_DISTURBANCE)
    assert flipped[3] - vehicle.arm_length * b * (200.0 ** 2 - 200.0 ** 2) / vehicle.inertia_xx < 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
       st.lists(st.floats(0.0, 400.0), min_size=4, max_size=4),
       st.lists(st.floats(-2.0, 13.0), min_size=4, max_size=4))
def test_derivative_matches_independent_vector_form(angles_rates, speeds, voltages):
    """Body-rate and rotor derivatives equal the numpy vector Euler equation everywhere."""
    angles_rates[1] = max(min(angles_rates[1], 1.4), -1.4)
    x = angles_rates + speeds
    b, d = VEHICLE.thrust_coefficient, VEHICLE.drag_coefficient
    rates = make_derivative(VEHICLE, False)(x, voltages, b, d, NO_DISTURBANCE)
    body, rotors, _ = independent_derivative(VEHICLE, x, np.array(voltages), b, d)
    assert np.allclose(rates[3:6], body, rtol=1e-10, atol=1e-9)
    assert np.allclose(rates[6:10], rotors, rtol=1e-12, atol=1e-8)
    motor = VEHICLE.motor
    for w, u, rate in zip(speeds, voltages, rates[6:10]):
        clipped = min(max(u, motor.voltage_min), motor.voltage_max)
        assert rate == pytest.approx(motor.propeller_acceleration(clipped, w, d), rel=1e-12,
                                     abs=1e-9)


def test_euler_kinematics():
    """Angle rates are the ZYX kinematics of the body rates."""
    phi, theta = 0.4, -0.3
    p, q, r = 0.2, -0.7, 1.1
    x = [phi, theta, 0.5, p, q, r] + [0.0] * 4
    rates = make_derivative(VEHICLE, False)(x, (0.0,) * 4, 3e-5, 7e-7, NO_DISTURBANCE)
    assert rates[0] == pytest.approx(p + (q * math.sin(phi) + r * math.cos(phi))
                                     * math.tan(theta))
    assert rates[1] == pytest.approx(q * math.cos(phi) - r * math.sin(phi))
    assert rates[2] == pytest.approx((q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta))


def test_torque_signs_follow_the_architecture():
    """Left rotor faster -> +roll, rear faster -> +pitch (nose down), CCW pair faster -> -yaw."""
    b, d = 3e-5, 7e-7
    base = [200.0] * 4
    for index, expected in ((3, (1, 0, 1)), (1, (-1, 0, 1)), (2, (0, 1, -1)), (0, (0, -1, -1))):
        speeds = list(base)
        speeds[index] = 210.0
        tau = body_torques(VEHICLE, speeds, b, d)
        for value, sign in zip(tau, expected):
            assert np.sign(value) == sign, (index, tau)


def test_simulation_validation_and_clamping():
    """Simulation rejects bad inputs and clamps voltages and rotor speeds."""
    with pytest.raises(ValueError, match='mode'):
        Simulation(VEHICLE, 'flying')
    with pytest.raises(ValueError, match='physics_step'):
        Simulation(VEHICLE, physics_step=0.0)
    with pytest.raises(ValueError, match='pitch'):
        Simulation(VEHICLE, initial_attitude=(0.0, math.radians(89.5), 0.0),
                   attitude_model='euler')
    Simulation(VEHICLE, initial_attitude=(0.0, math.radians(89.5), 0.0))  # quaternion: fine
    simulation = Simulation(VEHICLE)
    with pytest.raises(ValueError, match='multiple'):
        simulation.advance((6.0,) * 4, 0.0015)
    with pytest.raises(ValueError, match='voltages'):
        simulation.advance((6.0, 6.0, float('nan'), 6.0), 0.001)
    simulation.advance((50.0, -5.0, 6.0, 6.0), 0.01)
    assert simulation.snapshot().voltages == (VEHICLE.motor.voltage_max,
                                              VEHICLE.motor.voltage_min, 6.0, 6.0)
    simulation.advance((0.0,) * 4, 2.0)
    assert all(w >= 0.0 for w in simulation.snapshot().rotor_speeds)
    assert simulation.steps == 2010
