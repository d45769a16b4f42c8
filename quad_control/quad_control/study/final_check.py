"""
The final check of a study: a written scenario flown once over DDS equals the batched core.

The scenario file (tuned gains, or a Monte Carlo worst case) is loaded back, flown by the
real nodes in lockstep with the project's scenario runner (recorder, controller, plant as
processes), and its bag analysed exactly as ``run_scenario`` does; the same file is flown
as one vehicle of the batched core and analysed by the same function
(:func:`~quad_control.study.evaluation.scenario_metrics`). Every metric both have is
compared: time metrics (settling, rise, peak, recovery, lags, saturated time) must agree
to within one control period, the crossing found at the same sample, the others to 1e-9
(absolute, or relative to the value when it is larger than 1).
"""

from __future__ import annotations

import math
import os
import shutil
import sys
from typing import Any, Mapping, Optional

import numpy as np
from quad_control.simulation.scenario import load_scenario, Scenario
from quad_control.study.evaluation import ALL_RECORDS, Case, fly_chunk, scenario_metrics
import quad_msgs_util.vehicle_parameters as vehicle_parameters

#: Metric names measured in seconds: compared to the sample, not to 1e-9.
TIME_METRICS = ('rise_time', 'settling_time', 'peak_time', 'recovery_time', 'lag_xcorr',
                'lag_phase', 'time_saturated', 'window', 'window_start', 'window_end',
                't_step', 'duration')
VALUE_TOLERANCE = 1e-9


def predicted_metrics(scenario: Scenario) -> dict[str, Any]:
    """Return the batched core's metrics of ``scenario`` flown as one vehicle."""
    plant = vehicle_parameters.load_vehicle(scenario.vehicle_file)
    controller = vehicle_parameters.load_vehicle(scenario.controller_vehicle_file)
    return fly_chunk([Case(scenario, plant, controller)], ALL_RECORDS)[0]


def compare_metrics(predicted: Mapping[str, Any], measured: Mapping[str, Any],
                    control_period: float) -> list[dict[str, Any]]:
    """Return one row per numeric metric of ``predicted``: both values, gap, tolerance, ok."""
    rows = []
    for key, value in predicted.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if value is None and measured.get(key) is not None:
                rows.append({'metric': key, 'predicted': None, 'measured': measured[key],
                             'gap': None, 'tolerance': None, 'ok': False})
            continue
        other = measured.get(key)
        leaf = key.rsplit('.', 1)[-1]
        tolerance = (control_period if leaf in TIME_METRICS
                     else VALUE_TOLERANCE * max(1.0, abs(float(value))))
        if other is None or isinstance(other, bool) or not isinstance(other, (int, float)):
            rows.append({'metric': key, 'predicted': value, 'measured': other, 'gap': None,
                         'tolerance': tolerance, 'ok': False})
            continue
        gap = abs(float(value) - float(other))
        rows.append({'metric': key, 'predicted': float(value), 'measured': float(other),
                     'gap': gap, 'tolerance': tolerance,
                     'ok': bool(math.isfinite(gap) and gap <= tolerance)})
    return rows


#: Topics whose every sample the metrics use: a bag missing some is flown again.
COMPLETE_TOPICS = ('attitude', 'attitude_reference', 'control_effort', 'motor_command')
#: DDS runs tried for a complete bag (the recorder can drop samples of a fast lockstep run).
ATTEMPTS = 3


class IncompleteBag(RuntimeError):
    """Every attempt's bag lacked samples; the message gives the counts."""


def drop_republished(series: Any) -> int:
    """
    Remove repeated samples of a lockstep bag: same stamp and same values as the one before.

    In lockstep the plant publishes its state again when no command came within
    ``lockstep_timeout`` (a loaded machine) and the controller answers that copy too: one
    more sample with the same stamp and values on every topic (seen: one at 29.814 s of a
    30 s run). Returns how many were removed; the metrics are those of the run without them.
    """
    removed = 0
    for found in list(series.series.values()):
        t = np.asarray(found.t)
        if len(t) < 2:
            continue
        same = np.flatnonzero(np.diff(t) == 0) + 1
        same = [i for i in same if all(
            np.array_equal(values[i], values[i - 1], equal_nan=True)
            for values in found.data.values())]
        if same:
            keep = np.ones(len(t), dtype=bool)
            keep[same] = False
            found.t, found.t_recv = found.t[keep], found.t_recv[keep]
            found.data = {k: v[keep] for k, v in found.data.items()}
            removed += len(same)
    return removed


def bag_problems(series: Any, scenario: Scenario) -> dict[str, str]:
    """
    Return ``{topic: problem}`` of a run's bag; empty when the bag is the whole run.

    Each topic must hold one sample per control update, stamped exactly at the updates'
    times (k control periods, integer nanoseconds).

    Fewer samples: the recorder dropped some; more, or other stamps: messages of another
    run on the same DDS domain reached the recorder. Either way the bag is not this run's.
    """
    expected = round(scenario.duration / scenario.control_period)
    period_ns = round(scenario.control_period * 1e9)
    ns = np.arange(expected, dtype=np.int64) * period_ns
    grid = (ns // 1_000_000_000).astype(np.float64) + 1e-9 * (ns % 1_000_000_000)
    out = {}
    for topic in COMPLETE_TOPICS:
        found = series.get(topic)
        count = len(found) if found is not None else 0
        if count < expected:
            out[topic] = f'{expected - count} of {expected} samples missing'
        elif count > expected:
            out[topic] = f'{count - expected} samples more than {expected} (another run?)'
        elif not np.array_equal(found.t, grid):
            out[topic] = 'stamps off the control updates (another run?)'
    return out


def _clear_run(directory: str) -> None:
    """Remove an earlier run's bag/ and logs/ (and nothing else) so the recorder can write."""
    if not os.path.isdir(directory):
        return
    left = set(os.listdir(directory)) - {'bag', 'logs'}
    if left:
        raise FileExistsError(f'{directory}: holds {sorted(left)[0]}, not only an earlier '
                              'final check run (bag/, logs/); choose another directory')
    shutil.rmtree(directory)


def dds_metrics(scenario: Scenario, outdir: str, composed: bool = False,
                attempts: int = ATTEMPTS) -> tuple[dict[str, Any], int]:
    """
    Fly ``scenario`` over DDS in lockstep into ``outdir``; return its bag's metrics.

    Also returns the number of runs it took: a bag that lost samples (the recorder is a
    best-effort subscriber of a lockstep run going as fast as the CPU allows) is flown again,
    at most ``attempts`` times; then :class:`IncompleteBag`.
    """
    from quad_control.simulation.scenario_runner import ScenarioRun
    from quad_msgs_util.analysis.bag_series import read_bag_series
    controller = vehicle_parameters.load_vehicle(scenario.controller_vehicle_file)
    problems: dict[str, str] = {}
    for attempt in range(1, attempts + 1):
        target = outdir if attempt == 1 else f'{outdir}_attempt{attempt}'
        _clear_run(target)
        bag = ScenarioRun(scenario, target, lockstep=True, composed=composed).run()
        series = read_bag_series(bag)
        repeated = drop_republished(series)
        if repeated:
            sys.stderr.write(f'final check: {target}: {repeated} re-published lockstep '
                             'samples (same stamp, same values) left out\n')
        problems = bag_problems(series, scenario)
        if not problems:
            return scenario_metrics(series, scenario, controller), attempt
        sys.stderr.write(f'final check: {target}: the bag is not the whole run ('
                         + '; '.join(f'{t}: {p}' for t, p in problems.items())
                         + ')' + ('; flying it again\n' if attempt < attempts else '\n'))
    raise IncompleteBag(f'{outdir}: none of {attempts} DDS runs gave a whole bag (last: '
                        + '; '.join(f'{t}: {p}' for t, p in problems.items()) + ')')


def final_check(scenario_file: str, outdir: str, composed: bool = False,
                measured: Optional[Mapping[str, Any]] = None,
                predicted: Optional[Mapping[str, Any]] = None) -> dict[str, Any]:
    """
    Fly ``scenario_file`` over DDS and on the batched core; return the comparison.

    ``{'scenario', 'rows', 'ok', 'largest_value_gap', 'largest_time_gap', 'bag'}``;
    ``measured`` skips the DDS run (metrics of an earlier one); ``predicted`` replaces the
    one-vehicle batched run (the numbers of a larger batch that flew this case).
    """
    scenario = load_scenario(scenario_file)
    if predicted is None:
        predicted = predicted_metrics(scenario)
    runs = 0
    if measured is None:
        os.makedirs(outdir, exist_ok=True)
        measured, runs = dds_metrics(scenario, outdir, composed)
    rows = compare_metrics(predicted, measured, scenario.control_period)
    value_gaps = [r['gap'] for r in rows if r['gap'] is not None
                  and r['metric'].rsplit('.', 1)[-1] not in TIME_METRICS]
    time_gaps = [r['gap'] for r in rows if r['gap'] is not None
                 and r['metric'].rsplit('.', 1)[-1] in TIME_METRICS]
    return {'scenario': scenario_file, 'rows': rows, 'ok': all(r['ok'] for r in rows),
            'compared': len(rows), 'largest_value_gap': max(value_gaps, default=0.0),
            'largest_time_gap': max(time_gaps, default=0.0),
            'bag': os.path.join(outdir, 'bag'), 'dds_runs': runs}


def checked(scenario_file: str, outdir: str, composed: bool = False,
            predicted: Optional[Mapping[str, Any]] = None) -> dict[str, Any]:
    """Return :func:`final_check`, or a failed check saying why when no bag was whole."""
    try:
        return final_check(scenario_file, outdir, composed, predicted=predicted)
    except IncompleteBag as error:
        return {'scenario': scenario_file, 'rows': [], 'ok': False, 'compared': 0,
                'largest_value_gap': 0.0, 'largest_time_gap': 0.0, 'bag': None,
                'dds_runs': ATTEMPTS, 'error': str(error)}
