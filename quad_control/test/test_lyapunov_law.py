"""Direct Lyapunov law (quad_control.laws.lyapunov): proof model, full plant, step response."""

import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from quad_control.laws.lyapunov import DEFAULT_GAINS, LyapunovLaw
from quad_control.measured_state import AttitudeState, state_from_imu
from quad_control.mixer import Mixer
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.simulation import Simulation

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
#: Gains with a well-damped yaw (b3 k3 / 2 = 0.77 like roll and pitch). With the paper's
#: k3 = 0.5 the yaw loop e'' + (k3/Izz) e' + e = 0 is overdamped (zeta = 19) and its slow
#: pole is at -0.026 1/s: a 38 s time constant, too slow to show convergence in a test.
YAW_DAMPED_GAINS = (0.05, 0.05, 0.02)
RUNS = 100
STEP = 1e-3
#: Rotor angular momentum along body z [N m s] used on the proof model: gyroscopic
#: terms must cancel from dV/dt, so they are kept (Jr times a 100 rad/s residual).
ROTOR_MOMENTUM = VEHICLE.rotor_inertia * 100.0


def random_cases(seed, count=RUNS):
    """Draw initial attitudes (roll, pitch within +-60 deg, any yaw), rates and references."""
    rng = np.random.default_rng(seed)
    limit = math.radians(60.0)
    angles = np.column_stack([rng.uniform(-limit, limit, count),
                              rng.uniform(-limit, limit, count),
                              rng.uniform(-math.pi, math.pi, count)])
    rates = rng.uniform(-1.0, 1.0, (count, 3))
    references = np.column_stack([rng.uniform(-0.3, 0.3, count), rng.uniform(-0.3, 0.3, count),
                                  rng.uniform(-math.pi, math.pi, count)])
    return np.hstack([angles, rates]), references


class VectorisedLaw:
    """
    Mirror LyapunovLaw in numpy for many runs at once (checked against it in the tests).

    States are (N, 6) arrays of (roll, pitch, yaw, p, q, r), references (N, 3).
    """

    def __init__(self, law, references):
        self.kx, self.ky, self.kz = law.stiffness
        self.stiffness = np.array(law.stiffness)
        self.damping = np.array(law.damping)
        self.references = references
        self.ref_roll, self.ref_pitch, self.ref_yaw = references.T

    def errors(self, x):
        """Angle errors with the yaw error wrapped to [-pi, pi)."""
        e = x[:, :3] - self.references
        e[:, 2] = (e[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        return e

    def torques(self, x):
        """Return tau = -W(eta)^T K e - D w as a (N, 3) array."""
        return np.stack(self.torque_components(x.T), axis=1)

    def torque_components(self, rows, trig=None):
        """
        Return the three torque components from the six state rows.

        ``trig``: (sin roll, cos roll, cos pitch, tan pitch) if the caller has them already.
        """
        phi, theta, psi, p, q, r = rows
        gx = self.kx * (phi - self.ref_roll)
        gy = self.ky * (theta - self.ref_pitch)
        gz = self.kz * ((psi - self.ref_yaw + math.pi) % (2.0 * math.pi) - math.pi)
        if trig is None:
            trig = np.sin(phi), np.cos(phi), np.cos(theta), np.tan(theta)
        sr, cr, cp, tp = trig
        dx, dy, dz = self.damping
        return (-gx - dx * p,
                -(sr * tp * gx + cr * gy + sr / cp * gz) - dy * q,
                -(cr * tp * gx - sr * gy + cr / cp * gz) - dz * r)

    def lyapunov(self, x):
        """V = 1/2 w^T I w + 1/2 e^T K e per run."""
        e = self.errors(x)
        w = x[:, 3:6]
        # kx (p^2 + e_roll^2) + ky (...) + kz (...), summed in that order per run
        return 0.5 * (self.stiffness * (w ** 2 + e ** 2)).sum(axis=1)


def rigid_body_derivative(inertia, law):
    """Proof model: exact ZYX kinematics, I w' = tau - w x (I w + h_r), instant actuators."""
    ixx, iyy, izz = inertia
    hz = ROTOR_MOMENTUM

    def derivative(x):
        # The same operations as one call per term would do, the trigonometry computed once
        # for the law and the kinematics, rows written into one (6, N) array, returned as
        # its (N, 6) view (the next call's x.T is then contiguous rows).
        rows = x.T
        phi, theta, _, p, q, r = rows
        sr, cr = np.sin(phi), np.cos(phi)
        cp, tp = np.cos(theta), np.tan(theta)
        tx, ty, tz = law.torque_components(rows, (sr, cr, cp, tp))
        lift = q * sr + r * cr
        mx, my, mz = ixx * p, iyy * q, izz * r + hz        # I w + h_r
        out = np.empty((6, len(p)))
        out[0] = p + lift * tp
        out[1] = q * cr - r * sr
        out[2] = lift / cp
        out[3] = (tx - (q * mz - r * my)) / ixx
        out[4] = (ty - (r * mx - p * mz)) / iyy
        out[5] = (tz - (p * my - q * mx)) / izz
        return out.T
    return derivative


def rk4(derivative, x, h):
    """One classic RK4 step for a batch of states."""
    k1 = derivative(x)
    k2 = derivative(x + 0.5 * h * k1)
    k3 = derivative(x + 0.5 * h * k2)
    k4 = derivative(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)


def as_state(row, time=0.0):
    """Build an AttitudeState from a (roll, pitch, yaw, p, q, r) row."""
    return AttitudeState(time, *(float(v) for v in row))


def as_reference(row):
    """Build an AttitudeReference from a (roll, pitch, yaw) row."""
    return AttitudeReference(*(float(v) for v in row))


def check_against_law(law, vector_law, x, references):
    """Check that the numpy mirror equals LyapunovLaw (torques, V, dV/dt) on every run."""
    torques = vector_law.torques(x)
    values = vector_law.lyapunov(x)
    for row, reference, tau, value in zip(x, references, torques, values):
        state, ref = as_state(row), as_reference(reference)
        assert np.allclose(law.torques(state, ref), tau, rtol=1e-12, atol=1e-15)
        assert sum(law.lyapunov(state, ref)) == pytest.approx(value, rel=1e-12, abs=1e-18)
        rate = law.lyapunov_rate(state, ref, law.torques(state, ref))
        k1, k2, k3 = law.gains
        arm = VEHICLE.arm_length
        expected = -(arm * k1 * row[3] ** 2 + arm * k2 * row[4] ** 2 + k3 * row[5] ** 2)
        assert rate == pytest.approx(expected, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize('gains, duration', [(DEFAULT_GAINS, 10.0), (YAW_DAMPED_GAINS, 20.0)],
                         ids=['paper_gains', 'yaw_damped_gains'])
def test_lyapunov_decreases_on_the_proof_model(gains, duration):
    """100 random runs: V never increases, dV/dt is the law's, finite differences agree."""
    law = LyapunovLaw(VEHICLE, gains)
    x, references = random_cases(7)
    vector_law = VectorisedLaw(law, references)
    derivative = rigid_body_derivative(law.stiffness, vector_law)
    values = vector_law.lyapunov(x)
    initial_values = values.copy()
    worst_increase = -np.inf
    worst_fd = 0.0
    max_pitch = 0.0
    steps = round(duration / STEP)
    for k in range(steps):
        # Here x is the state after k steps and values = V(x).
        phase = k % 1000
        if phase == 0:
            check_against_law(law, vector_law, x, references)
        if phase == 998:
            before = values
        if phase == 999:
            centre = x
        if phase == 0 and k > 0:
            # Central difference of V over two steps against the law's dV/dt at the centre.
            rates = np.array([law.lyapunov_rate(as_state(row), as_reference(ref),
                                                law.torques(as_state(row), as_reference(ref)))
                              for row, ref in zip(centre, references)])
            assert np.allclose(rates, -(centre[:, 3:6] ** 2 * vector_law.damping).sum(axis=1),
                               rtol=1e-9, atol=1e-15)
            finite = (values - before) / (2.0 * STEP)
            scale = np.maximum(np.abs(rates), 1e-6)
            worst_fd = max(worst_fd, float(np.max(np.abs(finite - rates) / scale)))
        x = rk4(derivative, x, STEP)
        new_values = vector_law.lyapunov(x)
        worst_increase = max(worst_increase, float(np.max((new_values - values) / values)))
        values = new_values
        max_pitch = max(max_pitch, float(np.abs(x[:, 1]).max()))
    errors = np.abs(vector_law.errors(x))
    print(f'\nproof model {gains}: worst relative step change of V {worst_increase:.2e}, '
          f'worst finite-difference mismatch {worst_fd:.1e}, max |pitch| '
          f'{math.degrees(max_pitch):.1f} deg, final max |e| roll/pitch '
          f'{errors[:, :2].max():.1e}, yaw {errors[:, 2].max():.1e}, V_end/V_0 max '
          f'{np.max(values / initial_values):.1e}')
    # The runs stay off the Euler singularity (measured max 83.3 deg with the paper gains,
    # 69.7 deg with the yaw-damped ones: W(eta)^T grows like 1/cos(pitch) there).
    assert max_pitch < math.radians(85.0)
    # V is non-increasing at every step (allowing rounding, 1e-12 relative); measured: every
    # step decreases V, the smallest decrease being 4e-6 (relative) per step.
    assert worst_increase <= 1e-12
    # dV/dt of the law matches the central difference of V: O(h^2) error, measured 2e-5.
    assert worst_fd < 1e-4
    if gains == YAW_DAMPED_GAINS:
        # Every run converges (measured after 20 s: |e| <= 6e-4 rad, V/V0 <= 1.2e-7).
        assert errors.max() < 2e-3
        assert np.abs(x[:, 3:6]).max() < 2e-3
        assert np.max(values / initial_values) < 1e-5
    else:
        # Paper gains: the overdamped yaw (38 s time constant) holds roll and pitch back
        # through W(eta)^T, so after 10 s V has only fallen to <= 0.48 V0 (measured).
        assert np.max(values / initial_values) < 0.6


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.2, 1.2), min_size=6, max_size=6),
       st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       st.lists(st.floats(0.001, 2.0), min_size=3, max_size=3))
def test_lyapunov_rate_is_minus_damping(state_values, reference_angles, gains):
    """lyapunov_rate(state, ref, law torque) = -(l k1 p^2 + l k2 q^2 + k3 r^2) <= 0."""
    law = LyapunovLaw(VEHICLE, gains)
    state = AttitudeState(0.0, *state_values)
    reference = AttitudeReference(*reference_angles)
    rate = law.lyapunov_rate(state, reference, law.torques(state, reference))
    k1, k2, k3 = gains
    arm = VEHICLE.arm_length
    expected = -(arm * k1 * state.p ** 2 + arm * k2 * state.q ** 2 + k3 * state.r ** 2)
    assert rate == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert rate <= 1e-12


def test_small_angle_law_is_the_papers():
    """Near zero attitude the law is U1 = -(1/b1) e - k1 p, U2 likewise, U3 = (1/b3) e + k3 r."""
    law = LyapunovLaw(VEHICLE)
    k1, k2, k3 = law.gains
    arm = VEHICLE.arm_length
    b1 = arm / VEHICLE.inertia_xx
    b2 = arm / VEHICLE.inertia_yy
    b3 = 1.0 / VEHICLE.inertia_zz
    state = AttitudeState(0.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.1)
    reference = AttitudeReference(0.01, -0.02, 0.015)
    tau = law.torques(state, reference)
    u1, u2, u3 = tau[0] / arm, tau[1] / arm, -tau[2]
    assert u1 == pytest.approx(-(1.0 / b1) * (0.0 - 0.01) - k1 * 0.3, rel=1e-12)
    assert u2 == pytest.approx(-(1.0 / b2) * (0.0 + 0.02) - k2 * -0.2, rel=1e-12)
    assert u3 == pytest.approx((1.0 / b3) * (0.0 - 0.015) + k3 * 0.1, rel=1e-12)


@pytest.mark.parametrize('r', [0.3, -0.5, 2.0])
def test_printed_yaw_law_is_anti_damping(r):
    """The paper's printed U3 = (1/b3) e - k3 r makes dV/dt = +k3 r^2 > 0 at e = 0."""
    law = LyapunovLaw(VEHICLE)
    k3 = law.gains[2]
    b3 = 1.0 / VEHICLE.inertia_zz
    state = AttitudeState(0.0, 0.0, 0.0, 0.4, 0.0, 0.0, r)
    reference = AttitudeReference(yaw=0.4)          # e_psi = 0
    printed_u3 = (1.0 / b3) * 0.0 - k3 * r
    printed = law.lyapunov_rate(state, reference, (0.0, 0.0, -printed_u3))
    assert printed == pytest.approx(k3 * r * r, rel=1e-12)
    assert printed > 0.0
    corrected = law.lyapunov_rate(state, reference, law.torques(state, reference))
    assert corrected == pytest.approx(-k3 * r * r, rel=1e-12)


def test_yaw_error_is_wrapped():
    """A yaw error of 350 deg acts as -10 deg: restoring torque toward the short way."""
    law = LyapunovLaw(VEHICLE)
    state = AttitudeState(0.0, 0.0, 0.0, math.radians(175.0), 0.0, 0.0, 0.0)
    reference = AttitudeReference(yaw=math.radians(-175.0))
    assert law.errors(state, reference)[2] == pytest.approx(math.radians(-10.0))
    assert law.torques(state, reference)[2] > 0.0


@pytest.mark.parametrize('gains', [(0.05, 0.05), (0.05, 0.0, 0.5), (0.05, -1.0, 0.5),
                                   (0.05, float('nan'), 0.5), (0.05, float('inf'), 0.5)])
def test_bad_gains_rejected(gains):
    """Gains must be three finite positive numbers."""
    with pytest.raises(ValueError, match='gains'):
        LyapunovLaw(VEHICLE, gains)


def run_full_plant(gains, initial, reference, duration, control_period=0.01):
    """Run Simulation + Mixer + motor lag with the Lyapunov law; V and states per update."""
    angles, rates = tuple(float(v) for v in initial[:3]), tuple(float(v) for v in initial[3:])
    simulation = Simulation(VEHICLE, 'attitude', initial_attitude=angles, initial_rates=rates)
    law = LyapunovLaw(VEHICLE, gains)
    mixer = Mixer(VEHICLE)
    per_control = simulation.steps_for(control_period)
    weight = VEHICLE.mass * VEHICLE.gravity
    times, values, states, saturated = [], [], [], 0
    for _ in range(round(duration / control_period)):
        snapshot = simulation.snapshot()
        state = state_from_imu(snapshot.time_ns, snapshot.orientation,
                               snapshot.angular_velocity)
        tau = law.torques(state, reference)
        thrust = weight / max(math.cos(state.roll) * math.cos(state.pitch), math.cos(1.2))
        mixed = mixer.mix(thrust, tau[0] / VEHICLE.arm_length, tau[1] / VEHICLE.arm_length,
                          -tau[2])
        saturated += mixed.saturated
        times.append(snapshot.time)
        values.append(sum(law.lyapunov(state, reference)))
        states.append(state.angles + state.rates)
        simulation.advance_steps(mixed.voltages, per_control)
    return np.array(times), np.array(values), np.array(states), saturated


@pytest.mark.parametrize('gains', [DEFAULT_GAINS, YAW_DAMPED_GAINS],
                         ids=['paper_gains', 'yaw_damped_gains'])
def test_full_plant_measures_positive_dv_and_converges(gains):
    """Full plant (mixer, motor lag, 100 Hz): measure where dV/dt > 0; assert convergence only."""
    cases, references = random_cases(7)
    law = LyapunovLaw(VEHICLE, gains)
    print(f'\nfull plant, gains {gains}:')
    for case, reference_row in zip(cases[:4], references[:4]):
        reference = as_reference(reference_row)
        times, values, states, saturated = run_full_plant(gains, case, reference, 15.0)
        rate = np.diff(values) / np.diff(times)
        positive = rate > 0.0
        worst = rate.max() if positive.any() else 0.0
        print(f'  V0 {values[0]:.2e} J, V/V0 at 15 s {values[-1] / values[0]:.1e}: dV/dt > 0 '
              f'in {100 * positive.mean():.2f} % of steps, max +{worst:.1e} W '
              f'({100 * worst / -rate.min():.1f} % of max |dV/dt|), saturated steps '
              f'{saturated}')
        final = states[-1]
        errors = np.abs(np.array(law.errors(as_state(final), reference)))
        if gains == YAW_DAMPED_GAINS:
            # Measured: |e|, |w| <= 7e-5 and V/V0 <= 1.2e-9 after 15 s.
            assert errors.max() < 1e-3 and np.abs(final[3:6]).max() < 1e-3
            assert values[-1] < 1e-6 * values[0]
        else:
            # Paper gains: slow (38 s yaw time constant), measured V/V0 <= 0.36 after 15 s.
            assert values[-1] < 0.5 * values[0]


def step_metrics(times, response, target):
    """Overshoot (fraction) and 2 % settling time of a step response from 0 to target."""
    overshoot = (response.max() - target) / target
    outside = np.nonzero(np.abs(response - target) > 0.02 * abs(target))[0]
    settling = times[outside[-1] + 1] if len(outside) else times[0]
    return overshoot, settling


def test_roll_step_matches_closed_form():
    """20 deg roll step, full plant: overshoot and 2 % settling as phi'' + b1 k1 phi' + phi = 0."""
    target = math.radians(20.0)
    k1 = DEFAULT_GAINS[0]
    b1 = VEHICLE.arm_length / VEHICLE.inertia_xx
    zeta = b1 * k1 / 2.0
    omega_d = math.sqrt(1.0 - zeta * zeta)
    closed_overshoot = math.exp(-math.pi * zeta / omega_d)
    grid = np.arange(0.0, 15.0, 1e-4)
    closed = 1.0 - np.exp(-zeta * grid) * (np.cos(omega_d * grid)
                                           + zeta / omega_d * np.sin(omega_d * grid))
    closed_overshoot_grid, closed_settling = step_metrics(grid, closed, 1.0)
    assert closed_overshoot_grid == pytest.approx(closed_overshoot, abs=1e-8)
    # The same linear loop with a first-order motor lag (tau at hover) and 100 Hz hold.
    tau_motor = VEHICLE.motor.time_constant(VEHICLE.hover_rotor_speed, VEHICLE.drag_coefficient)
    h = 1e-4
    angle = rate = acceleration = command = 0.0
    lagged = np.empty(len(grid))
    for k in range(len(grid)):
        lagged[k] = angle
        if k % 100 == 0:
            command = -(angle - 1.0) - 2.0 * zeta * rate
        acceleration += h * (command - acceleration) / tau_motor
        rate += h * acceleration
        angle += h * rate
    lagged_overshoot, lagged_settling = step_metrics(grid, lagged, 1.0)

    times, _, states, saturated = run_full_plant(DEFAULT_GAINS, np.zeros(6),
                                                 AttitudeReference(roll=target), 12.0)
    overshoot, settling = step_metrics(times, states[:, 0], target)
    print(f'\nroll step 20 deg: zeta {zeta:.3f}; closed form overshoot '
          f'{100 * closed_overshoot:.2f} %, settling {closed_settling:.2f} s; with motor lag '
          f'{tau_motor * 1e3:.1f} ms: {100 * lagged_overshoot:.2f} %, {lagged_settling:.2f} s; '
          f'full plant {100 * overshoot:.2f} %, {settling:.2f} s')
    assert saturated == 0
    assert np.abs(states[:, 1:3]).max() < 1e-6       # a pure roll manoeuvre
    assert 0.02 < closed_overshoot < 0.03 and 5.0 < closed_settling < 6.0
    # The plant differs from the closed form only by the motor lag and the 100 Hz hold
    # (measured: 2.16 % vs 2.35 %, 5.15 s vs 5.54 s). The 2 % settling time is sensitive
    # because the overshoot peak is barely above the 2 % band, hence the wide 0.6 s bound.
    assert overshoot == pytest.approx(closed_overshoot, abs=0.005)
    assert settling == pytest.approx(closed_settling, abs=0.6)
    # Against the lagged linear model the agreement is much tighter (measured 0.02 pp, 0.04 s).
    assert overshoot == pytest.approx(lagged_overshoot, abs=0.001)
    assert settling == pytest.approx(lagged_settling, abs=0.15)
