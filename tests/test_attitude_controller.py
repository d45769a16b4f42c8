"""AttitudeController: law switching with cross-fade, thrust, mixing, monitoring."""

import math
from pathlib import Path

import numpy as np
import pytest
from quad_control.attitude_controller import AttitudeController
from quad_control.closed_loop import run_closed_loop
from quad_control.reference import AttitudeReference, ReferenceGenerator
from quad_control.state import AttitudeState, state_from_imu
from quad_plant.simulation import Simulation
from quad_plant.vehicle import load_vehicle

OS4 = Path(__file__).resolve().parents[1] / 'quad_plant' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
STEP_REFERENCE = AttitudeReference(math.radians(20.0), math.radians(-10.0), math.radians(15.0))
CONTROL_PERIOD = 0.01


def closed_loop_voltages(first, second, blend_time, switches=(1.0,), duration=2.0):
    """Run plant + controller at 100 Hz, switching law at the given times; voltages per update."""
    simulation = Simulation(VEHICLE, 'attitude')
    controller = AttitudeController(VEHICLE, first, blend_time=blend_time)
    per_control = simulation.steps_for(CONTROL_PERIOD)
    pending = list(switches)
    names = [second, first]
    voltages, times = [], []
    for _ in range(round(duration / CONTROL_PERIOD)):
        snapshot = simulation.snapshot()
        state = state_from_imu(snapshot.time_ns, snapshot.orientation,
                               snapshot.angular_velocity)
        if pending and state.time >= pending[0] - 1e-9:
            pending.pop(0)
            controller.switch(names[0], state.time)
            names.reverse()
        output = controller.update(state, STEP_REFERENCE)
        voltages.append(output.voltages)
        times.append(state.time)
        simulation.advance_steps(output.voltages, per_control)
    return np.array(times), np.array(voltages)


def max_jump(times, voltages, start, stop):
    """Largest change of any voltage between consecutive updates with start <= t < stop."""
    jumps = np.abs(np.diff(voltages, axis=0)).max(axis=1)
    window = (times[1:] >= start) & (times[1:] < stop)
    return jumps[window].max()


def test_unknown_law_rejected():
    """An unknown law name is a ValueError listing the laws, at start and at switch."""
    with pytest.raises(ValueError, match='lyapunov, fuzzy'):
        AttitudeController(VEHICLE, 'pid')
    controller = AttitudeController(VEHICLE)
    with pytest.raises(ValueError, match="'Fuzzy'"):
        controller.switch('Fuzzy', 0.0)
    assert controller.law_name == 'lyapunov'


@pytest.mark.parametrize('blend', [-0.1, float('nan'), float('inf')])
def test_bad_blend_time_rejected(blend):
    """blend_time must be finite and >= 0."""
    with pytest.raises(ValueError, match='blend_time'):
        AttitudeController(VEHICLE, blend_time=blend)


def test_blend_interpolates_the_two_laws_torques():
    """During the blend the torque is old + f (new - old), f = elapsed / blend_time."""
    controller = AttitudeController(VEHICLE, 'lyapunov', blend_time=0.2)
    lyapunov, fuzzy = controller.laws['lyapunov'], controller.laws['fuzzy']
    controller.update(AttitudeState(0.99, 0.1, -0.05, 0.2, 0.3, -0.2, 0.1), STEP_REFERENCE)
    controller.switch('fuzzy', 1.0)
    controller.switch('fuzzy', 1.05)          # same law: no restart
    for elapsed in (0.0, 0.05, 0.1, 0.15, 0.1999, 0.2, 0.3):
        state = AttitudeState(1.0 + elapsed, 0.1, -0.05, 0.2, 0.3, -0.2, 0.1)
        out = controller.update(state, STEP_REFERENCE)
        old = lyapunov.torques(state, STEP_REFERENCE)
        new = fuzzy.torques(state, STEP_REFERENCE)
        fraction = min(elapsed / 0.2, 1.0)
        expected = [o + fraction * (n - o) for o, n in zip(old, new)]
        assert out.law == 'fuzzy'
        assert out.torque == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert out.torque == fuzzy.torques(state, STEP_REFERENCE)
    assert np.linalg.norm(np.subtract(old, new)) > 1e-3      # the laws really differ here


def test_zero_blend_switches_instantly():
    """blend_time 0 switches on the next update."""
    controller = AttitudeController(VEHICLE, 'lyapunov', blend_time=0.0)
    controller.switch('fuzzy', 1.0)
    state = AttitudeState(1.0, 0.1, -0.05, 0.2, 0.3, -0.2, 0.1)
    assert controller.update(state, STEP_REFERENCE).torque == controller.laws['fuzzy'].torques(
        state, STEP_REFERENCE)


def test_cross_fade_keeps_voltage_jumps_small():
    """Closed loop: fuzzy -> lyapunov with a 0.2 s blend jumps far less than an instant switch."""
    times, instant = closed_loop_voltages('fuzzy', 'lyapunov', 0.0)
    instant_jump = max_jump(times, instant, 0.95, 1.5)
    _, blended = closed_loop_voltages('fuzzy', 'lyapunov', 0.2)
    blended_jump = max_jump(times, blended, 0.95, 1.5)
    print(f'\nfuzzy -> lyapunov at rest, 20 deg step pending: max voltage jump per update '
          f'{instant_jump:.4f} V instant, {blended_jump:.4f} V with a 0.2 s blend')
    # Measured: 0.092 V instant, 0.0046 V blended (20 steps of 1/20 of the difference).
    assert instant_jump > 0.05
    assert blended_jump < 0.15 * instant_jump


def test_switching_back_during_a_blend_does_not_jump():
    """Toggling back mid-blend continues from the blended torque instead of jumping."""
    times, single = closed_loop_voltages('fuzzy', 'lyapunov', 0.2)
    normal = max_jump(times, single, 0.95, 1.5)
    _, toggled = closed_loop_voltages('fuzzy', 'lyapunov', 0.2, switches=(1.0, 1.1))
    at_toggle = max_jump(times, toggled, 1.05, 1.5)
    print(f'\nmax voltage jump: normal blend {normal:.4f} V, toggled back mid-blend '
          f'{at_toggle:.4f} V')
    assert at_toggle < 2.0 * normal


def test_output_is_consistent():
    """Inputs are (tau_x / l, tau_y / l, -tau_z); voltages are the mixer's for thrust, inputs."""
    controller = AttitudeController(VEHICLE)
    state = AttitudeState(0.0, 0.3, -0.2, 0.1, 0.2, -0.1, 0.05)
    out = controller.update(state, STEP_REFERENCE)
    arm = VEHICLE.arm_length
    assert out.inputs == pytest.approx((out.torque[0] / arm, out.torque[1] / arm,
                                        -out.torque[2]), rel=1e-15)
    mixed = controller.mixer.mix(out.thrust, *out.inputs)
    assert out.voltages == mixed.voltages and out.rotor_speeds == mixed.rotor_speeds
    weight = VEHICLE.mass * VEHICLE.gravity
    assert out.thrust == pytest.approx(weight / (math.cos(0.3) * math.cos(0.2)), rel=1e-15)
    assert out.lyapunov == controller.laws['lyapunov'].lyapunov(state, STEP_REFERENCE)


def test_tilt_compensation_is_capped_and_optional():
    """Thrust is m g / (cos roll cos pitch), capped at max_tilt_compensation; off gives m g."""
    weight = VEHICLE.mass * VEHICLE.gravity
    steep = AttitudeState(0.0, 1.3, 0.3, 0.0, 0.0, 0.0, 0.0)
    assert AttitudeController(VEHICLE).thrust(steep) == pytest.approx(weight / math.cos(1.2))
    assert AttitudeController(VEHICLE, tilt_compensation=False).thrust(steep) == weight


def test_lyapunov_rate_is_the_finite_difference():
    """Lyapunov rate is (V_k - V_k-1) / dt per axis; zero at the first update and after switch."""
    controller = AttitudeController(VEHICLE)
    first = controller.update(AttitudeState(0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0), STEP_REFERENCE)
    assert first.lyapunov_rate == (0.0, 0.0, 0.0)
    second = controller.update(AttitudeState(0.01, 0.12, 0.01, 0.0, 0.1, 0.0, 0.0),
                               STEP_REFERENCE)
    expected = [(b - a) / 0.01 for a, b in zip(first.lyapunov, second.lyapunov)]
    assert second.lyapunov_rate == pytest.approx(expected, rel=1e-9)
    controller.switch('fuzzy', 0.02)
    after = controller.update(AttitudeState(0.02, 0.12, 0.01, 0.0, 0.1, 0.0, 0.0),
                              STEP_REFERENCE)
    assert after.lyapunov_rate == (0.0, 0.0, 0.0)


def test_closed_loop_roll_step_with_the_controller():
    """run_closed_loop + AttitudeController: the 20 deg roll step of the closed-form check."""
    simulation = Simulation(VEHICLE, 'attitude')
    controller = AttitudeController(VEHICLE, 'lyapunov')
    target = math.radians(20.0)
    log = run_closed_loop(simulation, controller, ReferenceGenerator((target, 0.0, 0.0)), 12.0,
                          CONTROL_PERIOD)
    times = np.array([p.time for p in log.plant])
    roll = np.array([p.roll for p in log.plant])
    overshoot = (roll.max() - target) / target
    settling = times[np.nonzero(np.abs(roll - target) > 0.02 * target)[0][-1] + 1]
    print(f'\nrun_closed_loop roll step: overshoot {100 * overshoot:.2f} %, '
          f'settling {settling:.2f} s')
    # Same numbers as tests/test_lyapunov_law.py (2.16 %, 5.15 s): the controller adds nothing
    # but the law, the tilt-compensated thrust and the mixer.
    assert overshoot == pytest.approx(0.0216, abs=0.0005)
    assert settling == pytest.approx(5.15, abs=0.05)
    assert not any(o.saturated for o in log.outputs)
    assert all(o.law == 'lyapunov' for o in log.outputs)
