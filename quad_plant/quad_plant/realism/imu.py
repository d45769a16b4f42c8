"""
IMU error model: white noise, bias random walk and turn-on bias per axis, rate and delay.

Parameters carry the names and units of Kalibr's ``imu.yaml`` (and RotorS' / RotorPy's IMU):

====================================  ====================  =====================================
key                                   unit                  meaning
====================================  ====================  =====================================
gyroscope_noise_density               rad/s/sqrt(Hz)        white noise density sigma_g
gyroscope_random_walk                 rad/s^2/sqrt(Hz)      bias random walk density sigma_bg
gyroscope_turn_on_bias_sigma          rad/s                 std of the bias drawn at start
accelerometer_noise_density           m/s^2/sqrt(Hz)        white noise density sigma_a
accelerometer_random_walk             m/s^3/sqrt(Hz)        bias random walk density sigma_ba
accelerometer_turn_on_bias_sigma      m/s^2                 std of the bias drawn at start
update_rate                           Hz                    sample rate (None: the plant's rate)
delay                                 s                     transport delay (whole physics steps)
====================================  ====================  =====================================

Discretised as Kalibr documents ("IMU Noise Model" page of the Kalibr wiki), per sample of
period dt: ``w~_k = w_k + b_k + sigma_g / sqrt(dt) n_k`` and
``b_{k+1} = b_k + sigma_bg sqrt(dt) n_bk`` with ``n`` standard normal, ``b_0`` drawn once with
the turn-on sigma. The same for the accelerometer. The bias is a pure random walk (Kalibr);
RotorS' first-order Gauss-Markov bias (with a correlation time) is not modelled.

REP-145 covariances are the discrete white-noise variances, ``sigma^2 / dt`` on the diagonal:
what one sample scatters about (truth + bias). RotorS fills the bare density ``sigma^2``, which
is not a variance of a sample. The bias is left out (as RotorS does), since an estimator that
tracks the bias wants the white part only.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np

from quad_plant.realism.checks import (finite_number, known_keys, mapping, RealismConfigError,
                                       whole_steps)
from quad_plant.realism.delay import DelayLine
from quad_plant.realism.orientation import MahonyFilter, OrientationConfig
from quad_plant.realism.streams import model_generator

KEY = 'realism.imu'
DENSITY_KEYS = ('gyroscope_noise_density', 'gyroscope_random_walk',
                'gyroscope_turn_on_bias_sigma', 'accelerometer_noise_density',
                'accelerometer_random_walk', 'accelerometer_turn_on_bias_sigma')


@dataclass(frozen=True)
class ImuConfig:
    """IMU error parameters; the defaults (all zero, no delay) give the exact state of today."""

    gyroscope_noise_density: float = 0.0
    gyroscope_random_walk: float = 0.0
    gyroscope_turn_on_bias_sigma: float = 0.0
    accelerometer_noise_density: float = 0.0
    accelerometer_random_walk: float = 0.0
    accelerometer_turn_on_bias_sigma: float = 0.0
    update_rate: float | None = None
    delay: float = 0.0

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        for name in DENSITY_KEYS:
            finite_number(f'{KEY}.{name}', getattr(self, name), 0.0)
        if self.update_rate is not None:
            finite_number(f'{KEY}.update_rate', self.update_rate, 0.0, strictly_above=True)
        finite_number(f'{KEY}.delay', self.delay, 0.0, maximum=1.0)

    @classmethod
    def from_mapping(cls, data: Any, key: str = KEY) -> 'ImuConfig':
        """Parse the ``realism.imu`` mapping (missing keys take the defaults)."""
        data = mapping(key, data)
        known_keys(key, data, DENSITY_KEYS + ('update_rate', 'delay'))
        return cls(**dict(data))

    @property
    def noisy(self) -> bool:
        """Whether any error term is non-zero (otherwise samples are the truth, bit for bit)."""
        return any(getattr(self, name) > 0.0 for name in DENSITY_KEYS)

    def timing(self, physics_step: float, default_rate: float) -> tuple[int, int]:
        """Return (sample period, delay) in whole physics steps; both must be whole."""
        rate = default_rate if self.update_rate is None else self.update_rate
        if not (math.isfinite(rate) and rate > 0.0):
            raise RealismConfigError(f'{KEY}.update_rate = {rate!r}: must be > 0 Hz')
        period = whole_steps(f'{KEY}.update_rate period (1/{rate:g} Hz)', 1.0 / rate,
                             physics_step, 1)
        delay = whole_steps(f'{KEY}.delay', self.delay, physics_step, 0)
        return period, delay

    def discrete_sigmas(self, sample_period: float) -> dict[str, float]:
        """Per-sample standard deviations (Kalibr): white sigma/sqrt(dt), walk sigma*sqrt(dt)."""
        root = math.sqrt(sample_period)
        return {
            'gyroscope_white': self.gyroscope_noise_density / root,
            'gyroscope_walk': self.gyroscope_random_walk * root,
            'accelerometer_white': self.accelerometer_noise_density / root,
            'accelerometer_walk': self.accelerometer_random_walk * root,
        }


@dataclass(frozen=True)
class ImuCovariances:
    """The three row-major 3x3 covariances of sensor_msgs/Imu (REP-145)."""

    orientation: tuple[float, ...]
    angular_velocity: tuple[float, ...]
    linear_acceleration: tuple[float, ...]


def _diagonal(value: float) -> tuple[float, ...]:
    return (value, 0.0, 0.0, 0.0, value, 0.0, 0.0, 0.0, value)


def imu_covariances(config: ImuConfig, sample_period: float) -> ImuCovariances:
    """
    Covariances for the Imu message from the noise densities.

    Angular velocity and linear acceleration: ``sigma^2 / dt`` (the per-sample white noise
    variance). Orientation: zeros, the message's 'unknown' (exact orientation has no error; the
    Mahony estimate has no closed-form covariance).
    """
    sigmas = config.discrete_sigmas(sample_period)
    return ImuCovariances(orientation=_diagonal(0.0),
                          angular_velocity=_diagonal(sigmas['gyroscope_white'] ** 2),
                          linear_acceleration=_diagonal(sigmas['accelerometer_white'] ** 2))


def _rows(name: str, value: Any, count: int, width: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (count, width):
        raise ValueError(f'{name} shape {array.shape}: must be ({count}, {width})')
    return array


class ImuNoise:
    """
    Batched IMU error model: leading axis = vehicle, one generator per vehicle.

    Each vehicle draws, per sample, 12 standard normals from its own generator (3 gyro white,
    3 accel white, 3 gyro walk, 3 accel walk) and 6 at construction (turn-on biases), whatever
    sigmas are zero, so changing one parameter does not reshuffle the other terms' numbers.
    """

    def __init__(self, config: ImuConfig, sample_period: float,
                 generators: Sequence[np.random.Generator]) -> None:
        finite_number('sample_period', sample_period, 0.0, strictly_above=True)
        self.config = config
        self.sample_period = sample_period
        self._generators = list(generators)
        self.vehicles = len(self._generators)
        sig = config.discrete_sigmas(sample_period)
        self.white_sigma = np.repeat([sig['gyroscope_white'], sig['accelerometer_white']], 3)
        self.walk_sigma = np.repeat([sig['gyroscope_walk'], sig['accelerometer_walk']], 3)
        turn_on = np.repeat([config.gyroscope_turn_on_bias_sigma,
                             config.accelerometer_turn_on_bias_sigma], 3)
        self.noisy = config.noisy
        self._block: list[list[float]] = []  # prefetched draws of sample_one_fast, reversed
        if self.noisy and self.vehicles:
            self.bias = np.stack([g.standard_normal(6) for g in self._generators]) * turn_on
        else:
            self.bias = np.zeros((self.vehicles, 6))

    @classmethod
    def single(cls, config: ImuConfig, sample_period: float, seed: int,
               vehicle_index: int = 0) -> 'ImuNoise':
        """Model of one vehicle, drawing what row ``vehicle_index`` of a batch would draw."""
        return cls(config, sample_period, [model_generator(seed, vehicle_index, 'imu')])

    @property
    def gyroscope_bias(self) -> np.ndarray:
        """Return the gyroscope bias of each vehicle now (n, 3) [rad/s]."""
        return self.bias[:, :3]

    @property
    def accelerometer_bias(self) -> np.ndarray:
        """Return the accelerometer bias of each vehicle now (n, 3) [m/s^2]."""
        return self.bias[:, 3:]

    def sample(self, angular_velocity: Any, specific_force: Any) -> tuple[np.ndarray, np.ndarray]:
        """Measured (gyro, accel), each (n, 3), from the true body rates and specific force."""
        rates = _rows('angular_velocity', angular_velocity, self.vehicles, 3)
        force = _rows('specific_force', specific_force, self.vehicles, 3)
        if not self.noisy:
            return rates.copy(), force.copy()
        draws = np.stack([g.standard_normal(12) for g in self._generators])
        measured = np.concatenate([rates, force], axis=1) + self.bias \
            + self.white_sigma * draws[:, :6]
        self.bias = self.bias + self.walk_sigma * draws[:, 6:]
        return measured[:, :3], measured[:, 3:]

    def sample_one(self, angular_velocity: Sequence[float], specific_force: Sequence[float]
                   ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Scalar form of :meth:`sample` for a model made by :meth:`single`."""
        gyro, accel = self.sample([list(angular_velocity)], [list(specific_force)])
        g, a = (float(v) for v in gyro[0]), (float(v) for v in accel[0])
        return (next(g), next(g), next(g)), (next(a), next(a), next(a))

    def sample_one_fast(self, angular_velocity: Sequence[float],
                        specific_force: Sequence[float]) -> tuple[tuple[float, ...],
                                                                  tuple[float, ...]]:
        """
        :meth:`sample_one` in plain floats, drawing 1000 samples' normals at a time.

        The same numbers as :meth:`sample` bit for bit (the same operations in the same order,
        and a generator's (k, 12) block is its next k draws of 12); the plant samples through
        this. Do not mix it with :meth:`sample` on one model: the block is drawn ahead.
        """
        truth = [*angular_velocity, *specific_force]
        if not self.noisy:
            return tuple(truth[:3]), tuple(truth[3:])
        if self.vehicles != 1:
            raise ValueError(f'sample_one_fast: a model of one vehicle, not {self.vehicles}')
        if not self._block:
            self._block = self._generators[0].standard_normal((1000, 12)).tolist()[::-1]
        draws = self._block.pop()
        bias = self.bias[0].tolist()
        white, walk = self.white_sigma.tolist(), self.walk_sigma.tolist()
        measured = [(t + b) + s * n for t, b, s, n in zip(truth, bias, white, draws[:6])]
        self.bias = np.array([[b + s * n for b, s, n in zip(bias, walk, draws[6:])]])
        return tuple(measured[:3]), tuple(measured[3:])

    def series(self, samples: int, angular_velocity: Sequence[float] = (0.0, 0.0, 0.0),
               specific_force: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """
        (gyro, accel) of ``samples`` samples at a constant truth, shapes (samples, n, 3).

        Vectorised, and bit for bit what ``samples`` calls of :meth:`sample` return (each
        generator fills its (samples, 12) block in the same order as successive draws of 12,
        and the bias is the running sum in the same order); a test checks it.
        """
        truth = np.concatenate([np.asarray(angular_velocity, dtype=float),
                                np.asarray(specific_force, dtype=float)])
        if truth.shape != (6,):
            raise ValueError('angular_velocity and specific_force must be 3 numbers each')
        measured = np.empty((samples, self.vehicles, 6))
        for i, generator in enumerate(self._generators):
            if not self.noisy:
                measured[:, i] = truth
                continue
            draws = generator.standard_normal((samples, 12))
            steps = np.concatenate([self.bias[i][None, :], self.walk_sigma * draws[:, 6:]])
            biases = np.cumsum(steps, axis=0)
            measured[:, i] = truth + biases[:-1] + self.white_sigma * draws[:, :6]
            self.bias[i] = biases[-1]
        return measured[..., :3], measured[..., 3:]


@dataclass(frozen=True)
class ImuSample:
    """One IMU sample of all vehicles: stamped with the step it was measured at."""

    step: int
    time_ns: int
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    orientation: np.ndarray

    def vehicle(self, index: int) -> tuple[tuple[float, ...], tuple[float, ...],
                                           tuple[float, ...]]:
        """(angular_velocity, linear_acceleration, orientation) of one vehicle as tuples."""
        return (tuple(map(float, self.angular_velocity[index])),
                tuple(map(float, self.linear_acceleration[index])),
                tuple(map(float, self.orientation[index])))


class ImuPipeline:
    """
    Sampling, noise, orientation estimate and transport delay of the IMU of n vehicles.

    Per physics step ``k`` the simulation asks :meth:`is_sample_step`; on a sample step it calls
    :meth:`measure` with the truth at step ``k`` (body rates, specific force, true orientation);
    then :meth:`due` returns the samples to publish at step ``k`` (those measured at
    ``k - delay_steps``), each stamped with its measurement time.
    """

    def __init__(self, config: ImuConfig, orientation: OrientationConfig, physics_step: float,
                 default_rate: float, generators: Sequence[np.random.Generator],
                 initial_orientations: Any) -> None:
        self.config = config
        self.orientation_config = orientation
        self.physics_step = physics_step
        self.period_steps, self.delay_steps = config.timing(physics_step, default_rate)
        self.sample_period = self.period_steps * physics_step
        self.noise = ImuNoise(config, self.sample_period, generators)
        self.vehicles = self.noise.vehicles
        self.estimator = (MahonyFilter(orientation, initial_orientations)
                          if orientation.estimator == 'mahony' else None)
        self.line: DelayLine[ImuSample] = DelayLine(self.delay_steps)
        self._last_step: int | None = None
        self.covariances = imu_covariances(config, self.sample_period)

    @classmethod
    def single(cls, config: ImuConfig, orientation: OrientationConfig, physics_step: float,
               default_rate: float, seed: int, vehicle_index: int,
               initial_orientation: Sequence[float]) -> 'ImuPipeline':
        """Pipeline of one vehicle, drawing what row ``vehicle_index`` of a batch would draw."""
        return cls(config, orientation, physics_step, default_rate,
                   [model_generator(seed, vehicle_index, 'imu')], [list(initial_orientation)])

    def is_sample_step(self, step: int) -> bool:
        """Whether the IMU samples at physics step ``step``."""
        return step % self.period_steps == 0

    def measure(self, step: int, angular_velocity: Any, specific_force: Any,
                orientation: Any) -> ImuSample:
        """Take the sample of step ``step`` from the truth and put it in the delay line."""
        gyro, accel = self.noise.sample(angular_velocity, specific_force)
        truth = _rows('orientation', orientation, self.vehicles, 4)
        if self._last_step is not None and step <= self._last_step:
            raise ValueError(f'step = {step}: must be > the previous sample step '
                             f'{self._last_step}')
        if self.estimator is not None:
            # The filter integrates over the time since its previous sample (none at first).
            dt = 0.0 if self._last_step is None else (step - self._last_step) * self.physics_step
            estimate = self.estimator.update(gyro, accel, dt).copy()
        else:
            estimate = truth.copy()
        self._last_step = step
        sample = ImuSample(step, round(step * self.physics_step * 1e9), gyro, accel, estimate)
        self.line.push(step, sample)
        return sample

    def measure_one(self, step: int, angular_velocity: Sequence[float],
                    specific_force: Sequence[float], orientation: Sequence[float]) -> ImuSample:
        """Scalar form of :meth:`measure` (arguments are 3- and 4-sequences)."""
        return self.measure(step, [list(angular_velocity)], [list(specific_force)],
                            [list(orientation)])

    def measure_one_fast(self, step: int, angular_velocity: Sequence[float],
                         specific_force: Sequence[float], orientation: Sequence[float]
                         ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """
        (rates, acceleration, orientation) of step ``step`` of one vehicle, in plain floats.

        :meth:`measure_one` without the sample object and the delay line (the plant keeps its
        own line of whole states): the same numbers, through :meth:`ImuNoise.sample_one_fast`.
        """
        if self._last_step is not None and step <= self._last_step:
            raise ValueError(f'step = {step}: must be > the previous sample step '
                             f'{self._last_step}')
        gyro, accel = self.noise.sample_one_fast(angular_velocity, specific_force)
        if self.estimator is not None:
            dt = 0.0 if self._last_step is None else (step - self._last_step) * self.physics_step
            q = self.estimator.update([list(gyro)], [list(accel)], dt)[0]
            estimate = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        else:
            estimate = tuple(orientation)
        self._last_step = step
        return gyro, accel, estimate

    def due(self, step: int) -> list[ImuSample]:
        """Return the samples whose transport delay has elapsed at ``step``, oldest first."""
        return self.line.pop_due(step)
