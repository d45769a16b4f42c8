"""Mahony orientation filter on the test stand (quad_plant.realism.orientation)."""

import math

import numpy as np
import pytest
from quad_msgs_util.attitude_math import quaternion_from_euler
from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.config import RealismConfig
from quad_plant.realism.imu import ImuConfig, ImuNoise
from quad_plant.realism.orientation import (attitude_error_angle, gravity_direction_in_body,
                                            MahonyFilter, OrientationConfig,
                                            quaternion_from_rotation_vector,
                                            quaternion_multiply, tilt_error_angle)
from quad_plant.realism.streams import model_generators

G = 9.81
DT = 0.002
MAHONY = OrientationConfig(estimator='mahony')


def stand_specific_force(q):
    """Return what the accelerometer reads on the stand: R^T (0, 0, g)."""
    return G * gravity_direction_in_body(np.asarray(q, dtype=float))


def test_stand_specific_force_matches_the_plant_formula():
    roll, pitch, yaw = 0.3, -0.4, 1.1
    expected = (-math.sin(pitch) * G, math.sin(roll) * math.cos(pitch) * G,
                math.cos(roll) * math.cos(pitch) * G)
    q = quaternion_from_euler(roll, pitch, yaw)
    assert stand_specific_force(q) == pytest.approx(expected, abs=1e-12)


def test_converges_to_the_true_attitude_without_noise():
    truth = np.array([quaternion_from_euler(0.1, -0.2, 0.5)])
    wrong = np.array([quaternion_from_euler(0.5, 0.2, 0.5)])
    mahony = MahonyFilter(MAHONY, wrong)
    start = tilt_error_angle(mahony.orientation, truth)[0]
    # kp = 2, ki = 1: a double pole at -1 rad/s, so 25 s take the error down by ~1e-9.
    for _ in range(2500):
        mahony.update(np.zeros((1, 3)), stand_specific_force(truth), 0.01)
    assert start > 0.5
    assert tilt_error_angle(mahony.orientation, truth)[0] < 1e-6
    # Yaw is not observed by the accelerometer; it started right and stays right.
    assert attitude_error_angle(mahony.orientation, truth)[0] < 1e-6


def test_tracks_a_rotating_vehicle_exactly_with_exact_gyro():
    rate = np.array([[0.3, -0.2, 0.5]])
    q = np.array([quaternion_from_euler(0.2, 0.1, 0.0)])
    mahony = MahonyFilter(MAHONY, q)
    step = quaternion_from_rotation_vector(rate * DT)
    for _ in range(2000):
        q = quaternion_multiply(q, step)
        mahony.update(rate, stand_specific_force(q), DT)
    assert attitude_error_angle(mahony.orientation, q)[0] < 1e-9


def run_noisy(imu, vehicles=3, seconds=20.0, dt=0.004):
    """Filter n vehicles held at fixed attitudes; return (errors after 10 s, noise, filter)."""
    noise = ImuNoise(imu, dt, model_generators(3, range(vehicles), 'imu'))
    truth = np.array([quaternion_from_euler(0.1 * k, -0.05 * k, 0.0) for k in range(vehicles)])
    mahony = MahonyFilter(MAHONY, truth)
    force = stand_specific_force(truth)
    errors = []
    for k in range(int(seconds / dt)):
        gyro, accel = noise.sample(np.zeros((vehicles, 3)), force)
        mahony.update(gyro, accel, dt)
        if k * dt > 10.0:
            errors.append(tilt_error_angle(mahony.orientation, truth))
    return np.array(errors), noise, mahony, truth


def test_bounded_error_and_bias_estimate_with_gyro_noise_and_bias():
    imu = ImuConfig(gyroscope_noise_density=1.7e-4, gyroscope_random_walk=1.9e-5,
                    gyroscope_turn_on_bias_sigma=0.02, accelerometer_noise_density=2.0e-3)
    errors, noise, mahony, truth = run_noisy(imu)
    # Tilt noise of a few 1e-4 rad for these densities at kp = 2 rad/s; the gyro bias
    # (~1 degree/s, which alone would tilt the estimate by bias / kp ~ 0.6 degree) is learnt.
    assert np.max(np.abs(noise.gyroscope_bias[:, :2])) > 0.01
    assert np.sqrt(np.mean(errors ** 2)) < 5e-4
    assert np.max(errors) < math.radians(0.1)
    # Only the bias across 'up' is observable from the accelerometer (about 'up' is yaw).
    up = gravity_direction_in_body(truth)

    def across(b):
        return b - np.sum(b * up, axis=1, keepdims=True) * up
    np.testing.assert_allclose(across(-mahony.bias_correction), across(noise.gyroscope_bias),
                               atol=5e-4)


def test_an_accelerometer_bias_tilts_the_estimate_by_bias_over_g():
    # No filter can tell a horizontal accelerometer bias from tilt: the estimate levels to
    # the measured specific force, off by |b_horizontal| / g.
    imu = ImuConfig(accelerometer_turn_on_bias_sigma=0.1)
    errors, noise, _, truth = run_noisy(imu)
    force = stand_specific_force(truth)
    measured = force + noise.accelerometer_bias
    expected = np.arccos(np.sum(force * measured, axis=1)
                         / np.linalg.norm(force, axis=1) / np.linalg.norm(measured, axis=1))
    assert np.all(expected > 1e-3)
    np.testing.assert_allclose(errors[-1], expected, rtol=1e-6)


def test_without_integral_gain_a_gyro_bias_leaves_a_tilt_error_of_bias_over_kp():
    bias = np.array([[0.02, 0.0, 0.0]])
    truth = np.array([(0.0, 0.0, 0.0, 1.0)])
    mahony = MahonyFilter(OrientationConfig(estimator='mahony', kp=2.0, ki=0.0), truth)
    for _ in range(1000):
        mahony.update(bias, stand_specific_force(truth), 0.01)
    # Continuous filter: bias / kp. The discrete predict-correct step settles at
    # (e + b dt)(1 - kp dt) = e, i.e. e = b / kp (1 - kp dt).
    expected = 0.02 / 2.0 * (1.0 - 2.0 * 0.01)
    assert tilt_error_angle(mahony.orientation, truth)[0] == pytest.approx(expected, rel=1e-4)


def test_batched_filter_equals_scalar_filters():
    rng = np.random.default_rng(4)
    starts = [quaternion_from_euler(*rng.uniform(-0.5, 0.5, 3)) for _ in range(3)]
    batch = MahonyFilter(MAHONY, starts)
    singles = [MahonyFilter.single(MAHONY, q) for q in starts]
    for _ in range(100):
        gyro, accel = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)) + [0, 0, G]
        out = batch.update(gyro, accel, DT)
        for k, single in enumerate(singles):
            assert single.update_one(gyro[k], accel[k], DT) == tuple(out[k])


def test_configuration_errors_name_the_key():
    with pytest.raises(RealismConfigError, match=r'realism\.orientation\.estimator = .ekf.'):
        OrientationConfig(estimator='ekf')
    with pytest.raises(RealismConfigError, match=r'realism\.orientation\.kp = 0: must be'):
        OrientationConfig(kp=0.0)
    with pytest.raises(RealismConfigError, match='attitude mode only'):
        RealismConfig(orientation=MAHONY).check_plant_mode('free_flight')
    RealismConfig(orientation=MAHONY).check_plant_mode('attitude')
