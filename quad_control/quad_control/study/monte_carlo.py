"""
Monte Carlo robustness of given constants: N draws of the study's robustness set.

Pure (no ROS): the draws are flown on the batched core, each draw's metrics computed by the
analysis every report uses, a draw succeeds when every ``success`` bound of the study holds
on every scenario (a metric the run does not have fails its bound), and the worst draws
(highest study cost) are written out as scenario files (with their drawn vehicle files)
that ``run_scenario`` flies over DDS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from quad_control.study.evaluation import (ALL_RECORDS, cost_of, draw_set, drawn_scenario,
                                           drawn_vehicle, evaluate, with_parameters)
from quad_control.study.results_file import candidate_key, ResultsFile
from quad_control.study.scenario_files import write_case
from quad_control.study.study_file import applies, Study
import quad_msgs_util.vehicle_parameters as vehicle_parameters


@dataclass
class MonteCarloResult:
    """Per-draw outcome of N draws."""

    values: dict[str, float]
    draws: list[dict[str, float]]
    #: per draw: {scenario name: flat metrics}
    metrics: list[dict[str, dict[str, Any]]]
    costs: np.ndarray
    success: np.ndarray
    #: per draw: the criteria it failed, as 'scenario:metric'
    failures: list[list[str]] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        """Return the share of draws meeting every criterion."""
        return float(np.mean(self.success)) if len(self.success) else float('nan')

    def worst(self, count: int) -> list[int]:
        """Return the indices of the ``count`` highest-cost draws, worst first."""
        order = np.argsort(-self.costs, kind='stable')
        return [int(i) for i in order[:count]]


Bounds = Mapping[str, tuple[Optional[float], Optional[float]]]


def meets(metrics: Mapping[str, Any], bounds: Bounds) -> list[str]:
    """Return the criteria ``metrics`` fails (a missing metric fails)."""
    failed = []
    for name, (low, high) in bounds.items():
        value = metrics.get(name)
        if value is None or not math.isfinite(value):
            failed.append(name)
        elif (low is not None and value < low) or (high is not None and value > high):
            failed.append(name)
    return failed


def monte_carlo(study: Study, values: Mapping[str, float], draws: Optional[int] = None,
                chunk_runner: Any = None,
                on_chunk: Optional[Callable[[int, int], None]] = None,
                results_path: Optional[str] = None) -> MonteCarloResult:
    """
    Fly the study's robustness set (``draws`` overrides N) with the given constants.

    With ``results_path`` every group of ``batch_size`` draws is appended to a results file
    (:mod:`~quad_control.study.results_file`, keyed by the study, N, the constants and the
    draw's index) as soon as it is flown: a killed run resumes with the draws not yet
    there and gives the uninterrupted numbers. ``on_chunk(done, total)`` after each group.
    """
    if study.robustness is None:
        raise ValueError(f'{study.path}: robustness: missing; monte_carlo draws from the '
                         'robustness set')
    if draws is not None:
        from dataclasses import replace
        study = replace(study, robustness=replace(study.robustness, draws=int(draws)))
    sample = draw_set(study)
    x = np.array([[values[n] for n in study.names]], dtype=np.float64)
    # the draws depend on N (one stream per member, N values each), so N is in the digest
    digest = hashlib.sha256(f'{study.digest}:monte_carlo:{len(sample)}'.encode()).hexdigest()
    results = ResultsFile(results_path, digest, study.names) if results_path else None

    def key(index: int) -> str:
        return candidate_key(digest, [*x[0], float(index)])

    per_draw: list[dict[str, dict[str, Any]]] = [{} for _ in sample]
    pending = []
    for index in range(len(sample)):
        entry = results.get(key(index)) if results is not None else None
        if entry is None:
            pending.append(index)
        else:
            per_draw[index] = entry['metrics']
    group = max(1, study.batch_size)
    groups = [pending[i:i + group] for i in range(0, len(pending), group)]
    for done, indices in enumerate(groups, start=1):
        # everything a report has, so a worst case rerun over DDS is compared on every metric
        _, details = evaluate(study, x, [sample[i] for i in indices], chunk_runner, None,
                              ALL_RECORDS)
        for run in details[0]:
            metrics = {k: v for k, v in run.items() if k not in ('scenario', 'draw')}
            per_draw[indices[run['draw']]][run['scenario']] = metrics
        if results is not None:
            results.add([{'key': key(i), 'x': [float(v) for v in x[0]], 'draw': i,
                          'metrics': per_draw[i]} for i in indices])
        if on_chunk is not None:
            on_chunk(done, len(groups))
    scenarios = {s.name: s for s in study.scenarios}
    costs = np.array([sum(cost_of(m, study.cost, study.missing_penalty, scenarios[s])
                          for s, m in d.items()) for d in per_draw])
    failures = [[f'{s}:{name}' for s, m in d.items()
                 for name in meets(m, {k: b for k, b in study.success.items()
                                       if applies(k, scenarios[s])})]
                for d in per_draw]
    success = np.array([not f for f in failures])
    return MonteCarloResult(dict(values), sample, per_draw, costs, success, failures)


def write_worst_cases(study: Study, result: MonteCarloResult, count: int,
                      directory: str) -> list[dict[str, Any]]:
    """Write the ``count`` worst draws as scenario files; return what was written."""
    out = []
    window = study.robustness.disturbance_window if study.robustness else (5.0, 0.2)
    for rank, index in enumerate(result.worst(count), start=1):
        draw = result.draws[index]
        for scenario in study.scenarios:
            tuned, _ = with_parameters(scenario, study.law, study.names,
                                       [result.values[n] for n in study.names])
            case = drawn_scenario(tuned, draw, window)
            plant = drawn_vehicle(vehicle_parameters.load_vehicle(scenario.vehicle_file), draw)
            name = f'worst{rank}_{scenario.name}'
            path = write_case(directory, name, case, plant,
                              comment=f'Monte Carlo worst case {rank} (draw {index}, cost '
                              f'{result.costs[index]:.6g}) of study {study.name}: {draw}')
            out.append({'rank': rank, 'draw': index, 'scenario': scenario.name,
                        'file': path, 'cost': float(result.costs[index]),
                        'metrics': result.metrics[index][scenario.name]})
    return out


def distribution_figure(study: Study, result: MonteCarloResult, path: Path) -> Optional[str]:
    """Histograms of the cost's and the criteria's metrics over the draws, bounds marked."""
    names = list(dict.fromkeys([*study.success, *study.cost]))
    panels = [(s.name, n) for s in study.scenarios for n in names]
    if not panels:
        return None
    columns = min(3, len(panels))
    rows = math.ceil(len(panels) / columns)
    fig = Figure(figsize=(4.2 * columns, 3.0 * rows))
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False)).ravel()
    for ax, (scenario, name) in zip(axes, panels):
        values = [m.get(scenario, {}).get(name) for m in result.metrics]
        known = np.array([v for v in values if v is not None and math.isfinite(v)])
        missing = len(values) - len(known)
        if len(known):
            ax.hist(known, bins=min(30, max(5, len(known) // 4)), color='C0', alpha=0.8)
        low, high = study.success.get(name, (None, None))
        for bound in (low, high):
            if bound is not None:
                ax.axvline(bound, color='C3', ls='--', lw=1.2)
        ax.set_title(f'{scenario}\n{name}' + (f' ({missing} n/a)' if missing else ''),
                     fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    FigureCanvasAgg(fig)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return str(path)


def report_markdown(study: Study, result: MonteCarloResult, worst: Sequence[Mapping[str, Any]],
                    figure: Optional[str], checks: Sequence[Mapping[str, Any]],
                    command: str, wall: float) -> str:
    """Return the Markdown report of a Monte Carlo run."""
    r = study.robustness
    members = ', '.join(f'{k} {d.kind} [{d.a:g}, {d.b:g}]' for k, d in r.members.items()) \
        if r else ''
    given = ', '.join(f'`{k}` = {v:.6g}' for k, v in result.values.items())
    criteria = ', '.join(
        f'`{n}` ' + ' and '.join(t for t in (f'>= {lo:g}' if lo is not None else '',
                                             f'<= {hi:g}' if hi is not None else '') if t)
        for n, (lo, hi) in study.success.items())
    lines = [f'# Monte Carlo: study {study.name}', '', f'Command: `{command}`', '',
             f'Law `{study.law}` with {given}; {len(result.draws)} draws of {members} '
             f'(seed {study.seed}); {wall:.1f} s wall.', '',
             f'**Success rate: {result.success_rate:.1%}** ({int(result.success.sum())} of '
             f'{len(result.success)}) by: {criteria}', '']
    counts: dict[str, int] = {}
    for failed in result.failures:
        for name in failed:
            counts[name] = counts.get(name, 0) + 1
    if counts:
        lines += ['| criterion failed | draws |', '|---|---|']
        lines += [f'| `{n}` | {c} |' for n, c in sorted(counts.items(), key=lambda t: -t[1])]
        lines.append('')
    lines += [f'Cost over the draws: median {np.median(result.costs):.6g}, worst '
              f'{np.max(result.costs):.6g}.', '']
    if figure:
        lines += [f'![metric distributions]({Path(figure).name})', '']
    if worst:
        lines += ['## Worst cases (scenario files; `run_scenario FILE` flies them over DDS)',
                  '', '| rank | draw | scenario file | cost |', '|---|---|---|---|']
        lines += [f'| {w["rank"]} | {w["draw"]} | `{Path(w["file"]).name}` | '
                  f'{w["cost"]:.6g} |' for w in worst]
        lines.append('')
    if checks:
        lines += ['## Worst cases rerun over DDS (lockstep) vs the Monte Carlo batch', '',
                  '| scenario file | metrics compared | largest value gap | largest time gap | '
                  'result |', '|---|---|---|---|---|']
        lines += [f'| `{Path(c["scenario"]).name}` | {c["compared"]} | '
                  f'{c["largest_value_gap"]:.3g} | {c["largest_time_gap"]:.3g} s | '
                  f'{"equal" if c["ok"] else "DIFFERENT"} |' for c in checks]
        lines.append('')
    return '\n'.join(lines) + '\n'


def worst_case_path(directory: str, rank: int, scenario: str) -> str:
    """Return the file :func:`write_worst_cases` writes for a rank and scenario."""
    return os.path.join(directory, f'worst{rank}_{scenario}.yaml')
