"""
Tracking metrics per axis: RMS and maximum error, and the lag of the response.

The reference is interpolated (linearly) onto the response times; the window starts
``transient`` seconds after the first sample. The error is ``r - y`` (wrapped to [-pi, pi) with
``wrap=True``, for yaw). The lag (positive: the response is late) is estimated twice:

* ``lag_xcorr``: the maximum of the cross-correlation of the mean-free signals resampled on a
  uniform grid, refined by a parabola through the three best lags;
* ``lag_phase``: the phase difference at the reference's dominant frequency (least-squares fit
  of a sinusoid to both signals), divided by the angular frequency; None when the reference has
  no clear dominant frequency. It is ambiguous by whole periods: the value nearest to
  ``lag_xcorr`` is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrackingMetrics:
    """Tracking metrics of one axis (SI units)."""

    axis: str
    window_start: float
    window_end: float
    samples: int
    rms_error: float
    max_error: float
    mean_error: float
    lag_xcorr: float | None
    lag_phase: float | None
    frequency: float | None
    correlation: float | None


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _uniform(t: np.ndarray, *signals: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], float]:
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    return grid, [np.interp(grid, t, s) for s in signals], dt


def xcorr_lag(t: np.ndarray, r: np.ndarray, y: np.ndarray,
              max_lag: float) -> tuple[float | None, float | None]:
    """Return ``(lag, normalised correlation at the lag)`` of ``y`` behind ``r``."""
    if len(t) < 8:
        return None, None
    _, (ru, yu), dt = _uniform(t, r, y)
    ru = ru - ru.mean()
    yu = yu - yu.mean()
    norm = float(np.sqrt(np.dot(ru, ru) * np.dot(yu, yu)))
    if norm == 0:
        return None, None
    n = len(ru)
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    c = np.fft.irfft(np.conj(np.fft.rfft(ru, nfft)) * np.fft.rfft(yu, nfft), nfft)
    m = min(n // 2, max(1, int(round(max_lag / dt))))
    lags = np.concatenate([np.arange(-m, 0), np.arange(0, m + 1)])
    vals = np.concatenate([c[nfft - m:], c[:m + 1]])
    # normalise per lag by the energy of the overlapping parts (no bias towards lag 0)
    cr = np.concatenate([[0.0], np.cumsum(ru ** 2)])
    cy = np.concatenate([[0.0], np.cumsum(yu ** 2)])
    k = np.abs(lags)
    e_r = np.where(lags >= 0, cr[n - k], cr[n] - cr[k])
    e_y = np.where(lags >= 0, cy[n] - cy[k], cy[n - k])
    vals = vals / np.sqrt(np.maximum(e_r * e_y, 1e-300))
    j = int(np.argmax(vals))
    shift = float(lags[j])
    if 0 < j < len(vals) - 1:
        a, b, cc = vals[j - 1], vals[j], vals[j + 1]
        den = a - 2 * b + cc
        if den != 0:
            shift += 0.5 * (a - cc) / den
    return shift * dt, float(vals[j])


def dominant_frequency(t: np.ndarray, r: np.ndarray, min_share: float = 0.5) -> float | None:
    """
    Return the reference's dominant frequency [Hz], refined by least squares, or None.

    None unless the best single sinusoid explains ``min_share`` of the signal's variance.
    """
    if len(t) < 16:
        return None
    grid, (ru,), dt = _uniform(t, r)
    ru = ru - ru.mean()
    var = float(np.dot(ru, ru))
    if var == 0:
        return None
    spec = np.abs(np.fft.rfft(ru * np.hanning(len(ru))))
    k = int(np.argmax(spec[1:])) + 1
    df = 1.0 / (len(ru) * dt)

    def power(f: float) -> float:
        basis = np.column_stack([np.sin(2 * np.pi * f * grid), np.cos(2 * np.pi * f * grid)])
        coef, *_ = np.linalg.lstsq(basis, ru, rcond=None)
        fit = basis @ coef
        return float(np.dot(fit, fit))

    lo, hi = max(df * 0.25, (k - 1) * df), (k + 1) * df
    for _ in range(3):  # grid refinement: 3 x 41 points
        fs = np.linspace(lo, hi, 41)
        p = [power(f) for f in fs]
        j = int(np.argmax(p))
        step = fs[1] - fs[0]
        lo, hi = fs[j] - step, fs[j] + step
    f0 = float(fs[j])
    return f0 if p[j] >= min_share * var else None


def phase_lag(t: np.ndarray, r: np.ndarray, y: np.ndarray, f0: float) -> float:
    """Return the lag of ``y`` behind ``r`` at frequency ``f0`` (in (-T/2, T/2])."""
    w = 2 * np.pi * f0
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (ar, br, _), *_ = np.linalg.lstsq(basis, r, rcond=None)
    (ay, by, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    dphi = np.arctan2(br, ar) - np.arctan2(by, ay)  # r = A sin(wt + phi)
    dphi = (dphi + np.pi) % (2 * np.pi) - np.pi
    return float(dphi / w)


def tracking_metrics(
    t: np.ndarray,
    y: np.ndarray,
    t_ref: np.ndarray,
    r: np.ndarray,
    *,
    axis: str = '',
    transient: float = 1.0,
    max_lag: float = 1.0,
    wrap: bool = False,
    min_range: float = 1e-6,
) -> TrackingMetrics | None:
    """Return the tracking metrics of ``y(t)`` against ``r(t_ref)``, None if r is constant."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    t_ref = np.asarray(t_ref, dtype=float)
    r = np.asarray(r, dtype=float)
    ok = np.isfinite(r)
    t_ref, r = t_ref[ok], r[ok]
    if len(t_ref) < 2 or len(t) < 2:
        return None
    start = float(t[0]) + transient
    sel = (t >= start) & (t >= t_ref[0]) & (t <= t_ref[-1]) & np.isfinite(y)
    tw, yw = t[sel], y[sel]
    if len(tw) < 4:
        return None
    rw = np.interp(tw, t_ref, np.unwrap(r) if wrap else r)
    if float(np.ptp(rw)) < min_range:
        return None
    e = rw - yw
    if wrap:
        e = wrap_angle(e)
        yw = rw - e  # continuous response for the lag estimate
    lag_x, corr = xcorr_lag(tw, rw, yw, max_lag)
    f0 = dominant_frequency(tw, rw)
    lag_p = None
    if f0 is not None:
        lag_p = phase_lag(tw, rw, yw, f0)
        if lag_x is not None:
            period = 1.0 / f0
            lag_p += period * round((lag_x - lag_p) / period)
    return TrackingMetrics(
        axis=axis, window_start=float(tw[0]), window_end=float(tw[-1]), samples=int(len(tw)),
        rms_error=float(np.sqrt(np.mean(e ** 2))), max_error=float(np.max(np.abs(e))),
        mean_error=float(np.mean(e)), lag_xcorr=lag_x, lag_phase=lag_p, frequency=f0,
        correlation=corr)
