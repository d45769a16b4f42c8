"""
Integral error criteria per axis: ISE, IAE and ITAE of the tracking error ``e = r - y``.

ONE definition each, used by the per-run analysis (``analyze_series``: group ``errors``),
the controller comparison and the gain tuner (``tune``, ``monte_carlo``), so a tuned cost
and a report's table are the same numbers:

* ``ise  = integral of e(t)^2 dt``            [rad^2 s]
* ``iae  = integral of |e(t)| dt``            [rad s]
* ``itae = integral of (t - t_start) |e(t)| dt`` [rad s^2]

over the samples of the window (from ``t_start``, default the first sample, to the last),
by the trapezoidal rule on the sample times; the reference is interpolated linearly onto
the response times (as the tracking metrics do) and only samples inside the reference's
span count; yaw errors are wrapped to [-pi, pi) with ``wrap=True``. Time is measured from
``t_start``, so in a report (times from the run's start) ITAE weights late errors of a run
whose step is at t = 0 as the textbooks' ITAE of a step response does.

Chattering is the other criterion #15 names; its one definition is
:func:`quad_msgs_util.analysis.effort_metrics.total_variation_rate` (not repeated here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The criteria this module computes, by their metric names in the analysis.
CRITERIA = ('ise', 'iae', 'itae')


@dataclass
class ErrorIntegrals:
    """Integral criteria of one axis over ``[window_start, window_end]`` (SI units)."""

    axis: str
    window_start: float
    window_end: float
    samples: int
    ise: float
    iae: float
    itae: float


def integrate_error(t: np.ndarray, e: np.ndarray,
                    t_start: float | None = None) -> tuple[float, float, float]:
    """
    Return ``(ise, iae, itae)`` of the error samples ``e(t)`` (trapezoidal rule).

    ``t`` must be increasing; samples before ``t_start`` (default ``t[0]``) are left out and
    ITAE's time weight is ``t - t_start``. Fewer than two samples give zeros.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    start = float(t[0]) if t_start is None and len(t) else t_start
    if t_start is not None:
        keep = t >= t_start
        t, e = t[keep], e[keep]
    if len(t) < 2:
        return 0.0, 0.0, 0.0
    dt = np.diff(t)
    a = np.abs(e)
    w = (t - start) * a

    def trapezoid(f: np.ndarray) -> float:
        return float(np.sum(dt * (f[1:] + f[:-1])) * 0.5)

    return trapezoid(e * e), trapezoid(a), trapezoid(w)


def error_integrals(t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, r: np.ndarray, *,
                    axis: str = '', wrap: bool = False,
                    t_start: float | None = None) -> ErrorIntegrals | None:
    """
    Return the ISE, IAE and ITAE of ``y(t)`` against ``r(t_ref)``; None without data.

    The window runs from ``t_start`` (default: the first response sample at or after the
    reference's first sample) to the last response sample inside the reference's span.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    t_ref, r = np.asarray(t_ref, dtype=float), np.asarray(r, dtype=float)
    ok = np.isfinite(r)
    t_ref, r = t_ref[ok], r[ok]
    if not len(t_ref):
        return None
    sel = np.isfinite(y) & (t >= t_ref[0]) & (t <= t_ref[-1] if len(t_ref) > 1 else True)
    if t_start is not None:
        sel &= t >= t_start
    tw, yw = t[sel], y[sel]
    if len(tw) < 2:
        return None
    e = np.interp(tw, t_ref, np.unwrap(r) if wrap else r) - yw
    if wrap:
        e = (e + np.pi) % (2.0 * np.pi) - np.pi
    start = float(tw[0]) if t_start is None else float(t_start)
    ise, iae, itae = integrate_error(tw, e, start)
    return ErrorIntegrals(axis, start, float(tw[-1]), int(len(tw)), ise, iae, itae)
