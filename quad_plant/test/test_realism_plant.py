"""
The realism models wired into the simulation (issue #14) behave as each model predicts.

- realism off (absent, default or all-zero config) is the paper's plant bit for bit;
- the per-rotor derivative with every factor one is the healthy derivative;
- a 20 % thrust loss on rotor 2 is a roll torque 0.2 l b w2^2, which the PID law's mixer
  then cancels (its commanded roll torque is minus that at equilibrium);
- an efficiency loss settles the motor at the speed of seed Eq. (2) with k_t scaled; a dead
  motor spins down; a stuck motor keeps its voltage whatever is commanded;
- the battery caps the applied voltages at its terminal voltage (counted, and in the state's
  voltages, which rotor_speeds effort carries);
- the IMU sample of step k leaves the delay line D steps later, stamped t_k, with the truth of
  t_k and the noise of an undelayed run; the same seed gives identical series, another seed
  another; covariances are sigma^2/dt;
- wind and drag: a torque only on the test stand, a downwind push in free flight;
- the plant parameters carry a config there and back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.dynamics import make_derivative
from quad_plant.realism import realism_from_mapping, RealismConfig, RealismConfigError
from quad_plant.realism.parameters import (realism_from_parameters, REALISM_PARAMETERS,
                                           realism_parameters)
from quad_plant.realism.plant_models import drag_wrench_scalar
from quad_plant.realism.rotor_dynamics import make_realistic_derivative
from quad_plant.realism.wind import drag_wrench_one, DragParameters, rotor_positions
from quad_plant.simulation import Simulation

VEHICLE = load_vehicle(default_vehicle_file())
NOISE = {'gyroscope_noise_density': 1.7e-4, 'gyroscope_random_walk': 1.9e-5,
         'accelerometer_noise_density': 2.0e-3, 'accelerometer_random_walk': 3.0e-3,
         'gyroscope_turn_on_bias_sigma': 1e-3}


def realism(**sections: object) -> RealismConfig:
    return realism_from_mapping(sections)


def run(sim: Simulation, volts: float | tuple[float, ...], steps: int) -> Simulation:
    sim.advance_steps((volts,) * 4 if isinstance(volts, float) else volts, steps)
    return sim


def test_realism_off_is_the_plant_of_the_paper() -> None:
    reference = run(Simulation(VEHICLE, initial_attitude=(0.1, -0.2, 0.3)), 6.3, 500)
    quiet = realism(imu={'gyroscope_noise_density': 0.0}, battery={'enabled': False})
    for config in (None, RealismConfig(), quiet):
        sim = Simulation(VEHICLE, initial_attitude=(0.1, -0.2, 0.3), realism=config,
                         imu_rate=500.0)
        assert sim.realism is None and not sim.sensor_delay_line
        assert run(sim, 6.3, 500).state == reference.state
    # a model on that changes nothing here (a battery that never limits) keeps the physics
    sim = run(Simulation(VEHICLE, initial_attitude=(0.1, -0.2, 0.3),
                         realism=realism(battery={'enabled': True, 'cells': 6})), 6.3, 500)
    assert sim.realism is not None and sim.state == reference.state


@pytest.mark.parametrize('free_flight', [False, True])
def test_per_rotor_derivative_with_unit_factors_is_the_healthy_one(free_flight: bool) -> None:
    healthy = make_derivative(VEHICLE, free_flight, 'quaternion')
    realistic = make_realistic_derivative(VEHICLE, free_flight)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.normal(size=4)
        x = list(q / np.linalg.norm(q)) + list(rng.normal(size=3)) + list(
            200.0 + 30.0 * rng.random(4))
        if free_flight:
            x += list(rng.normal(size=6))
        u = list(4.0 + 6.0 * rng.random(4))
        dist = list(rng.normal(size=3) * 0.01)
        expected = healthy(x, u, 3e-5, 8e-7, dist)
        got = realistic(x, u, 3e-5, 8e-7, dist, (1.0,) * 4, (1.0,) * 4, (1.0,) * 4,
                        (0.0, 0.0, 0.0))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_thrust_loss_is_the_roll_torque_the_mixer_cancels() -> None:
    from quad_control.attitude_controller import AttitudeController
    from quad_control.reference import ReferenceGenerator
    from quad_control.simulation.closed_loop import run_closed_loop
    faults = [{'kind': 'propeller', 'motor': 2, 'start': 0.5, 'thrust_scale': 0.8}]
    sim = Simulation(VEHICLE, realism=realism(faults=faults))
    # at the fault's first step: the roll acceleration of the lost thrust, 0.2 l b w2^2 / Ixx
    sim.advance_steps((sim.hover_voltage,) * 4, 500)
    p_before = sim.state[4]
    sim.advance_steps((sim.hover_voltage,) * 4, 1)
    w2 = sim.state[8]
    lost = 0.2 * VEHICLE.arm_length * VEHICLE.thrust_coefficient * w2 * w2
    assert (sim.state[4] - p_before) / sim.physics_step == pytest.approx(
        lost / VEHICLE.inertia_xx, rel=2e-3)
    # closed loop: at equilibrium the law commands minus that torque
    sim = Simulation(VEHICLE, realism=realism(faults=faults))
    references = ReferenceGenerator()
    references.set_setpoint(0.0, 0.0, 0.0)
    log = run_closed_loop(sim, AttitudeController(VEHICLE, 'pid', (0.05, 0.05, 0.5)),
                          references, 4.0, 0.002)
    w2 = log.plant[-1].rotor_speeds[1]
    lost = 0.2 * VEHICLE.arm_length * VEHICLE.thrust_coefficient * w2 * w2
    assert log.outputs[-1].torque[0] == pytest.approx(-lost, rel=0.01)
    assert abs(log.plant[-1].roll) < 0.3


def test_efficiency_loss_dead_and_stuck_motors() -> None:
    faults = [{'kind': 'efficiency', 'motor': 1, 'start': 0.0, 'scale': 0.7},
              {'kind': 'dead', 'motor': 3, 'start': 0.0},
              {'kind': 'stuck', 'motor': 4, 'start': 0.1, 'end': 0.3}]
    sim = Simulation(VEHICLE, realism=realism(faults=faults))
    motor, d = VEHICLE.motor, VEHICLE.drag_coefficient
    run(sim, sim.hover_voltage, 100)
    run(sim, 7.0, 1000)  # motor 4 keeps the hover voltage it had at t = 0.1 s until 0.3 s
    # efficiency 0.7: 0.7 k_t/R (u - k_w r w) = d w^2 / (eta r): the speed of a 0.7 k_t motor
    r, eta = motor.gear_ratio, motor.gearbox_efficiency
    a = motor.resistance * d / (eta * r * motor.torque_constant * 0.7)
    b = motor.back_emf_constant * r
    expected = (-b + math.sqrt(b * b + 4.0 * a * 7.0)) / (2.0 * a)
    speeds = sim.snapshot().rotor_speeds
    assert speeds[0] == pytest.approx(expected, rel=1e-3)
    assert speeds[1] == pytest.approx(motor.steady_speed(7.0, d), rel=1e-3)
    assert speeds[2] < 0.3 * VEHICLE.hover_rotor_speed  # dead: spinning down under drag
    sim = Simulation(VEHICLE, realism=realism(faults=faults))
    run(sim, 6.5, 150)
    stuck = sim.snapshot().voltages[3]
    run(sim, 9.0, 100)
    assert stuck == 6.5 and sim.snapshot().voltages[3] == 6.5  # commanded 9 V: stuck at 6.5
    run(sim, 9.0, 100)
    assert sim.snapshot().voltages == (9.0, 9.0, 9.0, 9.0)  # the fault ended at 0.3 s
    events = [e.message for e in sim.realism.take_fault_events(sim.steps)]
    assert events == ['fault 0 start at t=0.000 s: motor 1 efficiency torque x0.7',
                      'fault 1 start at t=0.000 s: motor 3 dead',
                      'fault 2 start at t=0.100 s: motor 4 stuck',
                      'fault 2 end at t=0.300 s: motor 4 stuck']


def test_battery_caps_the_applied_voltage() -> None:
    # a nearly flat 3S pack (10.5 V open circuit) under full throttle (11.1 V commanded)
    config = realism(battery={'enabled': True, 'initial_soc': 0.05})
    sim = Simulation(VEHICLE, realism=config)
    battery = sim.realism.battery
    for _ in range(300):
        terminal = float(battery.voltage[0])  # what the pack gives at the last step's load
        run(sim, VEHICLE.motor.voltage_max, 1)
        assert sim.snapshot().voltages == (terminal,) * 4  # capped at it, on every motor
    assert sim.realism.limited_steps == 300 and not battery.overloaded.any()
    fields = battery.state_fields()
    ocv = float(config.battery.open_circuit_voltage(battery.soc)[0])
    assert fields.voltage == pytest.approx(ocv + fields.current * 0.045, rel=1e-12)
    assert 9.0 < fields.voltage < ocv - 0.5 and fields.current < -10.0  # sags under load
    # a fresh pack (12.6 V) does not limit 9 V: the applied voltage is the command
    sim = run(Simulation(VEHICLE, realism=realism(battery={'enabled': True})), 9.0, 300)
    assert sim.snapshot().voltages == (9.0,) * 4 and sim.realism.limited_steps == 0


def test_scalar_battery_step_is_the_batched_one() -> None:
    from quad_plant.realism.battery import Battery, BatteryConfig
    config = BatteryConfig(enabled=True, initial_soc=0.5, efficiency=0.9, capacity=0.01)
    batched, scalar = Battery(config), Battery(config)
    for power in [0.0, 50.0, 300.0, 5000.0] * 200:  # light, heavy, overloaded; SoC falls
        expected = batched.step_power(np.array([power]), 0.001)[0]
        assert scalar.step_power_one(power, 0.001) == pytest.approx(expected, rel=1e-12)
        assert scalar.overloaded[0] == batched.overloaded[0]
    assert scalar.soc[0] == pytest.approx(batched.soc[0], rel=1e-12) and scalar.soc[0] < 0.4


def test_imu_delay_releases_the_undelayed_samples_later() -> None:
    imu = dict(NOISE)
    plain = Simulation(VEHICLE, realism=realism(seed=5, imu=imu), imu_rate=500.0)
    delayed = Simulation(VEHICLE, realism=realism(seed=5, imu={**imu, 'delay': 0.006}),
                         imu_rate=500.0)
    released_plain, released_delayed = plain.take_due_states(), delayed.take_due_states()
    assert [s.time_ns for s in released_plain] == [0] and released_delayed == []
    assert delayed.steps_to_next_state() == 6 and plain.steps_to_next_state() == 2
    for _ in range(100):
        run(plain, 6.4, plain.steps_to_next_state())
        released_plain += plain.take_due_states()
        run(delayed, 6.4, delayed.steps_to_next_state())
        states = delayed.take_due_states()
        assert len(states) == 1 and states[0].time_ns == delayed.time_ns - 6_000_000
        released_delayed += states
    assert released_delayed == released_plain[:len(released_delayed)]
    truth = plain.snapshot()
    measured = released_plain[-1]
    assert measured.time_ns == truth.time_ns and measured.roll == truth.roll
    assert measured.angular_velocity != truth.angular_velocity  # noisy
    assert plain.realism.imu_variances == pytest.approx(
        (0.0, 1.7e-4 ** 2 / 0.002, 2.0e-3 ** 2 / 0.002))


def test_plain_float_imu_is_the_numpy_one() -> None:
    from quad_plant.realism.imu import ImuConfig, ImuNoise, ImuPipeline
    from quad_plant.realism.orientation import OrientationConfig
    config = ImuConfig(**NOISE, accelerometer_turn_on_bias_sigma=0.1)
    numpy_model, fast = ImuNoise.single(config, 0.002, 4), ImuNoise.single(config, 0.002, 4)
    for k in range(2500):  # more than a block of 1000
        truth = ((0.001 * k, -0.2, 0.3), (0.0, 0.1, 9.81))
        assert fast.sample_one_fast(*truth) == numpy_model.sample_one(*truth)
    assert np.array_equal(fast.bias, numpy_model.bias)
    mahony = OrientationConfig(estimator='mahony')
    pipelines = [ImuPipeline.single(config, mahony, 0.001, 500.0, 4, 0, (0.0, 0.0, 0.0, 1.0))
                 for _ in range(2)]
    for k in range(0, 3000, 2):
        args = (k, (0.01, 0.0, 0.0), (0.0, 0.0, 9.81), (0.0, 0.0, 0.0, 1.0))
        assert pipelines[1].measure_one_fast(*args) == pipelines[0].measure_one(*args).vehicle(0)


def test_same_seed_same_series_another_seed_another() -> None:
    def series(seed: int) -> list:
        config = realism(seed=seed, imu=NOISE, orientation={'estimator': 'mahony'},
                         battery={'enabled': True},
                         wind={'enabled': True, 'speed_20ft': 8.0},
                         drag={'body': [5e-3, 5e-3, 1e-2], 'rotor': [1.19e-4, 2.32e-4],
                               'rotor_height': 0.02})
        sim = Simulation(VEHICLE, initial_attitude=(0.2, 0.0, 0.0), realism=config,
                         imu_rate=250.0)
        out = sim.take_due_states()
        for _ in range(150):
            run(sim, (6.0, 6.2, 6.1, 5.9), sim.steps_to_next_state())
            out += sim.take_due_states()
        return out
    first = series(11)
    assert series(11) == first
    other = series(12)
    assert len(other) == len(first) and other[-1].angular_velocity != first[-1].angular_velocity
    # the Mahony estimate follows the truth within a degree
    assert abs(math.degrees(first[-1].roll) - math.degrees(
        2.0 * math.asin(first[-1].orientation[0]))) < 1.0


def test_wind_is_a_torque_on_the_stand_and_a_push_in_free_flight() -> None:
    drag = {'body': [5e-3, 5e-3, 1e-2], 'rotor': [1.19e-4, 2.32e-4], 'rotor_height': 0.05}
    wind = {'enabled': True, 'speed_20ft': 10.0, 'gusts': False}
    stand = run(Simulation(VEHICLE, realism=realism(wind=wind, drag=drag)),
                VEHICLE.motor.steady_voltage(VEHICLE.hover_rotor_speed,
                                             VEHICLE.drag_coefficient), 500)
    assert stand.snapshot().pitch > 1e-4  # wind along +x above the CoM pitches the nose down+
    free = Simulation(VEHICLE, 'free_flight', realism=realism(wind=wind, drag=drag))
    run(free, free.hover_voltage, 500)
    vx, vy, _vz = free.snapshot().velocity
    assert vx > 0.01 and abs(vy) < 1e-3 * vx  # pushed downwind (+x)
    # the plant draws one vehicle's gusts 1000 steps at a time in plain floats: the same bits
    from quad_plant.realism.streams import model_generators
    from quad_plant.realism.wind import WindConfig, WindField
    gusty = WindConfig(enabled=True, speed_20ft=8.0, direction=0.7)
    block, stepped = (WindField(gusty, 0.001, model_generators(3, [0], 'wind'))
                      for _ in range(2))
    assert np.array_equal(block.series(3000)[:, 0], np.stack([stepped.step()[0]
                                                              for _ in range(3000)]))
    assert np.array_equal(block.step(), stepped.step())
    # the scalar drag the plant uses is RotorPy's model as realism/wind.py writes it
    params = DragParameters(body=(5e-3, 6e-3, 1e-2), rotor=(1.19e-4, 2.32e-4),
                            rotor_height=0.05, centre_of_pressure=(0.01, -0.02, 0.03))
    args = ((1.0, 2.0, -3.0), (0.4, -0.5, 0.6), (200.0, 210.0, 220.0, 230.0))
    np.testing.assert_allclose(
        np.array(drag_wrench_scalar(params, rotor_positions(0.23, 0.05), *args)),
        np.array(drag_wrench_one(params, 0.23, *args)), atol=1e-15)


def test_plant_parameters_carry_a_config_there_and_back() -> None:
    config = realism(seed=9, imu={**NOISE, 'delay': 0.004}, orientation={'estimator': 'mahony'},
                     battery={'enabled': True, 'cells': 4, 'ocv_soc': [0.0, 1.0],
                              'ocv_cell_voltage': [3.0, 4.2]},
                     faults=[{'kind': 'propeller', 'motor': 3, 'start': 1.0, 'end': 2.0,
                              'thrust_scale': 0.7, 'drag_scale': 1.1},
                             {'kind': 'efficiency', 'motor': 1, 'start': 0.5, 'scale': 0.9}],
                     wind={'enabled': True, 'speed_20ft': 7.0, 'gusts': False},
                     drag={'body': [1e-3, 2e-3, 3e-3]})
    values = realism_parameters(config)
    assert set(values) == {spec.name for spec in REALISM_PARAMETERS}
    for spec in REALISM_PARAMETERS:
        assert spec.check(values[spec.name]) == values[spec.name], spec.name
    assert realism_from_parameters(values) == config
    defaults = {spec.name: spec.default for spec in REALISM_PARAMETERS}
    assert realism_from_parameters(defaults) == RealismConfig()
    assert not realism_from_parameters(defaults).active
    with pytest.raises(RealismConfigError, match=r'^realism.faults\[0\]: missing key .scale.'):
        realism_from_parameters({'realism.faults': '[{kind: efficiency, motor: 1, start: 0}]'})
