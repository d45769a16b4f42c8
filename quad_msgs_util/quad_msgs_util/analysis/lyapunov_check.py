"""
Checks of the Lyapunov function V and its rate dV/dt that the controller publishes.

Per axis: the fraction of ``lyapunov_rate`` samples above ``tolerance`` (dV/dt should be
<= 0), the largest positive dV/dt, whether V decreased overall, and whether V never increases
by more than ``v_tolerance`` between samples. A reference step makes V jump (the error jumps),
so the V checks run per segment between ``breaks`` (e.g. the step times), skipping
``break_margin`` seconds after each break.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass
class LyapunovCheck:
    """Result for one axis."""

    axis: str
    rate_samples: int
    fraction_positive_rate: float | None
    max_positive_rate: float | None
    v_start: float | None
    v_end: float | None
    decreased: bool | None
    monotonic: bool | None
    max_increase: float | None
    increases: int
    segments: int


def lyapunov_check(
    t_v: np.ndarray | None,
    v: np.ndarray | None,
    t_rate: np.ndarray | None,
    rate: np.ndarray | None,
    *,
    axis: str = '',
    tolerance: float = 1e-9,
    v_tolerance: float | None = None,
    breaks: Sequence[float] = (),
    break_margin: float = 0.005,
    t_start: float | None = None,
) -> LyapunovCheck:
    """
    Check one axis; any of the series may be None (not recorded).

    ``v_tolerance`` defaults to ``1e-9 + 1e-6 * max V``; ``t_start`` drops earlier samples.
    """
    frac = max_pos = None
    n_rate = 0
    if t_rate is not None and rate is not None:
        tr = np.asarray(t_rate, dtype=float)
        rr = np.asarray(rate, dtype=float)
        keep = np.isfinite(rr) & (tr >= t_start if t_start is not None else True)
        rr = rr[keep]
        n_rate = int(rr.size)
        if n_rate:
            frac = float(np.mean(rr > tolerance))
            max_pos = float(max(0.0, np.max(rr)))
    v_start = v_end = max_inc = None
    decreased = monotonic = None
    increases = 0
    n_seg = 0
    if t_v is not None and v is not None and len(v):
        tv = np.asarray(t_v, dtype=float)
        vv = np.asarray(v, dtype=float)
        keep = np.isfinite(vv) & (tv >= t_start if t_start is not None else True)
        tv, vv = tv[keep], vv[keep]
        if len(vv):
            tol = v_tolerance if v_tolerance is not None else 1e-9 + 1e-6 * float(np.max(vv))
            edges = sorted(b for b in breaks if tv[0] < b <= tv[-1])
            bounds = [tv[0] - 1.0, *edges, tv[-1] + 1.0]
            dec_all = True
            mono_all = True
            max_inc = 0.0
            for i in range(len(bounds) - 1):
                lo = bounds[i] + (break_margin if i > 0 else 0.0)
                seg = vv[(tv >= lo) & (tv < bounds[i + 1])]
                if len(seg) < 2:
                    continue
                n_seg += 1
                inc = np.diff(seg)
                increases += int(np.sum(inc > tol))
                max_inc = max(max_inc, float(np.max(inc)))
                mono_all &= bool(np.all(inc <= tol))
                if seg[0] > tol:
                    dec_all &= bool(seg[-1] < seg[0])
            v_start, v_end = float(vv[0]), float(vv[-1])
            if n_seg:
                decreased, monotonic = dec_all, mono_all
            max_inc = max(0.0, max_inc)
    return LyapunovCheck(axis, n_rate, frac, max_pos, v_start, v_end, decreased, monotonic,
                         max_inc, increases, n_seg)
