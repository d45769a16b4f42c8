"""
The report of a tuning run: Markdown, a convergence figure and a cost landscape.

Headless matplotlib (``Figure`` with the Agg canvas, as the analysis figures). The
landscape is the study's cost on a grid over two tuned parameters, the others held at the
tuned values, evaluated through the same cached objective (so it is resumable too).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from quad_control.study.tuner import TuneResult


def _save(fig: Figure, path: Path) -> str:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return str(path)


def convergence_figure(result: TuneResult, path: Path, popsize_total: int) -> str:
    """Best cost per generation over every evaluated cost (log scale where positive)."""
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    costs = np.array([c for _, c in result.evaluated])
    generation = np.arange(len(costs)) // max(popsize_total, 1)
    ax.plot(generation, costs, '.', color='0.6', ms=3, label='evaluated candidates')
    if result.history:
        ax.plot([h['generation'] for h in result.history], [h['cost'] for h in result.history],
                '-o', color='C0', ms=3, label='best so far')
    if len(costs) and np.all(costs > 0):
        ax.set_yscale('log')
    ax.set_xlabel('generation (0 = initial population)')
    ax.set_ylabel('cost')
    ax.set_title('Differential evolution: convergence')
    ax.legend()
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def spaced(bound: tuple[float, float], size: int) -> np.ndarray:
    """Return ``size`` values over a bound: log-spaced when it spans a decade or more."""
    lo, hi = bound
    if lo > 0 and hi / lo >= 10.0:
        return np.geomspace(lo, hi, size)
    return np.linspace(lo, hi, size)


def landscape_grid(result: TuneResult, bounds: Sequence[tuple[float, float]], size: int,
                   axes: tuple[int, int] = (0, 1)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (u, v, candidates (size*size, P)): a grid over two parameters, others tuned."""
    i, j = axes
    u, v = (spaced(bounds[k], size) for k in (i, j))
    candidates = np.tile(result.x, (size * size, 1))
    uu, vv = np.meshgrid(u, v, indexing='ij')
    candidates[:, i] = uu.ravel()
    candidates[:, j] = vv.ravel()
    return u, v, candidates


def landscape_figure(u: np.ndarray, v: np.ndarray, costs: np.ndarray,
                     names: tuple[str, str], tuned: tuple[float, float],
                     baseline: Optional[tuple[float, float]], path: Path) -> str:
    """Draw the cost over two parameters as filled contours, tuned (and baseline) marked."""
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    grid = costs.reshape(len(u), len(v)).T
    positive = np.all(grid > 0)
    shown = np.log10(grid) if positive else grid
    mesh = ax.contourf(u, v, shown, levels=20, cmap='viridis')
    fig.colorbar(mesh, ax=ax, label='log10 cost' if positive else 'cost')
    ax.plot(*tuned, 'r*', ms=14, label='tuned')
    if baseline is not None:
        ax.plot(*baseline, 'wo', ms=8, mec='k', label="paper's")
    for values, scale in ((u, ax.set_xscale), (v, ax.set_yscale)):
        if values[0] > 0 and values[-1] / values[0] >= 10.0:
            scale('log')
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title('Cost landscape (other parameters at the tuned values)')
    ax.legend(loc='best')
    return _save(fig, path)


def _fmt(value: Any) -> str:
    if value is None:
        return '–'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def _metric_cells(entry: Optional[Mapping[str, Any]], key: str) -> str:
    if entry is None:
        return '–'
    values = entry.get('metrics', {}).get(key)
    if not values:
        return '–'
    known = [v for v in values if v is not None]
    if len(values) == 1:
        return _fmt(values[0])
    worst = max((abs(v) for v in known), default=None)
    return f'worst {_fmt(worst)}, median {_fmt(float(np.median(np.abs(known))))}' \
        if known else 'n/a'


def report_markdown(study: Any, result: TuneResult, baseline: Mapping[str, Any],
                    tuned_entry: Mapping[str, Any], baseline_entry: Optional[Mapping[str, Any]],
                    files: Mapping[str, str], check: Optional[Sequence[Mapping[str, Any]]],
                    command: str) -> str:
    """Return report.md of a tuning run."""
    lines = [f'# Tuning study {study.name}', '', study.description or '', '',
             f'Command: `{command}`', '',
             f'Law `{study.law}`; scenarios: '
             + ', '.join(f'`{s.name}`' for s in study.scenarios) + '; cost = '
             + ' + '.join(f'{w:g} x `{m}`' for m, w in study.cost.items())
             + f' (a metric a run lacks counts {study.missing_penalty:g}).', '']
    if study.robustness is not None:
        r = study.robustness
        how = r.aggregate if r.aggregate != 'quantile' else f'{r.quantile:g} quantile'
        members = ', '.join(f'{k} {d.kind} [{d.a:g}, {d.b:g}]' for k, d in r.members.items())
        lines += [f'Robustness: {r.draws} draws per candidate ({members}); cost = {how} '
                  'over the draws (the same draws for every candidate).', '']
    lines += [f'Differential evolution (scipy, vectorised, seed {study.seed}): '
              f'{result.generations} generations, {result.evaluations} candidates evaluated, '
              f'{result.flown} flown in this run, the rest served from the results file; '
              f'{result.wall_time:.1f} s wall. {result.message}', '',
              '| parameter | bounds | baseline | tuned |', '|---|---|---|---|']
    for name, (lo, hi) in study.parameters.items():
        lines.append(f'| `{name}` | [{lo:g}, {hi:g}] | {_fmt(baseline.get(name))} | '
                     f'{result.parameters[name]:.6g} |')
    lines += ['', '| | baseline | tuned |', '|---|---|---|',
              f'| cost | {_fmt(baseline_entry["cost"]) if baseline_entry else "–"} | '
              f'{_fmt(tuned_entry["cost"])} |']
    for key in tuned_entry.get('metrics', {}):
        if _metric_cells(baseline_entry, key) == _metric_cells(tuned_entry, key) == '–':
            continue  # a metric that does not apply to that scenario
        lines.append(f'| `{key}` | {_metric_cells(baseline_entry, key)} | '
                     f'{_metric_cells(tuned_entry, key)} |')
    lines += ['', '## Files', '']
    lines += [f'- {label}: `{Path(path).name}`' for label, path in files.items()
              if not path.endswith('.png')]
    lines += ['', '## Figures', '']
    lines += [f'![{label}]({Path(path).name})' for label, path in files.items()
              if path.endswith('.png')]
    if check is not None:
        lines += ['', '## Final check: the tuned gains over DDS (lockstep) vs the batched core',
                  '']
        lines += ['| scenario | metrics compared | largest value gap | largest time gap | '
                  'result |', '|---|---|---|---|---|']
        for c in check:
            lines.append(f'| `{Path(c["scenario"]).name}` | {c["compared"]} | '
                         f'{c["largest_value_gap"]:.3g} | {c["largest_time_gap"]:.3g} s | '
                         f'{"equal" if c["ok"] else "DIFFERENT"} |')
            if c.get('error'):
                lines.append(f'  - {c["error"]}')
            bad = [r for r in c['rows'] if not r['ok']]
            lines += [f'  - `{r["metric"]}`: batched {_fmt(r["predicted"])}, DDS '
                      f'{_fmt(r["measured"])}' for r in bad[:10]]
        lines += ['', 'Tolerances: time metrics within one control period (same sample), '
                  'the others 1e-9 (relative above 1).']
    return '\n'.join(lines) + '\n'


def finite_or_none(value: float) -> Optional[float]:
    """JSON-safe float."""
    return value if math.isfinite(value) else None
