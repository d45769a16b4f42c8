"""
Regulation metrics: how far an axis held at a constant reference strays, and how fast it recovers.

Used for disturbance scenarios, where the reference never moves: the peak error, when it
happens, and the recovery time, the time from the peak until the error stays within
``recovery_fraction`` of the peak for good.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class RegulationMetrics:
    """Regulation metrics of one axis (SI units; times from the start of the run)."""

    axis: str
    peak_error: float
    peak_time: float
    recovery_time: float | None
    final_error: float


def regulation_metrics(t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, r: np.ndarray, *,
                       axis: str = '', recovery_fraction: float = 0.1,
                       wrap: bool = False) -> RegulationMetrics | None:
    """Return the regulation metrics of ``y(t)`` about ``r(t_ref)``; None without data."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    t_ref, r = np.asarray(t_ref, dtype=float), np.asarray(r, dtype=float)
    ok = np.isfinite(y)
    if ok.sum() < 3 or len(r) < 1:
        return None
    t, y = t[ok], y[ok]
    error = np.interp(t, t_ref, r) - y
    if wrap:
        error = (error + np.pi) % (2.0 * np.pi) - np.pi
    magnitude = np.abs(error)
    k = int(np.argmax(magnitude))
    peak = float(magnitude[k])
    recovery: float | None = 0.0
    if peak > 0.0:
        outside = np.flatnonzero(magnitude[k:] > recovery_fraction * peak)
        last = k + int(outside[-1])
        recovery = None if last == len(t) - 1 else float(t[last + 1] - t[k])
    return RegulationMetrics(axis, float(error[k]), float(t[k]), recovery, float(error[-1]))
