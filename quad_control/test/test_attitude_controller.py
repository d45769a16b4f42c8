"""AttitudeController: law switching with cross-fade, thrust, mixing, monitoring."""

import math
from pathlib import Path

import numpy as np
import pytest
from quad_control.attitude_controller import (AttitudeController, LAWS, LYAPUNOV_LAYOUTS,
                                              parameter_specs)
from quad_control.measured_state import AttitudeState, state_from_imu
from quad_control.reference import AttitudeReference, ReferenceGenerator
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import scenario_from_mapping, ScenarioError
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.simulation import Simulation

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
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
    with pytest.raises(ValueError, match='lyapunov, fuzzy, pid, lqr, geometric'):
        AttitudeController(VEHICLE, 'mpc')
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
    # Same numbers as quad_control/test/test_lyapunov_law.py (2.16 %, 5.15 s): the controller adds
    # nothing
    # but the law, the tilt-compensated thrust and the mixer.
    assert overshoot == pytest.approx(0.0216, abs=0.0005)
    assert settling == pytest.approx(5.15, abs=0.05)
    assert not any(o.saturated for o in log.outputs)
    assert all(o.law == 'lyapunov' for o in log.outputs)


@pytest.mark.parametrize('law', LAWS)
def test_every_law_is_selectable_and_says_what_its_v_is(law):
    """Each law name gives finite torques and voltages, and a documented V layout."""
    controller = AttitudeController(VEHICLE, law)
    state = AttitudeState(0.0, 0.3, -0.2, 0.1, 0.2, -0.1, 0.05)
    out = controller.update(state, STEP_REFERENCE)
    assert out.law == law
    numbers = out.torque + out.voltages + out.lyapunov + out.lyapunov_rate
    assert all(math.isfinite(v) for v in numbers)
    expected = {'pid': 'none', 'geometric': 'total'}.get(law, 'per_axis')
    assert out.lyapunov_layout == expected and expected in LYAPUNOV_LAYOUTS
    if law == 'pid':
        assert out.lyapunov == (0.0, 0.0, 0.0)
    else:
        assert sum(out.lyapunov) > 0.0


def test_parameter_tables_are_complete_and_valid():
    """Unique prefixed names, defaults inside their ranges, every entry documented."""
    specs = parameter_specs()
    names = [spec.name for spec in specs]
    assert len(names) == len(set(names)) == 22 + 9 + 3
    for spec in specs:
        assert spec.name.split('.')[0] in ('pid', 'lqr', 'geometric')
        assert spec.check(spec.default) == spec.default
        assert spec.minimum <= spec.default <= spec.maximum
        assert spec.description and spec.type is float
    controller = AttitudeController(VEHICLE)
    assert controller.law_parameters() == {spec.name: spec.default for spec in specs}


def test_law_parameters_are_all_or_nothing():
    """A bad value anywhere in one call changes nothing; a good call changes only its names."""
    controller = AttitudeController(VEHICLE, 'lqr', law_parameters={'pid.roll_rate_p': 0.1})
    assert controller.law_parameters()['pid.roll_rate_p'] == 0.1
    before = controller.law_parameters()
    gains = controller.laws['lqr'].gains
    for bad in ({'lqr.roll_r_torque': 100.0, 'pid.roll_rate_p': -1.0},
                {'geometric.k_r': 30.0, 'mpc.horizon': 3.0}, {'k1': 0.1},
                {'geometric.k_omega': 'fast'}):
        with pytest.raises(ValueError):
            controller.set_law_parameters(bad)
        assert controller.law_parameters() == before
        assert controller.laws['lqr'].gains == gains
    controller.set_law_parameters({'lqr.roll_r_torque': 50.0, 'geometric.k_r': 30.0})
    assert controller.laws['lqr'].gains[0][0] == pytest.approx(2.0 * gains[0][0])
    assert controller.laws['geometric'].k_r == 30.0
    with pytest.raises(ValueError, match='pid.nope'):
        AttitudeController(VEHICLE, law_parameters={'pid.nope': 1.0})


def test_switching_to_pid_starts_it_afresh_and_cross_fades():
    """A switch to PID zeroes its integrators; its torque blends like any law's."""
    controller = AttitudeController(VEHICLE, 'pid', blend_time=0.2)
    pid = controller.laws['pid']
    for k in range(50):
        controller.update(AttitudeState(0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                          STEP_REFERENCE)
    assert pid.integrators[0] > 0.0
    controller.switch('geometric', 0.5)
    controller.update(AttitudeState(0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), STEP_REFERENCE)
    controller.switch('pid', 0.6)              # back mid-blend: PID was live, keeps its state
    assert pid.integrators[0] > 0.0
    controller.switch('lqr', 2.0)
    controller.update(AttitudeState(2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), STEP_REFERENCE)
    controller.update(AttitudeState(2.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), STEP_REFERENCE)
    controller.switch('pid', 3.0)              # a new switch to PID: fresh integrators
    assert pid.integrators == [0.0, 0.0, 0.0]
    state = AttitudeState(3.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    lqr_torque = controller.laws['lqr'].torques(state, STEP_REFERENCE)
    out = controller.update(state, STEP_REFERENCE)
    pid_torque = pid._last_torques  # noqa: SLF001 - the torque PID computed for this state
    expected = [o + 0.5 * (n - o) for o, n in zip(lqr_torque, pid_torque)]
    assert out.torque == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_axis_saturation_is_in_body_torque_signs():
    """Yaw torque is -U3: a yaw torque cut short reads +1 in torque terms (the mixer's -1)."""
    controller = AttitudeController(VEHICLE, 'lyapunov', gains=(0.05, 0.05, 50.0))
    state = AttitudeState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0)   # big yaw rate: tau_z >> 0
    out = controller.update(state, AttitudeReference())
    assert out.torque[2] > 0.0 and out.saturated
    assert out.axis_saturation[2] == 1
    mixed = controller.mixer.mix(out.thrust, *out.inputs)
    assert mixed.axis_saturation[2] == -1


def test_scenario_files_select_the_new_laws_and_their_gains():
    """controller: pid|lqr|geometric and parameters: {full name: value}, validated."""
    base = {'controller': 'geometric', 'duration': 1.0, 'setpoint_deg': [0.0, 0.0, 0.0],
            'initial_attitude_deg': [0.0, 120.0, 0.0],
            'parameters': {'geometric.k_r': 25.0, 'pid.yaw_rate_p': 0.1}}
    scenario = scenario_from_mapping(base, 'here.yaml')
    assert scenario.controller == 'geometric'
    assert scenario.law_parameters == {'geometric.k_r': 25.0, 'pid.yaw_rate_p': 0.1}
    assert scenario.initial_attitude[1] == pytest.approx(math.radians(120.0))
    from quad_control.simulation.scenario_runner import controller_parameters
    ros = controller_parameters(scenario, lockstep=True)
    assert ros['controller'] == 'geometric' and ros['geometric.k_r'] == 25.0
    for key, value, match in (('parameters', {'geometric.k_r': -1.0}, 'geometric.k_r'),
                              ('parameters', {'lqr.bad': 1.0}, 'lqr.bad'),
                              ('parameters', [1.0], 'must map'),
                              ('controller', 'mpc', 'controller'),
                              ('initial_attitude_deg', [0.0, 181.0, 0.0], '180'),
                              ('setpoint_deg', [0.0, 86.0, 0.0], '85')):
        with pytest.raises(ScenarioError, match=match):
            scenario_from_mapping(dict(base, **{key: value}), 'here.yaml')


@pytest.mark.parametrize('law', ['lyapunov', 'fuzzy'])
def test_the_paper_closed_loop_is_the_same_on_both_attitude_models(law):
    """Quaternion (default) and Euler plant: the paper's loops agree to 1e-10 rad."""
    references = {'lyapunov': ReferenceGenerator((math.radians(20.0), 0.0, 0.0))}
    if law == 'fuzzy':
        from quad_control.reference import PAPER_TRACKING, sinusoid_trajectory
        generator = ReferenceGenerator()
        generator.set_trajectory(sinusoid_trajectory(
            PAPER_TRACKING['amplitudes'], PAPER_TRACKING['frequencies'], 6.0, 0.05), 0.0)
        references['fuzzy'] = generator
    runs = []
    for model in ('euler', 'quaternion'):
        simulation = Simulation(VEHICLE, 'attitude', attitude_model=model)
        log = run_closed_loop(simulation, AttitudeController(VEHICLE, law), references[law],
                              6.0, 0.002)
        runs.append(np.array([[p.roll, p.pitch, p.yaw] for p in log.plant]))
    assert np.ptp(runs[0][:, 0]) > math.radians(5.0)
    # Measured on the full paper scenarios: 7e-15 rad (roll step), 1e-11 rad (fuzzy tracking).
    assert np.abs(runs[0] - runs[1]).max() < 1e-10
