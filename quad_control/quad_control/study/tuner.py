"""
Gain tuning: scipy's differential evolution over the study's bounds, a generation per batch.

Why differential evolution (``scipy.optimize.differential_evolution``): the costs are
derivative-free quantities (a settling time jumps when an oscillation peak crosses the 2 %
band; overshoot has a kink at 0), so gradient methods are out; the study states box bounds,
which DE takes as they are; with ``vectorized=True`` a whole population arrives in one call,
which is one batch of the batched core (its throughput grows with the batch); it is a global,
population method seeded by one ``rng``; and scipy is already a runtime dependency (the LQR
law's Riccati solve). CMA-ES (pycma) or Bayesian optimisation would each add a dependency
and, for BO, a sequential loop that wastes the batch.

Every candidate goes through :class:`CachedObjective`: looked up in the results file by
its hash first, flown only when new, written before the optimiser sees its cost. That is
what makes a killed study resume to the same result (see results_file).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np
from quad_control.study.evaluation import draw_set, evaluate
from quad_control.study.progress import LineProgress
from quad_control.study.results_file import candidate_key, ResultsFile
from quad_control.study.study_file import applies, Study
from scipy.optimize import differential_evolution


@dataclass
class TuneResult:
    """What a tuning run found and how it got there."""

    names: tuple[str, ...]
    x: np.ndarray
    cost: float
    generations: int
    evaluations: int
    flown: int
    message: str
    wall_time: float
    #: best cost and parameters after each generation (the convergence figure)
    history: list[dict[str, Any]] = field(default_factory=list)
    #: every evaluated candidate in order: (x, cost)
    evaluated: list[tuple[list[float], float]] = field(default_factory=list)

    @property
    def parameters(self) -> dict[str, float]:
        """Return the tuned values by name."""
        return {n: float(v) for n, v in zip(self.names, self.x)}


class CachedObjective:
    """The study's cost of candidates (rows), served from the results file when known."""

    def __init__(self, study: Study, results: ResultsFile,
                 chunk_runner: Optional[Callable[..., Any]] = None,
                 on_batch: Optional[Callable[[int], None]] = None) -> None:
        self.study = study
        self.results = results
        self.chunk_runner = chunk_runner
        self.on_batch = on_batch
        self.draws = draw_set(study)
        self.batches = 0
        self.flown = 0
        self.served = 0
        self.evaluated: list[tuple[list[float], float]] = []

    def costs(self, candidates: np.ndarray) -> np.ndarray:
        """Return the cost of each row of ``candidates`` (M, P)."""
        candidates = np.atleast_2d(np.asarray(candidates, dtype=np.float64))
        keys = [candidate_key(self.study.digest, x) for x in candidates]
        out = np.empty(len(candidates))
        todo = []
        for i, key in enumerate(keys):
            entry = self.results.get(key)
            if entry is None:
                todo.append(i)
            else:
                out[i] = entry['cost']
        self.served += len(candidates) - len(todo)
        if todo:
            unique: dict[str, int] = {}
            for i in todo:
                unique.setdefault(keys[i], i)
            rows = candidates[list(unique.values())]
            costs, details = evaluate(self.study, rows, self.draws, self.chunk_runner)
            entries = []
            for key, x, cost, detail in zip(unique, rows, costs, details):
                entries.append({'key': key, 'x': [float(v) for v in x], 'cost': float(cost),
                                'metrics': _cost_metrics(detail, self.study)})
            self.results.add(entries)
            self.flown += len(entries)
            by_key = {e['key']: e['cost'] for e in entries}
            for i in todo:
                out[i] = by_key[keys[i]]
        self.evaluated.extend((list(map(float, x)), float(c)) for x, c in zip(candidates, out))
        self.batches += 1
        if self.on_batch is not None:
            self.on_batch(self.batches)
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Differential evolution's vectorised call: ``x`` is (P, S), returns (S,)."""
        return self.costs(np.asarray(x).T)


def _cost_metrics(detail: Sequence[Mapping[str, Any]],
                  study: Study) -> dict[str, list[Optional[float]]]:
    """Return the cost's metrics of each run: ``{scenario:metric: [value per draw]}``."""
    scenarios = {s.name: s for s in study.scenarios}
    out: dict[str, list[Optional[float]]] = {}
    for run in detail:
        for metric in study.cost:
            if not applies(metric, scenarios[run['scenario']]):
                continue
            value = run.get(metric)
            out.setdefault(f'{run["scenario"]}:{metric}', []).append(
                None if value is None else float(value))
    return out


def tune(study: Study, results_path: str, chunk_runner: Optional[Callable[..., Any]] = None,
         progress: bool = True, on_batch: Optional[Callable[[int], None]] = None
         ) -> TuneResult:
    """Run the study's differential evolution; return the best candidate and its history."""
    results = ResultsFile(results_path, study.digest, study.names)
    objective = CachedObjective(study, results, chunk_runner, on_batch)
    options = study.optimizer
    popsize = int(options['popsize'])
    maxiter = int(options['maxiter'])
    bar = LineProgress(f'tune {study.name}', maxiter + 1, enabled=progress)
    history: list[dict[str, Any]] = []
    started = time.monotonic()

    def callback(intermediate_result: Any) -> None:
        history.append({'generation': len(history) + 1, 'cost': float(intermediate_result.fun),
                        'x': [float(v) for v in intermediate_result.x],
                        'evaluations': len(objective.evaluated)})
        bar.update(len(history) + 1, f'best {intermediate_result.fun:.6g}, '
                   f'{objective.flown} flown, {objective.served} cached')

    found = differential_evolution(
        objective, study.bounds, vectorized=True, updating='deferred',
        rng=np.random.default_rng([study.seed, 0xDE]), popsize=popsize, maxiter=maxiter,
        tol=float(options['tol']), atol=float(options['atol']),
        mutation=float(options['mutation']), recombination=float(options['recombination']),
        polish=False, init='latinhypercube', callback=callback)
    bar.close(f'best cost {found.fun:.6g} after {len(history)} generations, '
              f'{objective.flown} candidates flown, {objective.served} from the results file')
    return TuneResult(names=study.names, x=np.asarray(found.x, dtype=np.float64),
                      cost=float(found.fun), generations=len(history),
                      evaluations=len(objective.evaluated), flown=objective.flown,
                      message=str(found.message), wall_time=time.monotonic() - started,
                      history=history, evaluated=objective.evaluated)
