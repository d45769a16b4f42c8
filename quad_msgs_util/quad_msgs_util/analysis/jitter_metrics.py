"""
Noise-driven jitter: how much the attitude wanders about its steady state (issue #14).

With sensor noise (quad_plant.realism) a law that settles exactly on the noiseless plant keeps
moving: it answers the noise. The jitter of an axis is the standard deviation of the tracking
error ``r - y`` over the steady-state window, the last third of the run (after any step has
settled in the scenarios of this repository, and long enough to hold many noise periods);
subtracting the mean leaves the steady-state error out, which the step metrics report. With
no reference for an axis the error is taken about the attitude's own mean.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

#: Fraction of the run, at its end, taken as the steady state.
STEADY_FRACTION = 1.0 / 3.0
#: Fewer samples in the window than this: no jitter reported.
MIN_SAMPLES = 10


@dataclass(frozen=True)
class JitterMetrics:
    """Attitude jitter of one axis over the steady-state window [rad, s]."""

    attitude_rms: float
    peak_to_peak: float
    window_start: float
    window_end: float
    samples: int


def steady_window(t: np.ndarray, fraction: float = STEADY_FRACTION) -> np.ndarray:
    """Mask of the samples in the last ``fraction`` of the run (t sorted)."""
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    start = t[-1] - fraction * (t[-1] - t[0])
    return t >= start


def jitter_metrics(t: np.ndarray, y: np.ndarray, tr: Optional[np.ndarray] = None,
                   r: Optional[np.ndarray] = None, wrap: bool = False,
                   fraction: float = STEADY_FRACTION) -> Optional[JitterMetrics]:
    """
    Jitter of one axis: attitude ``y`` at ``t``, reference ``r`` at ``tr`` (held between).

    ``wrap`` takes the error modulo 2 pi (yaw). None when the window holds too few samples.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    window = steady_window(t, fraction)
    if window.sum() < MIN_SAMPLES:
        return None
    tw, yw = t[window], y[window]
    if tr is not None and r is not None and len(tr):
        index = np.clip(np.searchsorted(tr, tw, side='right') - 1, 0, len(tr) - 1)
        error = np.asarray(r, dtype=float)[index] - yw
    else:
        error = -yw
    if wrap:  # about the circular mean, so that an error near +-pi does not jump by 2 pi
        mean = np.angle(np.mean(np.exp(1j * error)))
        centred = np.angle(np.exp(1j * (error - mean)))
    else:
        centred = error - error.mean()
    return JitterMetrics(attitude_rms=float(np.sqrt(np.mean(centred * centred))),
                         peak_to_peak=float(np.ptp(centred)), window_start=float(tw[0]),
                         window_end=float(tw[-1]), samples=int(window.sum()))
