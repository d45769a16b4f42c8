"""
Controller comparison: one scenario flown by several laws, one table and overlay figures.

``run_scenario --compare`` records one bag per law; :func:`compare_bags` reads them, computes
the metrics of each run with :func:`~quad_msgs_util.analysis.report.analyze_series` (the same
numbers as the per-run reports) and writes, into the comparison directory,
``comparison.md`` (the table, one column per law), ``comparison.json`` (the same values,
SI units, ``null`` where a metric does not apply, with the reason) and two overlay figures
(``compare_attitude.png``: attitude of every law against the reference on one set of axes
per axis; ``compare_torque.png``: the body torques of every law).

Rows: step metrics (rise 10-90 %, settling into the 2 % band, overshoot) on the axes whose
reference steps; peak error and recovery on held axes that moved by at least
``REGULATION_MIN`` (a disturbance); tracking RMS and largest error on tracked axes; RMS and
peak torque; chattering (torque total variation per second, the one definition of
:func:`~quad_msgs_util.analysis.effort_metrics.total_variation_rate`); time in motor
saturation; the fraction of controller updates with dV/dt > 0 (the controller's own V; n/a
for a law without one, and for a law whose V is not split by axis the total, on one row).
This module knows nothing of ROS or of the laws: the caller says how each law lays out V.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from quad_msgs_util.analysis.bag_series import AXES, read_bag_series
from quad_msgs_util.analysis.figures import comparison_figures
from quad_msgs_util.analysis.report import _clean, analyze_series

TORQUES = ('tau_x', 'tau_y', 'tau_z')
#: Held axes whose peak error (any law) stays below this [rad] get no regulation rows.
REGULATION_MIN = 1e-3
#: Layouts of ``lyapunov`` (as ControlOutput.lyapunov_layout): per axis, total in x, none.
LAYOUTS = ('per_axis', 'total', 'none')
#: A torque whose full swings per second (total variation / (2 peak)) reach this share of the
#: update rate is flagged in the notes as switching at the control rate.
SWITCHING_SHARE = 0.25


def _get(metrics: Mapping[str, Any], *path: str) -> Any:
    node: Any = metrics
    for part in path:
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def _deg(value: Optional[float]) -> Optional[float]:
    return None if value is None else math.degrees(value)


def comparison_rows(runs: Mapping[str, Mapping[str, Any]],
                    layouts: Mapping[str, str]) -> list[dict[str, Any]]:
    """
    Return the table rows: ``{'key', 'label', 'unit', 'values': {law: value or None}, 'na'}``.

    ``runs`` maps law names to :func:`analyze_series` results; ``layouts`` maps each to one
    of :data:`LAYOUTS`. ``na`` maps a law to the reason its value does not apply.
    """
    laws = list(runs)
    rows: list[dict[str, Any]] = []

    def add(key: str, label: str, unit: str, values: Mapping[str, Any],
            na: Optional[Mapping[str, str]] = None) -> None:
        rows.append({'key': key, 'label': label, 'unit': unit,
                     'values': {law: values.get(law) for law in laws},
                     'na': dict(na or {})})

    def axes_in(group: str) -> list[str]:
        return [a for a in AXES if any(_get(m, group, a) for m in runs.values())]

    for axis in axes_in('step'):
        for metric, label, unit in (('rise_time', 'rise time 10-90 %', 's'),
                                    ('settling_time', 'settling time 2 %', 's'),
                                    ('overshoot_pct', 'overshoot', '%')):
            add(f'step.{axis}.{metric}', f'{axis} {label}', unit,
                {law: _get(m, 'step', axis, metric) for law, m in runs.items()})
    for axis in axes_in('regulation'):
        peaks = [_get(m, 'regulation', axis, 'peak_error') for m in runs.values()]
        if max((abs(p) for p in peaks if p is not None), default=0.0) < REGULATION_MIN:
            continue
        add(f'regulation.{axis}.peak_error', f'{axis} peak error', 'deg',
            {law: _deg(_get(m, 'regulation', axis, 'peak_error')) for law, m in runs.items()})
        add(f'regulation.{axis}.recovery_time', f'{axis} recovery time', 's',
            {law: _get(m, 'regulation', axis, 'recovery_time') for law, m in runs.items()})
    for axis in axes_in('tracking'):
        add(f'tracking.{axis}.rms_error', f'{axis} RMS error', 'deg',
            {law: _deg(_get(m, 'tracking', axis, 'rms_error')) for law, m in runs.items()})
        add(f'tracking.{axis}.max_error', f'{axis} max error', 'deg',
            {law: _deg(_get(m, 'tracking', axis, 'max_error')) for law, m in runs.items()})
    for axis in [a for a in AXES if a in axes_in('step') or a in axes_in('tracking')]:
        for metric, label, unit in (('ise', 'ISE', 'rad^2 s'), ('itae', 'ITAE', 'rad s^2')):
            add(f'errors.{axis}.{metric}', f'{axis} {label}', unit,
                {law: _get(m, 'errors', axis, metric) for law, m in runs.items()})
    for metric, label, unit in (('rms', 'RMS', 'N m'), ('peak', 'peak', 'N m'),
                                ('total_variation_rate', 'chattering (total variation/s)',
                                 'N m/s')):
        for torque in TORQUES:
            add(f'effort.{torque}.{metric}', f'{torque} {label}', unit,
                {law: _get(m, 'effort', torque, metric) for law, m in runs.items()})
    add('saturation.time_saturated', 'time in motor saturation', 's',
        {law: _get(m, 'saturation', 'time_saturated') for law, m in runs.items()})
    for j, axis in enumerate(AXES):
        values: dict[str, Any] = {}
        na: dict[str, str] = {}
        for law, m in runs.items():
            layout = layouts.get(law, 'per_axis')
            if layout not in LAYOUTS:
                raise ValueError(f'{law}: lyapunov layout {layout!r} is not one of '
                                 f'{", ".join(LAYOUTS)}')
            if layout == 'none':
                na[law] = 'no Lyapunov function'
            elif layout == 'total' and j > 0:
                na[law] = 'V is not split by axis (total on the roll row)'
            else:
                values[law] = _get(m, 'lyapunov', axis, 'fraction_positive_rate')
        label = f'dV/dt > 0, {axis}' + (' (or total V)' if j == 0 else '')
        add(f'lyapunov.{axis}.fraction_positive_rate', label, 'fraction of updates',
            values, na)
    return rows


def chattering_notes(runs: Mapping[str, Mapping[str, Any]],
                     update_rates: Mapping[str, Optional[float]]) -> list[str]:
    """Name every torque that swings at a large share of the control rate, with its numbers."""
    notes = []
    for law, m in runs.items():
        rate = update_rates.get(law)
        for torque in TORQUES:
            tv = _get(m, 'effort', torque, 'total_variation_rate')
            peak = _get(m, 'effort', torque, 'peak')
            rms = _get(m, 'effort', torque, 'rms')
            if not rate or tv is None or not peak:
                continue
            swings = tv / (2.0 * peak)
            if swings >= SWITCHING_SHARE * rate:
                notes.append(
                    f'{law}: {torque} chatters: total variation {tv:.3g} N m/s with a peak of '
                    f'{peak:.3g} N m (RMS {rms:.3g} N m) is {swings:.0f} full swings per '
                    f'second, {swings / rate:.0%} of the {rate:.0f} Hz updates: the torque '
                    'switches between its extremes at the control rate.')
    return notes


def _cell(row: Mapping[str, Any], law: str) -> str:
    if law in row['na']:
        return 'n/a'
    value = row['values'].get(law)
    if value is None:
        return '–'
    return f'{value:.3g}'


def comparison_markdown(table: Mapping[str, Any]) -> str:
    """Return the Markdown table (and notes) of a :func:`comparison_table` result."""
    laws = table['laws']
    lines = ['| metric | ' + ' | '.join(laws) + ' |', '|---|' + '---|' * len(laws)]
    for row in table['rows']:
        if all(v is None for v in row['values'].values()) and not row['na']:
            continue
        lines.append(f'| {row["label"]} [{row["unit"]}] | '
                     + ' | '.join(_cell(row, law) for law in laws) + ' |')
    lines.append('')
    notes = list(table['notes'])
    for row in table['rows']:
        for law, reason in row['na'].items():
            text = f'{law}: dV/dt n/a: {reason}.'
            if row['key'].startswith('lyapunov.') and text not in notes:
                notes.append(text)
    if notes:
        lines += [f'- {note}' for note in notes] + ['']
    lines.append(table['definitions'])
    return '\n'.join(lines) + '\n'


DEFINITIONS = (
    'Definitions: rise time 10-90 %, settling into a 2 % band of the step, overshoot beyond '
    "the final value (as MATLAB stepinfo); tracking errors r - y after the scenario's "
    "transient; ISE = integral of e^2 dt, ITAE = integral of t |e| dt from the run's start "
    '(error_integrals); chattering = torque total variation per second, '
    'sum |tau[k+1] - tau[k]| / duration per axis over every recorded control update (a '
    'torque flipping between +A and -A at every update of a loop at F Hz scores 2 A F); '
    'saturation = time with a motor command at its voltage limit; dV/dt > 0 = share of '
    "the controller's published dV/dt samples above 1e-9 (each law's own V, so not "
    'comparable across laws in scale, only in sign).')


def comparison_table(runs: Mapping[str, Mapping[str, Any]], layouts: Mapping[str, str],
                     update_rates: Optional[Mapping[str, Optional[float]]] = None,
                     scenario: str = '') -> dict[str, Any]:
    """Return the comparison as a JSON-ready dict: laws, rows, notes, definitions."""
    return _clean({'scenario': scenario, 'laws': list(runs),
                   'layouts': {law: layouts.get(law, 'per_axis') for law in runs},
                   'rows': comparison_rows(runs, layouts),
                   'notes': chattering_notes(runs, update_rates or {}),
                   'definitions': DEFINITIONS})


def _update_rate(t: np.ndarray) -> Optional[float]:
    """Median control updates per second from the control_effort stamps."""
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    return 1.0 / step if step > 0 else None


def compare_bags(bags: Mapping[str, str], outdir: Path | str, layouts: Mapping[str, str], *,
                 scenario: str = '', mode: str = 'auto', transient: float = 1.0,
                 voltage_limits: tuple[float, float] | None = None,
                 axes: Sequence[str] = AXES,
                 runs: Optional[Mapping[str, Mapping[str, Any]]] = None) -> dict[str, Any]:
    """
    Compare the recordings ``{law: bag path}``; write comparison.md/.json and the figures.

    ``runs``: the metrics of each law's recording when the caller has them already
    (:func:`analyze_series` with the same settings; run_scenario's per-run analysis), so
    they are not computed twice; the bags are then read for the figures only.

    Returns the table dict plus ``'figures'`` and ``'markdown'`` (the table's text) and the
    paths written under ``'report'`` and ``'json'``. Raises BagReadError for unreadable bags.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    series = {law: read_bag_series(path) for law, path in bags.items()}
    if runs is None:
        runs = {law: analyze_series(bag, mode=mode, transient=transient,
                                    voltage_limits=voltage_limits)
                for law, bag in series.items()}
    rates = {}
    for law, bag in series.items():
        effort = bag.get('control_effort')
        rates[law] = _update_rate(effort.t) if effort is not None else None
    table = comparison_table(runs, layouts, rates, scenario)
    figures = comparison_figures(list(series.items()), out, axes=axes,
                                 title=f'{scenario}: attitude per law')
    table['figures'] = {name: str(path) for name, path in figures.items()}
    markdown = comparison_markdown(table)
    report, data = out / 'comparison.md', out / 'comparison.json'
    report.write_text(f'# Controller comparison: {scenario}\n\n{markdown}', 'utf8')
    data.write_text(json.dumps(table, indent=2, allow_nan=False) + '\n', 'utf8')
    return {**table, 'markdown': markdown, 'report': str(report), 'json': str(data)}
