"""
Step-response metrics per axis: rise time, overshoot, settling time, steady-state error.

Conventions (those of MATLAB's ``stepinfo``), for a step of the reference at ``t_step`` from
``initial`` to ``target``, with ``y_init`` the response at the step and ``y_final`` its final
value (mean over the last ``final_fraction`` of the window up to the next step or the end):

* rise time: from the first crossing of ``y_init + 10 %`` to the first later crossing of
  ``y_init + 90 %`` of ``y_final - y_init`` (linear interpolation between samples);
* overshoot: peak excursion beyond ``y_final`` in the step direction, in % of
  ``|y_final - y_init|``;
* settling time: from ``t_step`` until the response stays within ``band`` (2 %) of
  ``|y_final - y_init|`` around ``y_final``;
* steady-state error: ``target - y_final``.

These work for steps from a non-zero start and for negative steps. Units are those of the
input (SI: s, rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Step:
    """A jump of the reference."""

    index: int
    t: float
    before: float
    after: float

    @property
    def amplitude(self) -> float:
        """Return after - before."""
        return self.after - self.before


@dataclass
class StepMetrics:
    """Metrics of one step response (times relative to the step, in s)."""

    axis: str
    t_step: float
    initial: float
    target: float
    amplitude: float
    y_init: float
    final_value: float
    rise_time: float | None
    overshoot_pct: float
    peak_time: float | None
    peak_value: float
    settling_time: float | None
    steady_state_error: float
    window: float


def detect_steps(
    t: np.ndarray,
    r: np.ndarray,
    min_step: float = 1e-3,
    flat: int = 5,
    flatness: float = 0.1,
) -> list[Step]:
    """
    Find jumps in a reference: ``|dr| >= min_step`` with a flat reference around them.

    "Flat" means that none of the ``flat`` differences before and after the jump exceeds
    ``flatness`` times the jump, so smooth trajectories and ramps are not steps.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    if len(r) < 2:
        return []
    d = np.diff(r)
    cand = np.flatnonzero(np.abs(d) >= min_step)
    steps = []
    for k in cand:
        lo, hi = max(0, k - flat), min(len(d), k + flat + 1)
        around = np.abs(np.concatenate([d[lo:k], d[k + 1:hi]]))
        if around.size and np.nanmax(around) > flatness * abs(d[k]):
            continue
        steps.append(Step(int(k + 1), float(t[k + 1]), float(r[k]), float(r[k + 1])))
    return steps


def initial_step(t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, r: np.ndarray,
                 min_step: float = 1e-3) -> Step | None:
    """
    Return the initial step: the response at the first reference sample is off the reference.

    A scenario that sets the reference before the first state (a step at t = 0) has no jump
    inside the reference series; the step is then from the initial attitude to the first
    reference value.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    t_ref, r = np.asarray(t_ref, dtype=float), np.asarray(r, dtype=float)
    ok = np.isfinite(y)
    if not len(r) or not ok.any() or not (t[ok][0] <= t_ref[0] + 1e-9):
        return None
    y0 = float(np.interp(t_ref[0], t[ok], y[ok]))
    if abs(r[0] - y0) < min_step:
        return None
    return Step(0, float(t_ref[0]), y0, float(r[0]))


def _crossing(t: np.ndarray, s: np.ndarray, level: float, start: int = 0) -> float | None:
    """First time at or after index ``start`` where ``s`` reaches ``level`` (s rising)."""
    idx = np.flatnonzero(s[start:] >= level)
    if not idx.size:
        return None
    i = start + int(idx[0])
    if i == 0 or s[i - 1] >= level:
        return float(t[i])
    frac = (level - s[i - 1]) / (s[i] - s[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_response_metrics(
    t: np.ndarray,
    y: np.ndarray,
    t_step: float,
    initial: float,
    target: float,
    *,
    t_end: float | None = None,
    axis: str = '',
    band: float = 0.02,
    final_fraction: float = 0.1,
) -> StepMetrics:
    """Compute the metrics of one step response ``y(t)`` over ``[t_step, t_end]``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    sel = (t >= t_step) & (t <= t_end) & np.isfinite(y)
    tw, yw = t[sel], y[sel]
    nan = float('nan')
    if len(tw) < 3:
        return StepMetrics(axis, t_step, initial, target, target - initial, nan, nan, None,
                           nan, None, nan, None, nan, 0.0)
    y_init = float(np.interp(t_step, t[np.isfinite(y)], y[np.isfinite(y)]))
    n_final = max(1, int(round(final_fraction * len(tw))))
    y_final = float(np.mean(yw[-n_final:]))
    span = y_final - y_init
    sign = 1.0 if (span if span != 0 else target - initial) >= 0 else -1.0
    rel = tw - t_step
    if span == 0:
        return StepMetrics(axis, t_step, initial, target, target - initial, y_init, y_final,
                           None, 0.0, None, y_final, None, target - y_final, t_end - t_step)
    s = (yw - y_init) / span  # normalised: 0 at the step, 1 at the final value
    t10 = _crossing(rel, s, 0.1)
    t90 = _crossing(rel, s, 0.9, int(np.searchsorted(rel, t10)) if t10 is not None else 0)
    rise = t90 - t10 if t10 is not None and t90 is not None else None
    k_peak = int(np.argmax(sign * yw))
    peak = float(yw[k_peak])
    overshoot = max(0.0, sign * (peak - y_final) / abs(span) * 100.0)
    outside = np.flatnonzero(np.abs(yw - y_final) > band * abs(span))
    if not outside.size:
        settling: float | None = 0.0
    elif outside[-1] == len(yw) - 1:
        settling = None
    else:
        i = int(outside[-1])
        # interpolate the entry into the band between samples i and i + 1
        e0 = abs(yw[i] - y_final) - band * abs(span)
        e1 = abs(yw[i + 1] - y_final) - band * abs(span)
        frac = e0 / (e0 - e1) if e0 != e1 else 1.0
        settling = float(rel[i] + frac * (rel[i + 1] - rel[i]))
    return StepMetrics(
        axis=axis, t_step=float(t_step), initial=float(initial), target=float(target),
        amplitude=float(target - initial), y_init=y_init, final_value=y_final,
        rise_time=rise, overshoot_pct=float(overshoot), peak_time=float(rel[k_peak]),
        peak_value=peak, settling_time=settling, steady_state_error=float(target - y_final),
        window=float(t_end - t_step))


def step_metrics(
    t: np.ndarray,
    y: np.ndarray,
    t_ref: np.ndarray,
    r: np.ndarray,
    *,
    axis: str = '',
    min_step: float = 1e-3,
    band: float = 0.02,
    final_fraction: float = 0.1,
) -> list[StepMetrics]:
    """
    Find the steps of reference ``r(t_ref)`` and return the metrics of ``y(t)`` for each.

    A response that starts off its first reference value counts as a step at that instant
    (see :func:`initial_step`). An axis without a step gives an empty list. Each window
    ends at the next step.
    """
    steps = detect_steps(t_ref, r, min_step)
    start = initial_step(t, y, t_ref, r, min_step)
    if start is not None:
        steps.insert(0, start)
    out = []
    for i, st in enumerate(steps):
        t_end = steps[i + 1].t if i + 1 < len(steps) else None
        if t_end is not None:
            t_end = float(np.asarray(t)[np.asarray(t) < t_end][-1]) if np.any(
                np.asarray(t) < t_end) else st.t
        out.append(step_response_metrics(
            t, y, st.t, st.before, st.after, t_end=t_end, axis=axis, band=band,
            final_fraction=final_fraction))
    return out
