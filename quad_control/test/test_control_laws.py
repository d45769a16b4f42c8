"""
The laws beyond the paper's (quad_control.laws): PID, LQR and geometric, against closed forms.

* LQR: gains and closed-loop poles of the Riccati solution equal the double integrator's
  closed form; V = x'Px obeys the closed-loop Lyapunov equation.
* PID: the cascaded P -> PI loop on J theta'' = tau follows the exact step response of its
  third-order closed loop (error first order in the control period); the derivative filter
  is the discrete first-order low-pass exactly; the anti-windup freezes the integrator in
  the direction the mixer cuts.
* Geometric: on the rigid body its error function converges exponentially at (at least)
  the rate Lee et al.'s Lyapunov function gives, matches the small-angle closed form, and on
  the full plant settles a 60 deg roll and a 150 deg yaw step and recovers from 120 deg pitch
  and from upside down to within 2 deg of level in 5 s with Psi never increasing.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from quad_control.attitude_controller import AttitudeController
from quad_control.laws.geometric import attitude_errors, GeometricLaw
from quad_control.laws.lqr import LqrLaw
from quad_control.laws.parameters import AXES
from quad_control.laws.pid import PidLaw
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference, ReferenceGenerator
from quad_control.simulation.closed_loop import run_closed_loop
from quad_msgs_util.attitude_math import (euler_from_quaternion, normalized_quaternion,
                                          quaternion_from_euler, rotation_matrix)
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.simulation import Simulation
from scipy.integrate import solve_ivp
from scipy.linalg import expm

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
INERTIA = (VEHICLE.inertia_xx, VEHICLE.inertia_yy, VEHICLE.inertia_zz)
LEVEL = AttitudeReference()


def state_of(time, angles, rates=(0.0, 0.0, 0.0)):
    """Build an AttitudeState with its quaternion, as state_from_imu does."""
    quaternion = quaternion_from_euler(*angles)
    return AttitudeState(time, *euler_from_quaternion(*quaternion), *rates, quaternion)


# -- LQR -------------------------------------------------------------------------------------
@pytest.mark.parametrize('weights', [None, {'lqr.roll_q_angle': 4.0, 'lqr.pitch_q_rate': 0.0,
                                            'lqr.yaw_r_torque': 50.0}])
def test_lqr_gains_and_poles_are_the_double_integrator_closed_form(weights):
    """K = (sqrt(qa/r), sqrt((qr + 2 J sqrt(qa r))/r)); poles = roots of s^2 + kr/J s + ka/J."""
    law = LqrLaw(VEHICLE, weights)
    expected_poles = []
    for i, axis in enumerate(AXES):
        qa = law.parameters[f'lqr.{axis}_q_angle']
        qr = law.parameters[f'lqr.{axis}_q_rate']
        r = law.parameters[f'lqr.{axis}_r_torque']
        j = INERTIA[i]
        k_angle = math.sqrt(qa / r)
        k_rate = math.sqrt((qr + 2.0 * j * math.sqrt(qa * r)) / r)
        assert law.gains[i] == pytest.approx((k_angle, k_rate), rel=1e-9)
        expected_poles += list(np.roots([1.0, k_rate / j, k_angle / j]))
    assert np.allclose(np.sort_complex(law.closed_loop_poles),
                       np.sort_complex(np.array(expected_poles)), rtol=1e-8)
    assert all(pole.real < 0.0 for pole in law.closed_loop_poles)
    # The model decouples by axis: P and K have no cross-axis terms.
    mask = np.zeros((6, 6), dtype=bool)
    for i in range(3):
        mask[np.ix_([i, i + 3], [i, i + 3])] = True
    assert np.abs(law.p[~mask]).max() <= 1e-12 * np.abs(law.p).max()
    closed = law.a - law.b @ law.k
    q = np.diag([law.parameters[f'lqr.{a}_q_angle'] for a in AXES]
                + [law.parameters[f'lqr.{a}_q_rate'] for a in AXES])
    r = np.diag([law.parameters[f'lqr.{a}_r_torque'] for a in AXES])
    # V = x'Px along the linear closed loop: dV/dt = -x'(Q + K'RK)x.
    lyapunov_equation = closed.T @ law.p + law.p @ closed + q + law.k.T @ r @ law.k
    assert np.abs(lyapunov_equation).max() <= 1e-9 * np.abs(q + law.k.T @ r @ law.k).max()


def test_lqr_law_torque_and_v_are_k_and_p():
    """Torque is -K x and the per-axis V terms sum to x'Px (x: errors, yaw wrapped)."""
    law = LqrLaw(VEHICLE)
    state = AttitudeState(0.0, 0.2, -0.1, 3.0, 0.4, -0.3, 0.2)
    reference = AttitudeReference(0.05, 0.02, -3.0, 0.1, 0.0, 0.05)
    x = np.array([0.15, -0.12, 3.0 + 3.0 - 2.0 * math.pi, 0.3, -0.3, 0.15])
    assert np.allclose(law.torques(state, reference), -law.k @ x, rtol=1e-12, atol=1e-15)
    assert sum(law.lyapunov(state, reference)) == pytest.approx(x @ law.p @ x, rel=1e-12)


def test_lqr_recomputes_on_change_and_keeps_everything_on_a_bad_value():
    """A new weight moves the gains as the closed form says; a bad one changes nothing."""
    law = LqrLaw(VEHICLE)
    before = law.gains
    law.set_parameters({'lqr.roll_r_torque': 800.0})          # 4x r: k_angle halves
    assert law.gains[0][0] == pytest.approx(before[0][0] / 2.0, rel=1e-9)
    assert np.allclose(law.gains[1:], before[1:], rtol=1e-12)
    changed = law.gains
    for bad in ({'lqr.roll_r_torque': -1.0}, {'lqr.roll_q_angle': float('nan')},
                {'lqr.pitch_q_rate': 1.0, 'lqr.nope': 2.0}, {'lqr.yaw_q_angle': True}):
        with pytest.raises(ValueError, match='lqr.'):
            law.set_parameters(bad)
        assert law.gains == changed


# -- PID -------------------------------------------------------------------------------------
PI_GAINS = {'pid.roll_angle_p': 2.5, 'pid.roll_rate_p': 0.06, 'pid.roll_rate_i': 0.06,
            'pid.roll_rate_d': 0.0, 'pid.roll_max_rate': 50.0,
            'pid.roll_integrator_limit': 10.0, 'pid.roll_torque_limit': 10.0}


def pid_linear_step(dt, duration=4.0, target=0.2, gains=PI_GAINS, torque_limit=None,
                    anti_windup=True):
    """Run PidLaw on J theta'' = tau (roll), exact zero-order-hold integration; theta per step."""
    law = PidLaw(VEHICLE, gains)
    j = INERTIA[0]
    theta = omega = 0.0
    reference = AttitudeReference(target, 0.0, 0.0)
    out = []
    for k in range(round(duration / dt) + 1):
        out.append(theta)
        tau = law.torques(AttitudeState(k * dt, theta, 0.0, 0.0, omega, 0.0, 0.0), reference)[0]
        if torque_limit is not None:
            applied = max(-torque_limit, min(torque_limit, tau))
            sign = 0 if applied == tau else (1 if tau > applied else -1)
            law.observe_saturation((sign if anti_windup else 0, 0, 0))
            tau = applied
        theta += omega * dt + 0.5 * tau / j * dt * dt
        omega += tau / j * dt
    return np.array(out), law


def pi_closed_form(times, target=0.2, gains=PI_GAINS):
    """Exact step response of x = (theta, omega, I) of the continuous cascaded P -> PI loop."""
    j = INERTIA[0]
    ka, kr, ki = (gains[f'pid.roll_{n}'] for n in ('angle_p', 'rate_p', 'rate_i'))
    # theta' = omega, omega' = (kr (ka (r - theta) - omega) + I) / J,
    # I' = ki (ka (r - theta) - omega)
    a = np.array([[0.0, 1.0, 0.0], [-kr * ka / j, -kr / j, 1.0 / j], [-ki * ka, -ki, 0.0]])
    b = np.array([0.0, kr * ka / j, ki * ka]) * target
    inverse = np.linalg.inv(a)
    assert (-inverse @ b)[0] == pytest.approx(target, rel=1e-12)  # integral action: no offset
    # expm(a t) = V diag(exp(lambda t)) V^-1 (three distinct poles), vectorised over the
    # times; checked against scipy's expm at a few of them (one expm per sample took ~30 s).
    values, vectors = np.linalg.eig(a)
    left = (inverse @ vectors)[0]
    right = np.linalg.solve(vectors, b)
    times = np.asarray(times, dtype=float)
    response = (np.exp(np.outer(times, values)) @ (left * right)).real - (inverse @ b)[0]
    for t in times[:: max(1, len(times) // 7)]:
        assert (np.interp(t, times, response)
                == pytest.approx((inverse @ (expm(a * t) - np.eye(3)) @ b)[0], abs=1e-12))
    poles = np.linalg.eigvals(a)
    # The characteristic polynomial is J s^3 + kr s^2 + (kr ka + ki) s + ki ka.
    assert np.allclose(np.sort_complex(poles),
                       np.sort_complex(np.roots([j, kr, kr * ka + ki, ki * ka])), rtol=1e-9)
    return np.array(response)


def test_pid_linear_loop_step_is_the_closed_form():
    """Cascaded P -> PI on the rigid roll axis: the exact third-order step, error O(dt)."""
    errors = {}
    for dt in (2e-4, 1e-4):
        theta, law = pid_linear_step(dt)
        exact = pi_closed_form(np.arange(len(theta)) * dt)
        errors[dt] = np.abs(theta - exact).max()
    print(f'\nPID linear step vs closed form: max error {errors[2e-4]:.2e} rad at dt 0.2 ms, '
          f'{errors[1e-4]:.2e} rad at 0.1 ms')
    assert errors[1e-4] < 1e-3 * 0.2
    assert 1.7 < errors[2e-4] / errors[1e-4] < 2.3           # first order in dt
    assert law.lyapunov(state_of(0.0, (0.1, 0.0, 0.0)), LEVEL) == (0.0, 0.0, 0.0)
    assert law.lyapunov_layout == 'none'


def test_pid_derivative_is_on_the_measurement_through_the_discrete_low_pass():
    """Rate ramp a t: D_k = a (1 - (1 - alpha)^k), alpha = dt / (dt + 1/(2 pi fc)); no kick."""
    gains = {f'pid.{a}_{n}': 0.0 for a in AXES for n in ('angle_p', 'rate_p', 'rate_i')}
    gains.update({'pid.roll_rate_d': 0.01, 'pid.derivative_cutoff': 20.0})
    law = PidLaw(VEHICLE, gains)
    dt, slope = 0.002, 3.0
    alpha = dt / (dt + 1.0 / (2.0 * math.pi * 20.0))
    for k in range(50):
        reference = AttitudeReference(0.5 if k > 10 else 0.0)   # a setpoint step: no kick
        tau = law.torques(AttitudeState(k * dt, 0.0, 0.0, 0.0, slope * k * dt, 0.0, 0.0),
                          reference)
        expected = -0.01 * slope * (1.0 - (1.0 - alpha) ** k)
        assert tau[0] == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_pid_anti_windup_follows_the_mixer_saturation():
    """Frozen in the direction the mixer cuts, free in the other; clamps; less overshoot."""
    law = PidLaw(VEHICLE, {'pid.roll_rate_i': 1.0, 'pid.roll_integrator_limit': 0.05})
    reference = AttitudeReference(0.3)
    law.torques(AttitudeState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), reference)
    law.observe_saturation((1, 0, 0))                     # roll torque cut short
    law.torques(AttitudeState(0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), reference)
    assert law.integrators[0] == 0.0                      # error > 0 would push further: frozen
    law.torques(AttitudeState(0.02, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0), reference)
    assert law.integrators[0] < 0.0                       # error < 0 unwinds: integrates
    law.observe_saturation((0, 0, 0))
    for k in range(3, 400):
        law.torques(AttitudeState(0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), reference)
    assert law.integrators[0] == 0.05                     # clamped at integrator_limit
    law.reset()
    assert law.integrators == [0.0, 0.0, 0.0]
    # Closed loop with a torque limit the law does not know about (the mixer's).
    gains = dict(PI_GAINS, **{'pid.roll_rate_i': 0.3})
    frozen, _ = pid_linear_step(1e-3, 6.0, 1.0, gains, torque_limit=0.02)
    wound, _ = pid_linear_step(1e-3, 6.0, 1.0, gains, torque_limit=0.02, anti_windup=False)
    print(f'\nPID 1 rad step, torque cut at 0.02 N m: overshoot {100 * (frozen.max() - 1):.1f} % '
          f'with anti-windup, {100 * (wound.max() - 1):.1f} % without')
    assert frozen.max() - 1.0 < 0.5 * (wound.max() - 1.0)


def test_pid_output_and_rate_limits():
    """The rate setpoint is clamped to max_rate, the torque to torque_limit."""
    law = PidLaw(VEHICLE, {'pid.roll_max_rate': 1.0, 'pid.roll_torque_limit': 0.01})
    state = AttitudeState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert law.rate_setpoints(state, AttitudeReference(1.0))[0] == 1.0
    assert law.torques(state, AttitudeReference(1.0))[0] == 0.01
    assert law.torques(state, AttitudeReference(-1.0))[0] == 0.01  # same sample: unchanged


# -- geometric --------------------------------------------------------------------------------
def rigid_body_closed_loop(law, q0, w0, reference, duration, samples=601):
    """DOP853 of dq/dt = 1/2 q (x) (0, w), J w' = M - w x J w with the law's M."""
    jx, jy, jz = INERTIA

    def rhs(_t, y):
        x, yq, z, w, p, q, r = y
        state = AttitudeState(0.0, 0.0, 0.0, 0.0, p, q, r, (x, yq, z, w))
        mx, my, mz = law.torques(state, reference)
        return [0.5 * (w * p + yq * r - z * q), 0.5 * (w * q + z * p - x * r),
                0.5 * (w * r + x * q - yq * p), -0.5 * (x * p + yq * q + z * r),
                (mx - (jz - jy) * q * r) / jx, (my - (jx - jz) * r * p) / jy,
                (mz - (jy - jx) * p * q) / jz]

    times = np.linspace(0.0, duration, samples)
    solution = solve_ivp(rhs, (0.0, duration), [*q0, *w0], method='DOP853', t_eval=times,
                         rtol=1e-11, atol=1e-12)
    assert solution.success
    return times, solution.y.T


def test_geometric_error_function_converges_exponentially():
    """Lee's V = |e_W|^2/2 + k_R Psi + c e_R.e_W <= V(0) exp(-beta t) on the rigid body."""
    law = GeometricLaw(VEHICLE)
    k_r, k_w = law.k_r, law.k_omega
    c, psi_bound = 2.0, 1.6                           # errors up to 120 deg: Psi <= 1.5
    # V' <= -z'Wz, z = (|e_R|, |e_W|); z'M1z <= V <= z'M2z for Psi <= psi_bound (Lee 2010,
    # Prop. 1, with the inertia-normalised gains: e_W' = -k_R e_R - k_W e_W).
    w_matrix = np.array([[c * k_r, -c * k_w / 2.0], [-c * k_w / 2.0, k_w - c]])
    m1 = 0.5 * np.array([[k_r, -c], [-c, 1.0]])
    m2 = 0.5 * np.array([[2.0 * k_r / (2.0 - psi_bound), c], [c, 1.0]])
    assert min(np.linalg.eigvalsh(w_matrix)) > 0.0 and min(np.linalg.eigvalsh(m1)) > 0.0
    beta = min(np.linalg.eigvalsh(w_matrix)) / max(np.linalg.eigvalsh(m2))
    rng = np.random.default_rng(11)
    for _ in range(6):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0.3, math.radians(120.0))
        q0 = (*(axis * math.sin(angle / 2.0)), math.cos(angle / 2.0))
        w0 = rng.uniform(-1.0, 1.0, 3)
        reference = AttitudeReference(*rng.uniform(-0.5, 0.5, 3))
        times, y = rigid_body_closed_loop(law, q0, w0, reference, 3.0)
        desired = np.array(rotation_matrix(*reference.angles))
        values, psis = [], []
        for row in y:
            state = AttitudeState(0.0, 0.0, 0.0, 0.0, *row[4:7],
                                  normalized_quaternion(*row[:4]))
            psi, e_r, _ = attitude_errors(law.rotation(state), tuple(map(tuple, desired)))
            e_w = np.array(row[4:7])
            psis.append(psi)
            values.append(0.5 * e_w @ e_w + k_r * psi + c * np.dot(e_r, e_w))
        values = np.array(values)
        assert max(psis) < psi_bound
        bound = values[0] * np.exp(-beta * times)
        assert np.all(values <= bound * (1.0 + 1e-7) + 1e-12), (angle, w0)
        # Near the end the loop is linear: e_R decays with the slow pole s1 of
        # s^2 + k_W s + k_R, so Psi ~ |e_R|^2 / 2 decays at exactly 2 |s1|.
        slow = -max(np.roots([1.0, k_w, k_r]).real)
        tail = times >= 2.0
        slope = np.polyfit(times[tail], np.log(psis)[tail], 1)[0]
        assert slope == pytest.approx(-2.0 * slow, rel=0.02)
    print(f'\ngeometric: V <= V0 exp(-{beta:.3f} t) held on 6 rigid-body runs (k_R {k_r}, '
          f'k_W {k_w}, c {c}); Psi tail rate 2 |s1| = {2.0 * slow:.3f} 1/s')


def test_geometric_small_angle_matches_the_second_order_closed_form():
    """About one axis: theta'' + k_W theta' + k_R sin(theta) = 0; Psi = 1 - cos(theta)."""
    law = GeometricLaw(VEHICLE)
    k_r, k_w = law.k_r, law.k_omega
    theta0 = 1e-3
    times, y = rigid_body_closed_loop(law, quaternion_from_euler(theta0, 0.0, 0.0),
                                      (0.0, 0.0, 0.0), LEVEL, 2.0)
    s1, s2 = np.roots([1.0, k_w, k_r])                    # overdamped with the defaults
    theta = theta0 * (s2 * np.exp(s1 * times) - s1 * np.exp(s2 * times)) / (s2 - s1)
    psi = np.array([law.lyapunov(AttitudeState(0, 0, 0, 0, 0, 0, 0, tuple(row[:4])),
                                 LEVEL)[0] for row in y])
    expected = 1.0 - np.cos(theta)
    assert np.allclose(psi, expected, rtol=1e-5, atol=1e-20)
    # Large angle, same axis: the 3-D closed loop is exactly the pendulum-like scalar ODE.
    theta0 = 2.5
    times, y = rigid_body_closed_loop(law, quaternion_from_euler(theta0, 0.0, 0.0),
                                      (0.0, 0.0, 0.0), LEVEL, 2.0)
    scalar = solve_ivp(lambda _t, s: [s[1], -k_r * math.sin(s[0]) - k_w * s[1]], (0.0, 2.0),
                       [theta0, 0.0], method='DOP853', t_eval=times, rtol=1e-11, atol=1e-12)
    roll = np.array([euler_from_quaternion(*row[:4])[0] for row in y])
    assert np.allclose(roll, scalar.y[0], atol=1e-8)


def test_geometric_leaves_the_antipodal_equilibrium_lee_verbatim_does_not():
    """Upside down, level setpoint: e_R = 0; the floor turns it into a roll back, Lee does not."""
    upside_down = state_of(0.0, (math.pi, 0.0, 0.0))
    verbatim = GeometricLaw(VEHICLE, {'geometric.antipodal_floor': 0.0})
    assert np.abs(verbatim.torques(upside_down, LEVEL)).max() < 1e-15
    law = GeometricLaw(VEHICLE)
    torque = law.torques(upside_down, LEVEL)
    assert torque[0] == pytest.approx(-law.k_r * law.floor * INERTIA[0], rel=1e-9)
    assert abs(torque[1]) < 1e-15 and abs(torque[2]) < 1e-15
    assert law.lyapunov(upside_down, LEVEL)[0] == pytest.approx(2.0, abs=1e-15)
    # Near, not at, 180 degrees the floor keeps the sign of e_R (the shorter way round).
    near = state_of(0.0, (math.pi - 0.05, 0.0, 0.0))
    assert law.torques(near, LEVEL)[0] == pytest.approx(-law.k_r * law.floor * INERTIA[0])
    assert law.torques(state_of(0.0, (-math.pi + 0.05, 0.0, 0.0)), LEVEL)[0] > 0.0
    # Below 90 degrees of error it is Lee's law verbatim.
    tilted = state_of(0.0, (1.2, 0.3, -0.4), (0.2, -0.1, 0.3))
    assert law.torques(tilted, LEVEL) == verbatim.torques(tilted, LEVEL)


FULL_PLANT_CASES = {  # name: (initial attitude, setpoint, Psi must never increase)
    'roll_step_60deg': ((0.0, 0.0, 0.0), (math.radians(60.0), 0.0, 0.0), False),
    'yaw_step_150deg': ((0.0, 0.0, 0.0), (0.0, 0.0, math.radians(150.0)), False),
    'pitch_120deg': ((0.0, math.radians(120.0), 0.0), (0.0, 0.0, 0.0), True),
    'upside_down': ((math.pi, 0.0, 0.0), (0.0, 0.0, 0.0), True),
}


@pytest.mark.parametrize('case', list(FULL_PLANT_CASES))
def test_geometric_on_the_full_plant(case):
    """Motors, mixer, 500 Hz: within 2 deg of the setpoint in 5 s; recoveries: Psi monotone."""
    initial, setpoint, monotone = FULL_PLANT_CASES[case]
    simulation = Simulation(VEHICLE, 'attitude', initial_attitude=initial)
    controller = AttitudeController(VEHICLE, 'geometric')
    log = run_closed_loop(simulation, controller, ReferenceGenerator(setpoint), 5.0, 0.002)
    psi = np.array([o.lyapunov[0] for o in log.outputs])
    desired = np.array(rotation_matrix(*setpoint))
    errors = np.array([math.degrees(math.acos(min(1.0, (np.trace(desired.T @ np.array(
        rotation_matrix(p.roll, p.pitch, p.yaw))) - 1.0) / 2.0))) for p in log.plant])
    times = np.array([p.time for p in log.plant])
    outside = np.nonzero(errors > 2.0)[0]
    within = times[outside[-1] + 1]
    print(f'\ngeometric {case}: within 2 deg from {within:.3f} s, final error '
          f'{errors[-1]:.4f} deg, largest Psi increase {np.diff(psi).max():.1e}, '
          f'{sum(o.saturated for o in log.outputs)} saturated updates')
    # Measured: roll 60 deg 1.51 s, yaw 150 deg 2.38 s, pitch 120 deg 2.07 s, upside down 3.03 s.
    assert within < 4.0
    assert errors[-1] < 0.1
    assert all(o.lyapunov_layout == 'total' and o.lyapunov[1:] == (0.0, 0.0)
               for o in log.outputs)
    assert psi[0] == pytest.approx(1.0 - math.cos(math.radians(errors[0])), abs=1e-9)
    if monotone:
        assert np.diff(psi).max() <= 1e-12


def test_docs_tables_are_the_parameter_tables():
    """docs/CONTROLLERS.md shows each law's table exactly as the code defines it."""
    from quad_control.laws import geometric, lqr, pid
    from quad_control.laws.parameters import markdown_table
    text = (Path(__file__).resolve().parents[2] / 'docs' / 'CONTROLLERS.md').read_text()
    for module in (pid, lqr, geometric):
        assert markdown_table(module.PARAMETERS) in text, module.__name__


def test_geometric_from_random_attitudes_at_rest_never_increases_psi():
    """Six seeded attitudes (up to 176 deg of error), full plant: Psi monotone, level in 4 s."""
    rng = np.random.default_rng(3)
    for _ in range(6):
        angles = rng.uniform(-math.pi, math.pi, 3)
        angles[1] /= 2.0
        simulation = Simulation(VEHICLE, 'attitude', initial_attitude=tuple(angles))
        log = run_closed_loop(simulation, AttitudeController(VEHICLE, 'geometric'),
                              ReferenceGenerator((0.0, 0.0, 0.0)), 4.0, 0.002)
        psi = np.array([o.lyapunov[0] for o in log.outputs])
        assert np.diff(psi).max() <= 1e-12, np.degrees(angles)
        assert psi[-1] < 1.0 - math.cos(math.radians(2.0))


def test_geometric_rotation_from_euler_angles_when_no_quaternion():
    """A state without its quaternion gives the same torque (away from pitch 90 degrees)."""
    law = GeometricLaw(VEHICLE)
    reference = AttitudeReference(0.2, -0.1, 1.0, 0.1, 0.2, -0.3)
    with_quaternion = state_of(0.0, (0.4, -0.6, 2.5), (0.3, -0.2, 0.5))
    without = AttitudeState(0.0, *with_quaternion.angles, *with_quaternion.rates)
    assert np.allclose(law.torques(without, reference), law.torques(with_quaternion, reference),
                       rtol=1e-12, atol=1e-15)
    assert law.lyapunov(without, reference)[0] == pytest.approx(
        law.lyapunov(with_quaternion, reference)[0], rel=1e-12)
