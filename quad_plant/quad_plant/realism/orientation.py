"""
On-board orientation estimate from the noisy gyroscope and accelerometer: a Mahony filter.

Why Mahony (the explicit complementary filter on SO(3) of Mahony, Hamel and Pflimlin, "Nonlinear
complementary filters on the special orthogonal group", IEEE TAC 53(5), 2008) and not a
first-order complementary filter on Euler angles:

* its integral term estimates the gyroscope bias, which the IMU model injects (turn-on bias and
  bias random walk); a plain complementary filter leaves a steady tilt error proportional to the
  bias over the crossover gain;
* it works on the unit quaternion, so it is exact at any attitude (no Euler singularity, no
  small-angle blending);
* it is the filter most flight stacks ship (PX4's former attitude_estimator_q, ArduPilot's DCM are
  of this family) and needs only two gains.

It assumes the accelerometer measures gravity only, which holds on the test stand (attitude mode:
the vehicle is held at its centre, the specific force is the stand's reaction ``R^T (0, 0, g)``).
In free flight the accelerometer reads thrust, not gravity, so the filter would level to the
thrust axis: :class:`OrientationConfig` is refused for ``free_flight`` by
:meth:`quad_plant.realism.config.RealismConfig.check_plant_mode`.

Each update predicts with the gyroscope (plus the bias correction) and then corrects with the
accelerometer of the same instant, ``e = a x (R^T e_z)``, turning by ``kp e dt`` and
integrating ``ki e dt`` into the bias correction; with an exact gyroscope the prediction is the
truth and the estimate tracks it exactly (a test checks it).

Yaw is not observed without a magnetometer: the estimated yaw integrates the gyroscope and drifts
with its z bias. The estimate starts at the true initial attitude (a vehicle aligned before take
off).

Quaternions are (x, y, z, w), body to world, as in geometry_msgs and quad_msgs_util.attitude_math.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from quad_plant.realism.checks import choice, finite_number, known_keys, mapping

ESTIMATORS = ('exact', 'mahony')
#: Below this specific force [m/s^2] the accelerometer gives no direction: no correction.
MIN_SPECIFIC_FORCE = 1e-6


@dataclass(frozen=True)
class OrientationConfig:
    """Which orientation the IMU message carries; ``exact`` (the default) is the true one."""

    estimator: str = 'exact'
    #: Proportional gain [rad/s per unit of direction error]: the tilt crossover frequency.
    kp: float = 2.0
    #: Integral gain [rad/s^2]. The tilt error obeys s^2 + kp s + ki: kp = 2, ki = 1 is
    #: critically damped at 1 rad/s (bias learnt in ~5 s).
    ki: float = 1.0

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        choice('realism.orientation.estimator', self.estimator, ESTIMATORS)
        finite_number('realism.orientation.kp', self.kp, 0.0, strictly_above=True)
        finite_number('realism.orientation.ki', self.ki, 0.0)

    @classmethod
    def from_mapping(cls, data: Any, key: str = 'realism.orientation') -> 'OrientationConfig':
        """Parse the ``realism.orientation`` mapping (missing keys take the defaults)."""
        data = mapping(key, data)
        known_keys(key, data, ('estimator', 'kp', 'ki'))
        return cls(**dict(data))


def quaternion_multiply(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Hamilton product q p of (..., 4) arrays in (x, y, z, w) order."""
    qv, qw = q[..., :3], q[..., 3:4]
    pv, pw = p[..., :3], p[..., 3:4]
    vector = qw * pv + pw * qv + np.cross(qv, pv)
    scalar = qw * pw - np.sum(qv * pv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def quaternion_from_rotation_vector(theta: np.ndarray) -> np.ndarray:
    """Return the unit quaternion of rotation vector ``theta`` (..., 3) [rad], any size."""
    angle = np.linalg.norm(theta, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(a/2)/a, with its series below 1e-4 rad (error < 1e-17).
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = np.where(angle > 1e-4, np.sin(half) / np.where(angle > 0, angle, 1.0),
                         0.5 - angle * angle / 48.0)
    return np.concatenate([theta * ratio, np.cos(half)], axis=-1)


def gravity_direction_in_body(q: np.ndarray) -> np.ndarray:
    """Return R^T e_z for body-to-world quaternions (..., 4): where 'up' points in the body."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([2.0 * (x * z - w * y), 2.0 * (y * z + w * x),
                     1.0 - 2.0 * (x * x + y * y)], axis=-1)


def attitude_error_angle(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle [rad] of the rotation between two quaternion arrays (..., 4), in [0, pi]."""
    dot = np.abs(np.sum(estimate * truth, axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def tilt_error_angle(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle [rad] between the estimated and true 'up' directions (roll/pitch error, no yaw)."""
    a, b = gravity_direction_in_body(estimate), gravity_direction_in_body(truth)
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))


class MahonyFilter:
    """Batched Mahony filter: leading axis = vehicle; see the module docstring."""

    def __init__(self, config: OrientationConfig, initial_orientations: Any) -> None:
        q = np.array(initial_orientations, dtype=float, ndmin=2)
        if q.ndim != 2 or q.shape[1] != 4 or not np.all(np.isfinite(q)):
            raise ValueError(f'initial_orientations shape {q.shape}: must be (vehicles, 4) finite '
                             '(x, y, z, w) quaternions')
        norms = np.linalg.norm(q, axis=1, keepdims=True)
        if np.any(norms == 0.0):
            raise ValueError('initial_orientations: a quaternion is zero')
        self.config = config
        self.orientation = q / norms
        #: Integral of ki * error: converges to minus the gyroscope bias (rad/s, body).
        self.bias_correction = np.zeros((q.shape[0], 3))

    @classmethod
    def single(cls, config: OrientationConfig,
               initial_orientation: Sequence[float]) -> 'MahonyFilter':
        """Filter of one vehicle (use :meth:`update_one`)."""
        return cls(config, [list(initial_orientation)])

    def update(self, gyro: Any, accel: Any, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] with body rates (n, 3) [rad/s] and specific force (n, 3)."""
        gyro = np.asarray(gyro, dtype=float)
        accel = np.asarray(accel, dtype=float)
        if dt <= 0.0:
            return self.orientation
        # Predict with the (bias-corrected) gyro, then correct with the accelerometer of the
        # same instant: with an exact gyro the prediction is the truth and the error is zero.
        predicted = quaternion_multiply(
            self.orientation, quaternion_from_rotation_vector((gyro + self.bias_correction) * dt))
        norm = np.linalg.norm(accel, axis=-1, keepdims=True)
        usable = norm > MIN_SPECIFIC_FORCE
        direction = np.where(usable, accel / np.where(usable, norm, 1.0), 0.0)
        error = np.cross(direction, gravity_direction_in_body(predicted))
        if self.config.ki > 0.0:
            self.bias_correction = self.bias_correction + self.config.ki * error * dt
        q = quaternion_multiply(predicted,
                                quaternion_from_rotation_vector(self.config.kp * error * dt))
        self.orientation = q / np.linalg.norm(q, axis=-1, keepdims=True)
        return self.orientation

    def update_one(self, gyro: Sequence[float], accel: Sequence[float],
                   dt: float) -> tuple[float, float, float, float]:
        """Scalar form of :meth:`update` for a filter made by :meth:`single`."""
        q = self.update([list(gyro)], [list(accel)], dt)[0]
        return float(q[0]), float(q[1]), float(q[2]), float(q[3])
