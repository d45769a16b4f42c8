"""
The analysis of realism runs (issue #14): attitude jitter at steady state, a recorded imu's Allan.

- jitter is the standard deviation of the tracking error over the last third of the run: a
  steady-state offset and the transient before the window do not count, a known sine does;
- the Allan deviation of a recorded imu (white noise of a known density plus a constant
  truth, as a vehicle held at rest) reads the density back within 10 % and draws one figure
  per sensor; too short a record draws nothing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from quad_msgs_util.analysis.allan import imu_allan
from quad_msgs_util.analysis.jitter_metrics import jitter_metrics


def test_jitter_is_the_spread_of_the_steady_state_error() -> None:
    t = np.arange(0.0, 30.0, 0.002)
    wobble = 0.01 * np.sin(2.0 * math.pi * 3.0 * t)
    y = np.where(t < 5.0, 0.0, 0.35) + 0.002 + wobble  # a step, an offset, a 3 Hz wobble
    found = jitter_metrics(t, y, np.array([0.0, 5.0]), np.array([0.0, 0.35]))
    assert found is not None
    assert found.attitude_rms == pytest.approx(0.01 / math.sqrt(2.0), rel=1e-3)
    assert found.peak_to_peak == pytest.approx(0.02, rel=1e-3)
    assert found.window_start == pytest.approx(20.0, abs=0.002) and found.window_end == t[-1]
    # no reference: about the attitude's own mean; yaw wraps
    assert jitter_metrics(t, y).attitude_rms == pytest.approx(found.attitude_rms, rel=1e-9)
    wrapped = jitter_metrics(t, np.angle(np.exp(1j * (math.pi + wobble))), wrap=True)
    assert wrapped.attitude_rms == pytest.approx(found.attitude_rms, rel=1e-3)
    assert jitter_metrics(t[:20], y[:20]) is None  # too few samples in the window


def test_allan_of_a_recorded_imu_reads_the_density(tmp_path) -> None:
    period, density = 0.002, 3.4e-4
    rng = np.random.default_rng(8)
    t = 100.0 + period * np.arange(20_000)
    gyro = density / math.sqrt(period) * rng.standard_normal((len(t), 3))
    accel = np.array([0.0, 0.0, 9.81]) + 4e-3 / math.sqrt(period) * rng.standard_normal(
        (len(t), 3))
    noise = {'gyroscope_noise_density': density, 'accelerometer_noise_density': 4e-3}
    figures, readings = imu_allan(t, gyro, accel, tmp_path, noise, start=1.0)
    assert set(figures) == {'allan_gyroscope', 'allan_accelerometer'}
    assert all(path.is_file() and path.stat().st_size > 10_000 for path in figures.values())
    assert readings['gyroscope']['sample_period'] == pytest.approx(period)
    assert readings['gyroscope']['samples'] == len(t) - 500
    assert readings['gyroscope']['noise_density'] == pytest.approx(density, rel=0.1)
    assert readings['accelerometer']['noise_density'] == pytest.approx(4e-3, rel=0.1)
    assert imu_allan(t[:50], gyro[:50], accel[:50], tmp_path / 'short') == ({}, {})
