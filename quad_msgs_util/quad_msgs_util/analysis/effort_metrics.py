"""
Control-effort metrics: RMS/peak per axis and time spent in motor saturation.

Effort comes from ``control_effort`` (WrenchStamped: force.z = collective thrust [N], torque =
body torques [N m]). Saturation comes from the motor voltages of ``motor_command`` compared to
the vehicle's limits (passed in), or, without limits, from ``/diagnostics``: a status whose
key/value pairs hold ``saturated`` (true/false, 1/0, yes/no) marks the time from that message
to the next one.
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


def effort_metrics(
    t: np.ndarray,
    force: np.ndarray,
    torque: np.ndarray,
    *,
    t_start: float | None = None,
) -> dict[str, AxisEffort]:
    """Return RMS, peak |value| and mean of thrust and body torques from ``t_start`` on."""
    t = np.asarray(t, dtype=float)
    sel = np.ones(len(t), dtype=bool) if t_start is None else t >= t_start
    cols = [np.asarray(force)[:, 2], *np.asarray(torque).T]
    out = {}
    for name, col in zip(EFFORT_AXES, cols):
        v = col[sel]
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        out[name] = AxisEffort(name, float(np.sqrt(np.mean(v ** 2))), float(np.max(np.abs(v))),
                               float(np.mean(v)))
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
