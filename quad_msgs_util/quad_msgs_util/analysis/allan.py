"""
Overlapping Allan deviation of a rate signal (gyroscope or accelerometer) and its figure.

For samples ``y_k`` of period ``tau0`` the integral is ``theta_j = tau0 * sum_{k<j} y_k``
(``theta_0 = 0``) and, for clusters of ``m`` samples (``tau = m tau0``),

    sigma^2(tau) = sum_{j=0}^{L-2m-1} (theta_{j+2m} - 2 theta_{j+m} + theta_j)^2
                   / (2 tau^2 (L - 2m)),     L = len(theta) = N + 1

(IEEE Std 952-1997, Annex C; the "overlapping" estimator: every start index ``j``). On a log-log
plot white noise of density ``N`` is the line ``N / sqrt(tau)`` (slope -1/2, read at tau = 1 s)
and a bias random walk of density ``K`` is ``K sqrt(tau / 3)`` (slope +1/2, read at tau = 3 s).
Pure numpy; the figure uses matplotlib's Agg canvas directly (no pyplot, no display).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np


def cluster_sizes(samples: int, points_per_decade: int = 10) -> np.ndarray:
    """Log-spaced distinct cluster sizes m in [1, (samples - 1) // 2]."""
    if samples < 3:
        raise ValueError(f'samples = {samples}: the Allan deviation needs at least 3 samples')
    if points_per_decade < 1:
        raise ValueError(f'points_per_decade = {points_per_decade}: must be >= 1')
    largest = (samples - 1) // 2
    count = max(2, int(np.ceil(np.log10(largest) * points_per_decade)) + 1)
    return np.unique(np.round(np.logspace(0.0, np.log10(largest), count)).astype(int))


def allan_deviation(samples: np.ndarray, sample_period: float,
                    clusters: Sequence[int] | None = None,
                    points_per_decade: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (tau [s], overlapping Allan deviation) of ``samples``.

    ``samples`` is (N,) or (N, channels) (one column per axis or per vehicle); the deviation
    has the same trailing shape, one row per tau. Units: those of the samples.
    """
    y = np.asarray(samples, dtype=float)
    if y.ndim not in (1, 2) or not np.all(np.isfinite(y)):
        raise ValueError(f'samples shape {y.shape}: must be (N,) or (N, channels), finite')
    if not (np.isfinite(sample_period) and sample_period > 0.0):
        raise ValueError(f'sample_period = {sample_period}: must be > 0 s')
    count = y.shape[0]
    m_values = (cluster_sizes(count, points_per_decade) if clusters is None
                else np.asarray(clusters, dtype=int))
    if m_values.size == 0 or m_values.min() < 1 or 2 * m_values.max() > count:
        raise ValueError(f'clusters must lie in [1, {count // 2}] for {count} samples')
    # Remove the mean first: it cancels exactly in the second difference but would make
    # theta grow like t and cost precision at large tau.
    centred = y - y.mean(axis=0)
    theta = np.concatenate([np.zeros((1,) + y.shape[1:]),
                            np.cumsum(centred, axis=0) * sample_period])
    length = theta.shape[0]
    deviation = np.empty((m_values.size,) + y.shape[1:])
    for i, m in enumerate(m_values):
        second = theta[2 * m:] - 2.0 * theta[m:length - m] + theta[:length - 2 * m]
        tau = m * sample_period
        deviation[i] = np.sqrt(np.sum(second * second, axis=0)
                               / (2.0 * tau * tau * (length - 2 * m)))
    return m_values * sample_period, deviation


def white_noise_density(tau: np.ndarray, deviation: np.ndarray) -> np.ndarray:
    """Noise density N read off each point of the -1/2 slope: sigma(tau) sqrt(tau)."""
    tau = np.asarray(tau, dtype=float).reshape((-1,) + (1,) * (np.ndim(deviation) - 1))
    return np.asarray(deviation) * np.sqrt(tau)


def random_walk_density(tau: np.ndarray, deviation: np.ndarray) -> np.ndarray:
    """Random walk density K read off each point of the +1/2 slope: sigma(tau) sqrt(3 / tau)."""
    tau = np.asarray(tau, dtype=float).reshape((-1,) + (1,) * (np.ndim(deviation) - 1))
    return np.asarray(deviation) * np.sqrt(3.0 / tau)


def allan_figure(path: Path, samples: np.ndarray, sample_period: float,
                 labels: Sequence[str] = ('x', 'y', 'z'), unit: str = 'rad/s',
                 title: str = 'Allan deviation', noise_density: float | None = None,
                 random_walk: float | None = None) -> Path:
    """
    Draw the Allan deviation of each column of ``samples`` on log-log axes and save a PNG.

    ``noise_density`` / ``random_walk``, when given, are drawn as the -1/2 and +1/2 reference
    lines of the configured model, so a recorded series can be checked against it by eye.
    """
    y = np.asarray(samples, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    tau, deviation = allan_deviation(y, sample_period)
    fig = Figure(figsize=(6.4, 4.4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for j in range(y.shape[1]):
        label = labels[j] if j < len(labels) else f'channel {j}'
        ax.loglog(tau, deviation[:, j], marker='.', label=label)
    if noise_density is not None and noise_density > 0.0:
        ax.loglog(tau, noise_density / np.sqrt(tau), 'k--', linewidth=0.8,
                  label=f'N = {noise_density:.3g} (slope -1/2)')
    if random_walk is not None and random_walk > 0.0:
        ax.loglog(tau, random_walk * np.sqrt(tau / 3.0), 'k:', linewidth=0.8,
                  label=f'K = {random_walk:.3g} (slope +1/2)')
    ax.set_xlabel('averaging time tau [s]')
    ax.set_ylabel(f'Allan deviation [{unit}]')
    ax.set_title(title)
    ax.grid(True, which='both', linewidth=0.3)
    ax.legend(fontsize='small')
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


#: IMU noise keys (Kalibr names) the figures draw reference lines for.
NOISE_KEYS = ('gyroscope_noise_density', 'gyroscope_random_walk',
              'accelerometer_noise_density', 'accelerometer_random_walk')
#: Fewest samples for an Allan deviation worth drawing.
MIN_ALLAN_SAMPLES = 100


def imu_allan(t: np.ndarray, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
              outdir: Path, noise: dict[str, float] | None = None,
              start: float = 0.0) -> tuple[dict[str, Path], dict[str, dict[str, float]]]:
    """
    Allan deviation figures of a recorded imu (a vehicle held at rest), and what they read.

    ``t`` [s] (sorted, from the bag's stamps), rates and specific forces (N, 3); samples before
    ``start`` (the analysis transient) are left out. ``noise`` (Kalibr keys, see
    :data:`NOISE_KEYS`) adds the configured model's -1/2 and +1/2 lines. Returns
    ({'allan_gyroscope': png, 'allan_accelerometer': png}, {sensor: {'sample_period',
    'samples', 'noise_density'}}) where ``noise_density`` is sigma(tau) sqrt(tau) at the
    tau nearest 10 samples (white-noise region), the mean over the three axes. Nothing when
    fewer than :data:`MIN_ALLAN_SAMPLES` samples remain.
    """
    t = np.asarray(t, dtype=float)
    keep = t >= t[0] + start if len(t) else np.zeros(0, dtype=bool)
    if keep.sum() < MIN_ALLAN_SAMPLES:
        return {}, {}
    period = float(np.median(np.diff(t[keep])))
    noise = noise or {}
    figures: dict[str, Path] = {}
    readings: dict[str, dict[str, float]] = {}
    for sensor, samples, unit in (('gyroscope', angular_velocity, 'rad/s'),
                                  ('accelerometer', linear_acceleration, 'm/s^2')):
        y = np.asarray(samples, dtype=float)[keep]
        y = y[np.all(np.isfinite(y), axis=1)]
        if len(y) < MIN_ALLAN_SAMPLES or not period > 0.0:
            continue
        figures[f'allan_{sensor}'] = allan_figure(
            Path(outdir) / f'allan_{sensor}.png', y, period, unit=unit,
            title=f'Allan deviation, {sensor} (recorded imu, {len(y)} samples)',
            noise_density=noise.get(f'{sensor}_noise_density'),
            random_walk=noise.get(f'{sensor}_random_walk'))
        tau, deviation = allan_deviation(y, period, clusters=[min(10, (len(y) - 1) // 2)])
        readings[sensor] = {
            'sample_period': period, 'samples': int(len(y)),
            'noise_density': float(np.mean(white_noise_density(tau, deviation)))}
    return figures, readings
