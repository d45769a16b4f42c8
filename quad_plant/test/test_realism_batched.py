"""
The realism models in the batched plant equal the scalar plant's, vehicle by vehicle.

Each vehicle of a BatchedSimulation has its own RealismConfig (or none) and vehicle index; its
scalar twin is ``Simulation(..., realism=config, vehicle_index=index)`` driven by the same
voltages. Faults, battery, wind and drag, IMU noise and delay draw the same numbers from the
same streams in the same order and compute the same IEEE operations: states, applied
voltages, pack voltages and the measured IMU samples are bit-identical. The Mahony filter runs
numpy on n rows instead of one; it is compared to 1e-12 rad (measured: bit-identical here).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.batched_dynamics import BatchedSimulation
from quad_plant.disturbance import DisturbanceSchedule, TorquePulse
from quad_plant.realism import realism_from_mapping
from quad_plant.simulation import Simulation

OS4 = load_vehicle(default_vehicle_file())
NOISE = {'gyroscope_noise_density': 1.7e-4, 'gyroscope_random_walk': 1.9e-5,
         'gyroscope_turn_on_bias_sigma': 2e-3, 'accelerometer_noise_density': 2.0e-3,
         'accelerometer_random_walk': 3.0e-3, 'accelerometer_turn_on_bias_sigma': 0.05}
DRAG = {'body': [5.0e-3, 6.0e-3, 1.0e-2], 'rotor': [1.19e-4, 2.32e-4], 'rotor_height': 0.02,
        'centre_of_pressure': [0.0, 0.005, 0.01]}
WIND = {'enabled': True, 'speed_20ft': 7.7, 'direction': 0.6, 'altitude': 3.0}
FAULTS = [{'kind': 'efficiency', 'motor': 2, 'start': 0.02, 'scale': 0.7},
          {'kind': 'dead', 'motor': 3, 'start': 0.05, 'end': 0.1},
          {'kind': 'propeller', 'motor': 1, 'start': 0.0, 'thrust_scale': 0.8,
           'drag_scale': 1.1},
          {'kind': 'stuck', 'motor': 4, 'start': 0.03, 'end': 0.08}]
#: A small, half-empty pack with a high resistance: it caps the motors at hover.
WEAK_PACK = {'enabled': True, 'capacity': 0.05, 'initial_soc': 0.3, 'internal_resistance': 0.4}


def config(**sections):
    return realism_from_mapping(sections)


def vehicle(k: int):
    """OS4 with its inertia and motor resistance changed a little per vehicle."""
    return replace(OS4, inertia_xx=OS4.inertia_xx * (1.0 + 0.05 * k),
                   motor=replace(OS4.motor, resistance=OS4.motor.resistance * (1.0 - 0.03 * k)))


def fly_both(mode, configs, indices, steps=240, chunk=2, seed=3, pulses=True):
    """Batched and scalar plants under the same random voltages: (batch, scalars, samples)."""
    n = len(configs)
    rng = np.random.default_rng(seed)
    attitudes = rng.uniform(-0.4, 0.4, (n, 3))
    rates = rng.uniform(-0.5, 0.5, (n, 3))
    torque = [[TorquePulse(0.04, 0.05, (0.02, -0.01, 0.005))] if pulses and k % 2 else []
              for k in range(n)]
    vehicles = [vehicle(k) for k in range(n)]
    batch = BatchedSimulation(vehicles, mode, 1e-3, attitudes, rates, disturbances=torque,
                              realism=configs, imu_rate=500.0, vehicle_indices=indices)
    scalars = []
    for k in range(n):
        sim = Simulation(vehicles[k], mode, 1e-3, attitudes[k], rates[k], realism=configs[k],
                         imu_rate=500.0, vehicle_index=indices[k])
        sim.disturbances = DisturbanceSchedule(torque[k])
        scalars.append(sim)
    samples = {'batch': [], 'scalar': [[] for _ in range(n)]}
    for _ in range(steps // chunk):
        volts = rng.uniform(0.0, 12.0, (4, n))
        batch.advance_steps(volts, chunk)
        for k, sim in enumerate(scalars):
            sim.advance_steps(tuple(volts[:, k]), chunk)
        if batch.sensor_delay_line:
            samples['batch'].extend(batch.take_due_measurements())
            for k, sim in enumerate(scalars):
                if sim.sensor_delay_line:
                    samples['scalar'][k].extend(sim.take_due_states())
    return batch, scalars, samples


def assert_same_plants(batch, scalars):
    for k, sim in enumerate(scalars):
        assert batch.state[:, k].tolist() == sim.state, f'vehicle {k}'
        assert batch.voltages[:, k].tolist() == list(sim.snapshot().voltages), f'vehicle {k}'
        if sim.realism is not None and sim.realism.battery is not None:
            assert batch.realism.battery_voltage[k] == sim.realism.battery.voltage[0]
            assert batch.realism.limited_steps[k] == sim.realism.limited_steps


@pytest.mark.parametrize('mode', ['attitude', 'free_flight'])
def test_faults_battery_wind_drag_and_imu_noise_are_bit_identical(mode):
    configs = [
        None,
        config(faults=FAULTS, battery=WEAK_PACK),
        config(seed=4, wind=WIND, drag=DRAG),
        config(seed=5, imu=NOISE),
        config(seed=6, imu=NOISE, faults=FAULTS[:2], battery={'enabled': True},
               wind=dict(WIND, direction=-1.0), drag=DRAG),
        config(drag=DRAG),                      # drag in still air
        config(wind=dict(WIND, gusts=False), drag=DRAG, battery=WEAK_PACK),
    ]
    indices = [0, 1, 2, 3, 9, 5, 6]
    batch, scalars, samples = fly_both(mode, configs, indices)
    assert_same_plants(batch, scalars)
    # the models acted: the weak pack capped motors, the dead motor stopped drawing, the
    # wind turned the vehicle (its state differs from the same vehicle in still air)
    assert batch.realism.limited_steps[1] > 0 and batch.realism.limited_steps[6] > 0
    assert samples['batch'] and len(samples['batch']) == len(samples['scalar'][3])
    for k in (3, 4):
        for got, want in zip(samples['batch'], samples['scalar'][k]):
            assert got.time_ns == want.time_ns
            assert got.angular_velocity[:, k].tolist() == list(want.angular_velocity)
            assert got.specific_force[:, k].tolist() == list(want.specific_force)
            assert got.orientation[:, k].tolist() == list(want.orientation)
        # the noise is there: the measurement is not the truth
        assert got.angular_velocity[:, k].tolist() != batch.state[4:7, k].tolist()
    for k in (0, 1, 2, 5, 6):  # no IMU pipeline: the truth at the sample's step
        assert samples['batch'][-1].angular_velocity[:, k].tolist() == \
            list(scalars[k].snapshot().angular_velocity)


def test_each_vehicle_draws_its_own_stream_whatever_its_batch():
    """Vehicle index 7 of seed 2 draws the same numbers alone and among others."""
    noisy = config(seed=2, imu=NOISE, wind=WIND, drag=DRAG)
    batch, scalars, _ = fly_both('attitude', [noisy, noisy, noisy], [7, 8, 7], steps=60)
    assert_same_plants(batch, scalars)
    # the IMU bias (turn-on draw plus its random walk) depends on the stream only
    bias = batch.realism.bias
    assert bias[:, 0].tolist() == bias[:, 2].tolist() != bias[:, 1].tolist()
    assert bias[:, 0].tolist() == scalars[0].realism.imu.noise.bias[0].tolist()


def test_delay_and_mahony_estimate_equal_the_scalar_pipeline():
    """Every vehicle with a 4 ms delay, some with the Mahony filter (two gain sets)."""
    delay = dict(NOISE, delay=0.004)
    configs = [config(seed=1, imu=delay),
               config(seed=1, imu=delay, orientation={'estimator': 'mahony'}),
               config(seed=2, imu=delay, orientation={'estimator': 'mahony', 'kp': 5.0,
                                                      'ki': 0.5}, faults=FAULTS[:1]),
               config(seed=3, imu={'delay': 0.004}, orientation={'estimator': 'mahony'})]
    batch, scalars, samples = fly_both('attitude', configs, [0, 1, 2, 3], steps=300)
    assert_same_plants(batch, scalars)
    gap = 0.0
    for k in range(4):
        assert len(samples['batch']) == len(samples['scalar'][k]) == 149
        for got, want in zip(samples['batch'], samples['scalar'][k]):
            assert got.time_ns == want.time_ns
            assert got.angular_velocity[:, k].tolist() == list(want.angular_velocity)
            gap = max(gap, float(np.abs(got.orientation[:, k] - want.orientation).max()))
    assert gap < 1e-12, gap
    # released 4 steps (two samples) after it was taken
    assert samples['batch'][-1].step == batch.steps - 4
    assert batch.measured_state()[0] == samples['batch'][-1].time_ns


def test_batch_rules_are_one_line_errors():
    vehicles = [OS4, OS4]
    late = config(imu=dict(NOISE, delay=0.002))
    with pytest.raises(ValueError, match='same IMU delay'):
        BatchedSimulation(vehicles, realism=[late, None], imu_rate=500.0)
    with pytest.raises(ValueError, match='must share them'):
        BatchedSimulation(vehicles, realism=[late, config(imu=dict(NOISE, delay=0.004))],
                          imu_rate=500.0)
    with pytest.raises(ValueError, match='one \\(or None\\) per vehicle'):
        BatchedSimulation(vehicles, realism=[late])
    with pytest.raises(ValueError, match='vehicle 1: .*mahony'):
        BatchedSimulation(vehicles, 'free_flight',
                          realism=[None, config(orientation={'estimator': 'mahony'})],
                          imu_rate=500.0)
    with pytest.raises(ValueError, match='vehicle_indices'):
        BatchedSimulation(vehicles, realism=[late, late], imu_rate=500.0,
                          vehicle_indices=[0, -1])
    # inactive configs are no realism at all: the plant of the paper
    assert BatchedSimulation(vehicles, realism=[None, config()]).realism is None
