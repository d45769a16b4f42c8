"""IMU error model, delay line and Allan deviation (realism.imu, realism.delay, analysis.allan)."""

import math

import numpy as np
import pytest
from quad_msgs_util.analysis.allan import (allan_deviation, allan_figure, random_walk_density,
                                           white_noise_density)
from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.delay import DelayLine
from quad_plant.realism.imu import imu_covariances, ImuConfig, ImuNoise, ImuPipeline
from quad_plant.realism.orientation import OrientationConfig
from quad_plant.realism.streams import model_generators

#: The ADIS16448 of the EuRoC datasets (Kalibr's example imu.yaml), plus turn-on biases.
MEMS = ImuConfig(gyroscope_noise_density=1.7e-4, gyroscope_random_walk=1.9e-5,
                 gyroscope_turn_on_bias_sigma=0.01, accelerometer_noise_density=2.0e-3,
                 accelerometer_random_walk=3.0e-3, accelerometer_turn_on_bias_sigma=0.05)
LEVEL = (0.0, 0.0, 0.0, 1.0)


def test_default_config_returns_the_truth_unchanged():
    noise = ImuNoise.single(ImuConfig(), 0.002, seed=1)
    rates, force = (0.1, -0.2, 0.3), (0.5, -0.25, 9.81)
    assert noise.sample_one(rates, force) == (rates, force)
    assert not ImuConfig().noisy


def test_white_noise_is_discretised_as_kalibr_documents():
    dt = 0.002
    config = ImuConfig(gyroscope_noise_density=1e-3, accelerometer_noise_density=4e-3)
    gyro, accel = ImuNoise.single(config, dt, seed=3).series(40000)
    # sigma_d = sigma / sqrt(dt); the sample std of 120000 values is within 0.2 % (1 sigma).
    assert np.std(gyro) == pytest.approx(1e-3 / math.sqrt(dt), rel=0.015)
    assert np.std(accel) == pytest.approx(4e-3 / math.sqrt(dt), rel=0.015)
    sigmas = config.discrete_sigmas(dt)
    assert sigmas['gyroscope_white'] == pytest.approx(1e-3 / math.sqrt(dt))


def test_bias_random_walk_steps_by_sigma_b_sqrt_dt():
    dt = 0.005
    config = ImuConfig(gyroscope_random_walk=2e-4)
    noise = ImuNoise(config, dt, model_generators(5, range(4), 'imu'))
    biases = []
    for _ in range(5000):
        noise.sample(np.zeros((4, 3)), np.zeros((4, 3)))
        biases.append(noise.gyroscope_bias.copy())
    steps = np.diff(np.array(biases), axis=0)
    assert np.std(steps) == pytest.approx(2e-4 * math.sqrt(dt), rel=0.02)
    assert np.all(noise.accelerometer_bias == 0.0)


def test_turn_on_bias_has_the_configured_sigma_per_axis():
    config = ImuConfig(gyroscope_turn_on_bias_sigma=0.02, accelerometer_turn_on_bias_sigma=0.1)
    noise = ImuNoise(config, 0.002, model_generators(9, range(3000), 'imu'))
    assert np.std(noise.gyroscope_bias, axis=0) == pytest.approx([0.02] * 3, rel=0.06)
    assert np.std(noise.accelerometer_bias, axis=0) == pytest.approx([0.1] * 3, rel=0.06)


def test_batched_and_scalar_runs_of_a_vehicle_draw_the_same_numbers():
    batch = ImuNoise(MEMS, 0.002, model_generators(42, [0, 1, 2], 'imu'))
    alone = ImuNoise.single(MEMS, 0.002, seed=42, vehicle_index=1)
    assert np.array_equal(batch.bias[1], alone.bias[0])
    rng = np.random.default_rng(0)
    for _ in range(50):
        rates, force = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        gyro, accel = batch.sample(rates, force)
        g1, a1 = alone.sample_one(rates[1], force[1])
        assert g1 == tuple(gyro[1]) and a1 == tuple(accel[1])
    other = ImuNoise.single(MEMS, 0.002, seed=43, vehicle_index=1)
    assert not np.array_equal(other.bias, alone.bias)


def test_vectorised_series_is_bit_identical_to_sample_by_sample():
    a = ImuNoise(MEMS, 0.002, model_generators(7, range(2), 'imu'))
    b = ImuNoise(MEMS, 0.002, model_generators(7, range(2), 'imu'))
    gyro, accel = a.series(300, (0.1, 0.0, 0.0), (0.0, 0.0, 9.81))
    for k in range(300):
        g, f = b.sample(np.tile([0.1, 0.0, 0.0], (2, 1)), np.tile([0.0, 0.0, 9.81], (2, 1)))
        assert np.array_equal(g, gyro[k]) and np.array_equal(f, accel[k])
    assert np.array_equal(a.bias, b.bias)


def test_rep145_covariances_are_the_per_sample_white_variances():
    cov = imu_covariances(MEMS, 0.002)
    assert cov.angular_velocity[0] == pytest.approx(1.7e-4 ** 2 / 0.002)
    assert cov.angular_velocity[4] == cov.angular_velocity[8] == cov.angular_velocity[0]
    assert cov.linear_acceleration[0] == pytest.approx(2.0e-3 ** 2 / 0.002)
    assert cov.angular_velocity[1] == 0.0 and cov.orientation == (0.0,) * 9


def test_rate_and_delay_must_be_whole_physics_steps():
    assert ImuConfig(update_rate=250.0, delay=0.003).timing(0.001, 500.0) == (4, 3)
    assert ImuConfig().timing(0.001, 500.0) == (2, 0)
    with pytest.raises(RealismConfigError, match=r'realism\.imu\.update_rate.*whole number'):
        ImuConfig(update_rate=300.0).timing(0.001, 500.0)
    with pytest.raises(RealismConfigError, match=r'realism\.imu\.delay = 0\.0025 s'):
        ImuConfig(delay=0.0025).timing(0.001, 500.0)
    with pytest.raises(RealismConfigError, match=r'realism\.imu\.gyroscope_noise_density = -1'):
        ImuConfig(gyroscope_noise_density=-1.0)


def test_delay_line_releases_each_item_delay_steps_later():
    line = DelayLine(3)
    released = {}
    for step in range(12):
        if step % 2 == 0:
            line.push(step, f'sample@{step}')
        for item in line.pop_due(step):
            released[item] = step
    assert released == {f'sample@{k}': k + 3 for k in range(0, 9, 2)}
    assert len(line) == 1 and line.next_due_step() == 13
    with pytest.raises(ValueError, match='must be >='):
        line.push(5, 'late')


def test_pipeline_publishes_each_sample_delay_later_with_its_measurement_stamp():
    config = ImuConfig(gyroscope_noise_density=1e-3, update_rate=250.0, delay=0.006)
    pipe = ImuPipeline.single(config, OrientationConfig(), 0.001, 500.0, seed=2,
                              vehicle_index=0, initial_orientation=LEVEL)
    published = []
    for step in range(40):
        if pipe.is_sample_step(step):
            pipe.measure_one(step, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81), LEVEL)
        published += [(step, s.step, s.time_ns) for s in pipe.due(step)]
    assert published[0] == (6, 0, 0)
    assert all(at == measured + 6 and ns == measured * 1_000_000
               for at, measured, ns in published)
    assert [m for _, m, _ in published] == list(range(0, 34, 4))


def test_pipeline_is_deterministic_for_a_seed():
    def run(seed):
        pipe = ImuPipeline.single(MEMS, OrientationConfig(estimator='mahony'), 0.001, 500.0,
                                  seed, 0, LEVEL)
        out = []
        for step in range(0, 200, 2):
            sample = pipe.measure_one(step, (0.01, 0.0, 0.0), (0.0, 0.0, 9.81), LEVEL)
            out.append(sample.vehicle(0))
        return out
    assert run(11) == run(11)
    assert run(11) != run(12)


def test_batched_pipeline_with_mahony_equals_scalar_pipelines():
    orientation = OrientationConfig(estimator='mahony')
    starts = [(0.0, 0.0, 0.0, 1.0), (0.1, 0.0, 0.0, math.sqrt(0.99))]
    batch = ImuPipeline(MEMS, orientation, 0.001, 500.0, model_generators(8, [0, 1], 'imu'),
                        starts)
    singles = [ImuPipeline.single(MEMS, orientation, 0.001, 500.0, 8, k, starts[k])
               for k in range(2)]
    rates, force = np.array([[0.1, -0.2, 0.05]] * 2), np.array([[0.3, -0.1, 9.8]] * 2)
    for step in range(0, 100, 2):
        sample = batch.measure(step, rates, force, starts)
        for k, single in enumerate(singles):
            alone = single.measure_one(step, rates[k], force[k], starts[k])
            assert alone.vehicle(0) == sample.vehicle(k)


def test_allan_deviation_of_a_rate_ramp_is_exact():
    # y = c t gives sigma(tau) = c tau / sqrt(2) exactly (the second difference is constant).
    dt, c = 0.01, 0.3
    y = c * dt * np.arange(2000)
    tau, adev = allan_deviation(y, dt, clusters=[1, 10, 100, 999])
    assert adev == pytest.approx(c * tau / math.sqrt(2.0), rel=1e-9)


def test_allan_deviation_shows_the_configured_noise_density_and_random_walk():
    """
    -1/2 slope at N, +1/2 slope at K, within 10 %, from the noise model itself.

    200 Hz, 2^17 samples (655 s) of 8 vehicles x 3 axes (24 independent series, pooled by
    averaging their Allan variances). White region: tau <= tau_c / 10 with tau_c = sqrt(3) N / K
    the crossover, so the walk adds < 0.5 %; random-walk region: tau >= 10 tau_c (white < 0.5 %)
    and tau <= T / 50, i.e. at least 50 non-overlapping windows. Over 16 seeds (32 series
    sets) the largest error was 0.7 % (white) and 4.8 % (walk): 10 % is 2x the worst seen.
    """
    dt, count = 0.005, 2 ** 17
    n_g, k_g = 1e-3, 1e-3 * math.sqrt(3.0) / 0.5
    config = ImuConfig(gyroscope_noise_density=n_g, gyroscope_random_walk=k_g,
                       accelerometer_noise_density=2 * n_g, accelerometer_random_walk=2 * k_g)
    noise = ImuNoise(config, dt, model_generators(0, range(8), 'imu'))
    gyro, accel = noise.series(count)
    # Only the cluster sizes the two regions need (a full log sweep takes 3x longer).
    clusters = [1, 2, 5, 10, 1000, 1600, 2600]
    for series, n, k in ((gyro, n_g, k_g), (accel, 2 * n_g, 2 * k_g)):
        tau, adev = allan_deviation(series.reshape(count, -1), dt, clusters=clusters)
        pooled = np.sqrt(np.mean(adev ** 2, axis=1))
        crossover = math.sqrt(3.0) * n / k
        white = tau <= crossover / 10.0
        walk = (tau >= 10.0 * crossover) & (tau <= count * dt / 50.0)
        assert white.sum() == 4 and walk.sum() == 3
        assert white_noise_density(tau[white], pooled[white]) == pytest.approx(n, rel=0.10)
        assert random_walk_density(tau[walk], pooled[walk]) == pytest.approx(k, rel=0.10)


def test_allan_figure_is_written(tmp_path):
    gyro, _ = ImuNoise.single(MEMS, 0.01, seed=1).series(3000)
    path = allan_figure(tmp_path / 'allan.png', gyro[:, 0, :], 0.01,
                        noise_density=MEMS.gyroscope_noise_density,
                        random_walk=MEMS.gyroscope_random_walk)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    with pytest.raises(ValueError, match='at least 3 samples'):
        allan_deviation(np.zeros(2), 0.01)
