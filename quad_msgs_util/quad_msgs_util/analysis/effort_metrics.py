"""
Control-effort metrics: RMS/peak/chattering per axis and time spent in motor saturation.

Effort comes from ``control_effort`` (WrenchStamped: force.z = collective thrust [N], torque =
body torques [N m]). Saturation comes from the motor voltages of ``motor_command`` compared to
the vehicle's limits (passed in), or, without limits, from ``/diagnostics``: a status whose
key/value pairs hold ``saturated`` (true/false, 1/0, yes/no) marks the time from that message
to the next one.

Chattering is measured by ONE definition, :func:`total_variation_rate`, used by the
controller comparison and by tuning alike: the total variation of a signal per second,
``sum_k |u[k+1] - u[k]| / (t[-1] - t[0])`` over the samples of the window, per axis
(N m/s for torques). A smooth torque of amplitude A at frequency f scores about 4 A f; a
torque that flips between +A and -A at every update of a loop at rate F scores 2 A F
(the paper's fuzzy yaw torque: 0.0313 N m at 500 Hz, about 31 N m/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

EFFORT_AXES = ('thrust', 'tau_x', 'tau_y', 'tau_z')
TRUE = {'true', '1', 'yes', 'on'}
FALSE = {'false', '0', 'no', 'off'}


@dataclass
class AxisEffort:
    """Effort statistics of one axis over the window."""

    axis: str
    rms: float
    peak: float
    mean: float
    #: chattering: total variation per second (:func:`total_variation_rate`), unit/s
    total_variation_rate: float | None = None


@dataclass
class SaturationMetrics:
    """Time in saturation (any motor at a limit) and per motor, in s."""

    source: str
    time_saturated: float
    fraction: float
    duration: float
    per_motor: list[float] = field(default_factory=list)
    limits: tuple[float, float] | None = None


def _durations(t: np.ndarray) -> np.ndarray:
    """Duration each sample holds: to the next sample; the last one gets the median step."""
    if len(t) < 2:
        return np.zeros(len(t))
    d = np.diff(t)
    return np.append(d, np.median(d))


def total_variation_rate(
    t: np.ndarray,
    values: np.ndarray,
    *,
    t_start: float | None = None,
) -> np.ndarray:
    """
    Chattering of each column: ``sum_k |u[k+1] - u[k]| / (t[-1] - t[0])`` from ``t_start`` on.

    ``values`` is (n,) or (n, axes); samples with a non-finite value or time are left out
    (their neighbours become adjacent). Returns one value per column (NaN where fewer than two
    samples or no elapsed time remain). The one definition of chattering in this project.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    column = v.ndim == 1
    if column:
        v = v[:, None]
    sel = np.isfinite(t) if t_start is None else np.isfinite(t) & (t >= t_start)
    out = np.full(v.shape[1], np.nan)
    for j in range(v.shape[1]):
        ok = sel & np.isfinite(v[:, j])
        tj, vj = t[ok], v[ok, j]
        if len(tj) >= 2 and tj[-1] > tj[0]:
            out[j] = float(np.sum(np.abs(np.diff(vj))) / (tj[-1] - tj[0]))
    return out


def effort_metrics(
    t: np.ndarray,
    force: np.ndarray,
    torque: np.ndarray,
    *,
    t_start: float | None = None,
) -> dict[str, AxisEffort]:
    """
    Return RMS, peak |value|, mean and chattering of thrust and torques from ``t_start`` on.

    Chattering is :func:`total_variation_rate` (N/s for thrust, N m/s for torques).
    """
    t = np.asarray(t, dtype=float)
    sel = np.ones(len(t), dtype=bool) if t_start is None else t >= t_start
    cols = [np.asarray(force)[:, 2], *np.asarray(torque).T]
    out = {}
    for name, col in zip(EFFORT_AXES, cols):
        v = col[sel]
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        tv = total_variation_rate(t, col, t_start=t_start)[0]
        out[name] = AxisEffort(name, float(np.sqrt(np.mean(v ** 2))), float(np.max(np.abs(v))),
                               float(np.mean(v)),
                               float(tv) if np.isfinite(tv) else None)
    return out


def saturation_from_voltages(
    t: np.ndarray,
    volts: np.ndarray,
    v_min: float,
    v_max: float,
    *,
    tol: float = 1e-6,
    t_start: float | None = None,
) -> SaturationMetrics:
    """Time during which a motor command sits at ``v_min`` or ``v_max`` (within ``tol``)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(volts, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    sel = np.ones(len(t), dtype=bool) if t_start is None else t >= t_start
    t, v = t[sel], v[sel]
    dur = _durations(t)
    at_limit = (v >= v_max - tol) | (v <= v_min + tol)
    any_sat = at_limit.any(axis=1)
    total = float(dur.sum())
    sat = float(dur[any_sat].sum())
    per = [float(dur[at_limit[:, j]].sum()) for j in range(v.shape[1])]
    return SaturationMetrics('motor_command', sat, sat / total if total > 0 else 0.0, total,
                             per, (float(v_min), float(v_max)))


def _flag(value: str) -> bool | None:
    v = value.strip().lower()
    if v in TRUE:
        return True
    if v in FALSE:
        return False
    return None


def saturation_from_diagnostics(
    samples: Sequence[Any],
    *,
    t_end: float | None = None,
    key: str = 'saturated',
) -> SaturationMetrics | None:
    """Time flagged ``saturated`` in diagnostics, or None if no status carries the key."""
    times: list[float] = []
    flags: list[bool] = []
    for s in samples:
        state: bool | None = None
        for st in s.statuses:
            for k, val in st['values'].items():
                if k.strip().lower() == key:
                    f = _flag(val)
                    if f is not None:
                        state = bool(state) or f
        if state is not None:
            times.append(float(s.t))
            flags.append(state)
    if not times:
        return None
    t = np.asarray(times)
    dur = np.diff(np.append(t, t_end if t_end is not None and t_end > t[-1] else t[-1]))
    total = float(dur.sum())
    sat = float(dur[np.asarray(flags)].sum())
    return SaturationMetrics('diagnostics', sat, sat / total if total > 0 else 0.0, total)
