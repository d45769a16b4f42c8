"""
Metrics of one or several recordings as JSON and a Markdown report, side by side.

Entry point for the scenario runner: :func:`analyze_bags`. Values are SI (s, rad, N, N m, V)
in metrics.json and in the report (angle values also in degrees, in parentheses); times are
relative to each run's start (first attitude sample). Paper reference values are passed as
``{column label: metrics}`` where metrics are nested like a run's metrics
(``{'step': {'roll': {'overshoot_pct': 0.0}}}``) or flat (``{'step.roll.overshoot_pct': 0.0}``)
in the same SI units; they appear as extra columns of the comparison table.
"""

from __future__ import annotations

from dataclasses import asdict
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from quad_msgs_util.analysis.bag_series import AXES, BagSeries, read_bag_series, Series
from quad_msgs_util.analysis.effort_metrics import (
    effort_metrics,
    saturation_from_diagnostics,
    saturation_from_voltages,
)
from quad_msgs_util.analysis.error_integrals import error_integrals
from quad_msgs_util.analysis.figures import reference_series, write_figures
from quad_msgs_util.analysis.jitter_metrics import jitter_metrics
from quad_msgs_util.analysis.lyapunov_check import lyapunov_check
from quad_msgs_util.analysis.regulation_metrics import regulation_metrics
from quad_msgs_util.analysis.step_metrics import detect_steps, initial_step, step_metrics
from quad_msgs_util.analysis.tracking_metrics import tracking_metrics

MODES = ('auto', 'step', 'tracking')
ANGLE_METRICS = {'steady_state_error', 'rms_error', 'max_error', 'mean_error', 'initial',
                 'target', 'amplitude', 'final_value', 'y_init', 'peak_value', 'peak_error',
                 'final_error', 'attitude_rms'}
TABLE_ROWS: list[tuple[str, str, str]] = (
    [('step', a, m) for a in AXES
     for m in ('rise_time', 'overshoot_pct', 'settling_time', 'steady_state_error')]
    + [('regulation', a, m) for a in AXES
       for m in ('peak_error', 'peak_time', 'recovery_time', 'final_error')]
    + [('tracking', a, m) for a in AXES
       for m in ('rms_error', 'max_error', 'lag_xcorr', 'lag_phase')]
    + [('errors', a, m) for a in AXES for m in ('ise', 'iae', 'itae')]
    + [('effort', a, m) for a in ('thrust', 'tau_x', 'tau_y', 'tau_z')
       for m in ('rms', 'peak', 'total_variation_rate')]
    + [('saturation', '', m) for m in ('time_saturated', 'fraction')]
    + [('jitter', a, 'attitude_rms') for a in AXES]
    + [('battery', '', m) for m in ('min_voltage', 'final_percentage')]
    + [('lyapunov', a, m) for a in AXES
       for m in ('fraction_positive_rate', 'max_positive_rate', 'decreased', 'monotonic')]
)
UNITS = {'recovery_time': 's', 'rise_time': 's', 'settling_time': 's', 'peak_time': 's',
         'lag_xcorr': 's', 'lag_phase': 's', 'time_saturated': 's', 'overshoot_pct': '%',
         'fraction': '1', 'fraction_positive_rate': '1', 'ise': 'rad^2 s', 'iae': 'rad s',
         'itae': 'rad s^2'}


def _clean(obj: Any) -> Any:
    """Make ``obj`` JSON-safe: numpy to Python, NaN/inf to None."""
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def flatten(d: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Flatten nested dicts to ``a.b.c`` keys."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f'{prefix}.{k}' if prefix else str(k)
        if isinstance(v, Mapping):
            out.update(flatten(v, key))
        else:
            out[key] = v
    return out


def _axis_ref(ref: Series | None, j: int, t0: float) -> tuple[np.ndarray, np.ndarray] | None:
    if ref is None:
        return None
    r = ref['value'][:, j]
    ok = np.isfinite(r)
    if not ok.any():
        return None
    return ref.t[ok] - t0, r[ok]


def analyze_series(
    bag: BagSeries,
    *,
    mode: str = 'auto',
    transient: float = 1.0,
    voltage_limits: tuple[float, float] | None = None,
    min_step: float = 1e-3,
    band: float = 0.02,
    lyapunov_tolerance: float = 1e-9,
) -> dict[str, Any]:
    """
    Compute all metrics of one recording; return a JSON-ready dict (SI units).

    ``mode``: ``step`` (step metrics on axes whose reference jumps), ``tracking`` (tracking
    metrics on axes whose reference varies) or ``auto`` (step metrics where the reference
    jumps, tracking metrics on the other varying axes).
    """
    if mode not in MODES:
        raise ValueError(f'mode must be one of {MODES}')
    t0 = bag.t0
    att = bag.get('attitude')
    ref = reference_series(bag)
    out: dict[str, Any] = {
        'label': bag.label,
        'bags': [str(p) for p in bag.paths],
        'namespace': bag.namespace,
        'message_count': bag.message_count,
        'topics': {k: len(s) for k, s in bag.series.items()},
        'missing_topics': bag.missing,
        'warnings': list(bag.warnings),
        'reference_topic': ref.topic if ref is not None else None,
        'duration': float(att.t[-1] - att.t[0]) if att is not None and len(att) else None,
        'step': {}, 'tracking': {}, 'regulation': {}, 'effort': {}, 'saturation': None,
        'lyapunov': {}, 'errors': {},
        'axis_mode': {},
    }
    step_times: dict[str, list[float]] = {a: [] for a in AXES}
    if att is not None and ref is not None:
        ta = att.t - t0
        for j, axis in enumerate(AXES):
            axref = _axis_ref(ref, j, t0)
            if axref is None:
                continue
            tr, r = axref
            y = att['value'][:, j]
            integrals = error_integrals(ta, y, tr, r, axis=axis, wrap=(axis == 'yaw'))
            if integrals is not None:  # ISE/IAE/ITAE: error_integrals, one definition
                out['errors'][axis] = asdict(integrals)
            steps = detect_steps(tr, r, min_step) if ref.msgtype.endswith('Stamped') else []
            start = (initial_step(ta, y, tr, r, min_step)
                     if ref.msgtype.endswith('Stamped') else None)
            if start is not None:
                steps.insert(0, start)
            step_times[axis] = [s.t for s in steps]
            if steps and mode in ('auto', 'step'):
                res = step_metrics(ta, y, tr, r, axis=axis, min_step=min_step, band=band)
                first = asdict(res[0])
                first['steps'] = len(res)
                first['all_steps'] = [asdict(m) for m in res[1:]]
                out['step'][axis] = first
                out['axis_mode'][axis] = 'step'
            if mode == 'step' and not steps:
                held = regulation_metrics(ta, y, tr, r, axis=axis, wrap=(axis == 'yaw'))
                if held is not None:
                    out['regulation'][axis] = asdict(held)
                    out['axis_mode'][axis] = 'regulation'
            if mode == 'tracking' or (mode == 'auto' and not steps):
                tm = tracking_metrics(ta, y, tr, r, axis=axis, transient=transient,
                                      wrap=(axis == 'yaw'))
                if tm is not None:
                    out['tracking'][axis] = asdict(tm)
                    out['axis_mode'].setdefault(axis, 'tracking')
    ce = bag.get('control_effort')
    if ce is not None and len(ce):
        out['effort'] = {k: asdict(v) for k, v in
                         effort_metrics(ce.t - t0, ce['force'], ce['torque']).items()}
    mc = bag.get('motor_command')
    if voltage_limits is not None and mc is not None and len(mc):
        out['saturation'] = asdict(saturation_from_voltages(
            mc.t - t0, mc['effort'], voltage_limits[0], voltage_limits[1]))
    elif bag.diagnostics:
        end = float(att.t[-1]) if att is not None and len(att) else None
        sat = saturation_from_diagnostics(bag.diagnostics, t_end=end)
        out['saturation'] = asdict(sat) if sat is not None else None
    if att is not None and len(att):  # noise-driven jitter at steady state (issue #14)
        for j, axis in enumerate(AXES):
            axref = _axis_ref(ref, j, t0)
            held = jitter_metrics(att.t - t0, att['value'][:, j], *(axref or (None, None)),
                                  wrap=(axis == 'yaw'))
            if held is not None:
                out.setdefault('jitter', {})[axis] = asdict(held)
    battery = bag.get('battery')
    if battery is not None and len(battery):
        out['battery'] = {'min_voltage': float(np.nanmin(battery['voltage'])),
                          'final_voltage': float(battery['voltage'][-1]),
                          'final_percentage': float(battery['percentage'][-1]),
                          'peak_current': float(np.nanmax(-battery['current']))}
    # The realism plant's /diagnostics: steps the pack capped a motor, fault starts and ends.
    plant = [st['values'] for s in bag.diagnostics for st in s.statuses
             if 'battery_limited_steps' in st['values'] or 'last_fault_event' in st['values']]
    limited = [v['battery_limited_steps'] for v in plant if 'battery_limited_steps' in v]
    if limited and str(limited[-1]).isdigit():
        out.setdefault('battery', {})['limited_steps'] = int(limited[-1])
    events = [v['last_fault_event'] for v in plant if v.get('last_fault_event')]
    if events:
        out['fault_events'] = list(dict.fromkeys(events))
    lv, lr = bag.get('lyapunov'), bag.get('lyapunov_rate')
    if lv is not None or lr is not None:
        for j, axis in enumerate(AXES):
            chk = lyapunov_check(
                lv.t - t0 if lv is not None else None,
                lv['value'][:, j] if lv is not None else None,
                lr.t - t0 if lr is not None else None,
                lr['value'][:, j] if lr is not None else None,
                axis=axis, tolerance=lyapunov_tolerance, breaks=step_times[axis])
            out['lyapunov'][axis] = asdict(chk)
    return _clean(out)


def analyze_bag(path: Path | str | Sequence[Path | str], *, namespace: str | None = None,
                **kwargs: Any) -> dict[str, Any]:
    """Read one recording and return :func:`analyze_series` of it (raises BagReadError)."""
    return analyze_series(read_bag_series(path, namespace=namespace), **kwargs)


def _fmt(value: Any, metric: str) -> str:
    if value is None:
        return '–'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, (int, float)):
        text = f'{value:.4g}'
        if metric in ANGLE_METRICS:
            text += f' ({math.degrees(value):.3g}°)'
        return text
    return str(value)


def metrics_table(runs: Mapping[str, Mapping[str, Any]],
                  paper_reference: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """Return a Markdown table: one row per metric, one column per run and per reference."""
    flat_runs = {label: flatten(m) for label, m in runs.items()}
    flat_refs = {label: flatten(r) for label, r in (paper_reference or {}).items()}
    keys = [f'{g}.{a}.{m}' if a else f'{g}.{m}' for g, a, m in TABLE_ROWS]
    extra = sorted({k for r in flat_refs.values() for k in r} - set(keys))
    rows = []
    for key in [*keys, *extra]:
        cells = [f.get(key) for f in flat_runs.values()] + [f.get(key) for f in flat_refs.values()]
        if all(c is None for c in cells):
            continue
        metric = key.rsplit('.', 1)[-1]
        unit = UNITS.get(metric, 'rad' if metric in ANGLE_METRICS else '')
        if key.startswith('effort.'):
            unit = 'N' if '.thrust.' in key else 'N m'
            if metric == 'total_variation_rate':
                unit += '/s'
        name = f'{key} [{unit}]' if unit else key
        rows.append('| ' + ' | '.join([name, *(_fmt(c, metric) for c in cells)]) + ' |')
    head = ['metric', *runs, *(f'{r} (reference)' for r in flat_refs)]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    return '\n'.join(lines + rows)


def render_markdown(
    results: Mapping[str, Any],
    paper_reference: Mapping[str, Mapping[str, Any]] | None = None,
    title: str = 'Attitude control report',
) -> str:
    """Return the Markdown report of :func:`analyze_bags` results."""
    runs = results['runs']
    lines = [f'# {title}', '']
    lines.append('| run | bags | messages | duration [s] | reference | mode per axis |')
    lines.append('|---|---|---|---|---|---|')
    for label, m in runs.items():
        modes = ', '.join(f'{a}: {v}' for a, v in m['axis_mode'].items()) or '–'
        dur = f'{m["duration"]:.3f}' if m['duration'] is not None else '–'
        lines.append(f'| {label} | {", ".join(m["bags"])} | {m["message_count"]} | {dur} | '
                     f'{m["reference_topic"] or "–"} | {modes} |')
    lines += ['', '## Metrics', '', metrics_table(runs, paper_reference), '']
    notes = []
    for label, m in runs.items():
        if m['missing_topics']:
            notes.append(f'- {label}: topics not in the bag: {", ".join(m["missing_topics"])}')
        notes.extend(f'- {label}: {w}' for w in m['warnings'])
        notes.extend(f'- {label}: {event}' for event in m.get('fault_events', []))
    if notes:
        lines += ['## Notes', '', *notes, '']
    figs = results.get('figures', {})
    if figs:
        lines += ['## Figures', '']
        lines += [f'![{name}]({Path(p).name})' for name, p in figs.items()]
        lines.append('')
    lines += ['Definitions: rise time 10–90 %, overshoot beyond the final value, settling '
              'into a 2 % band of the step (MATLAB stepinfo); tracking error r − y after the '
              'initial transient; lag > 0 means the response is late; total_variation_rate '
              '(chattering) = sum |u[k+1] - u[k]| / duration per axis. Values in SI units; '
              'angles also in degrees.', '']
    return '\n'.join(lines)


def _labels(bags: Sequence[BagSeries], labels: Sequence[str] | None) -> list[str]:
    if labels is not None:
        if len(labels) != len(bags):
            raise ValueError('one label per bag is needed')
        return list(labels)
    out: list[str] = []
    for b in bags:
        name = b.label
        while name in out:
            name = f'{name}_{len(out)}'
        out.append(name)
    return out


def analyze_bags(
    paths: Sequence[Path | str | Sequence[Path | str]],
    outdir: Path | str,
    paper_reference: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    labels: Sequence[str] | None = None,
    mode: str = 'auto',
    transient: float = 1.0,
    voltage_limits: tuple[float, float] | None = None,
    namespace: str | None = None,
    title: str = 'Attitude control report',
    figures: bool = True,
    imu_noise: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """
    Analyse bags side by side; write figures, report.md and metrics.json into ``outdir``.

    Each item of ``paths`` is one recording (a bag, or a list of bags of one recording).
    Returns ``{'runs': {label: metrics}, 'figures': {name: path}, 'report': path,
    'metrics': path, 'paper_reference': ...}``. Raises BagReadError for unreadable bags.
    ``imu_noise`` (the realism IMU's Kalibr densities, given when its noise is on) adds the
    Allan deviation figures of each recorded imu after ``transient`` (analysis/allan.py) and
    what they read (``allan`` in each run's metrics).
    """
    if mode not in MODES:
        raise ValueError(f'mode must be one of {MODES}')
    bags = [read_bag_series(p, namespace=namespace) for p in paths]
    names = _labels(bags, labels)
    runs = {name: analyze_series(b, mode=mode, transient=transient,
                                 voltage_limits=voltage_limits)
            for name, b in zip(names, bags)}
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    figs: dict[str, Path] = {}
    if figures:
        step_axes = sorted({a for m in runs.values() for a in m['step']}, key=AXES.index)
        track_axes = sorted({a for m in runs.values() for a in m['tracking']}, key=AXES.index)
        figs = write_figures(list(zip(names, bags)), out, step_axes=step_axes,
                             tracking_axes=track_axes)
    if imu_noise is not None and figures:
        from quad_msgs_util.analysis.allan import imu_allan
        for name, bag in zip(names, bags):
            imu = bag.get('imu')
            if imu is None or not len(imu):
                continue
            where = out if len(bags) == 1 else out / name
            found, readings = imu_allan(imu.t, imu['angular_velocity'],
                                        imu['linear_acceleration'], where, dict(imu_noise),
                                        start=transient)
            figs.update({key if len(bags) == 1 else f'{key}_{name}': path
                         for key, path in found.items()})
            runs[name]['allan'] = _clean({**readings, 'configured': dict(imu_noise)})
    results: dict[str, Any] = {
        'runs': runs,
        'figures': {k: str(v) for k, v in figs.items()},
        'paper_reference': _clean(dict(paper_reference or {})),
        'settings': {'mode': mode, 'transient': transient,
                     'voltage_limits': list(voltage_limits) if voltage_limits else None},
    }
    report = out / 'report.md'
    metrics = out / 'metrics.json'
    report.write_text(render_markdown(results, paper_reference, title), 'utf8')
    results['report'] = str(report)
    results['metrics'] = str(metrics)
    metrics.write_text(json.dumps(_clean(results), indent=2, allow_nan=False) + '\n', 'utf8')
    return results
