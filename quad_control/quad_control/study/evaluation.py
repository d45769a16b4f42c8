"""
Cost of candidates on the batched core: candidates x draws x scenarios flown as batches.

The pipeline, pure and deterministic (same study, same candidates -> same numbers):

1. :func:`draw_set` draws the study's robustness set once (N draws, seeded): every
   candidate meets the same N draws (common random numbers), so a candidate's cost is a
   function of its parameters alone and can be cached by their hash.
2. :func:`vehicle_cases` turns (candidate, draw, scenario) into one vehicle of a batch: the
   scenario with the tuned gains, the drawn plant (the controller keeps the nominal model:
   robustness to model error), the drawn initial attitude and pulse.
3. :func:`fly_cases` flies the cases of one scenario in chunks of ``batch_size`` vehicles on
   :class:`~quad_control.simulation.batched_closed_loop.BatchedClosedLoop` and computes each
   vehicle's metrics with the analysis every run report uses
   (:func:`~quad_msgs_util.analysis.report.analyze_series` on the vehicle's samples laid out as
   the topics of a bag, same settings as ``run_scenario``): one definition of every metric.
4. :func:`cost_of` weighs the metrics; :func:`aggregate` combines a candidate's draws.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import hashlib
import math
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np

from quad_control.simulation.batched_closed_loop import BatchedLog, closed_loop_from_scenarios
from quad_control.simulation.scenario import Scenario
from quad_control.study.study_file import applies, Distribution, Study
from quad_msgs_util.analysis.bag_series import BagSeries, Series
from quad_msgs_util.analysis.report import analyze_series, flatten
import quad_msgs_util.analysis.tracking_metrics as tracking_module
from quad_msgs_util.interface import MESSAGE_TYPES
import quad_msgs_util.vehicle_parameters as vehicle_parameters
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.disturbance import TorquePulse

NS = 1_000_000_000
#: What each metric group needs recorded by the batched loop.
RECORDS_FOR = {'step': ('angles', 'reference'), 'tracking': ('angles', 'reference'),
               'regulation': ('angles', 'reference'), 'errors': ('angles', 'reference'),
               'effort': ('torque', 'thrust'), 'saturation': ('voltages',)}
#: Everything the metrics of a report can use (the final check records all of it).
ALL_RECORDS = ('angles', 'reference', 'torque', 'thrust', 'voltages')


@dataclass(frozen=True)
class Case:
    """One vehicle of a batch: what it flies and with which plant and controller model."""

    scenario: Scenario
    plant: VehicleParameters
    controller: VehicleParameters
    fuzzy_scales: Optional[Mapping[str, Mapping[str, float]]] = None


def draw_set(study: Study) -> list[dict[str, float]]:
    """Return the N draws of the robustness set (one nominal draw without one), seeded."""
    robust = study.robustness
    if robust is None:
        return [{}]
    rng = np.random.default_rng([study.seed, 0x0D12A5])  # draws: own stream of the seed
    draws: list[dict[str, float]] = [{} for _ in range(robust.draws)]
    for name in sorted(robust.members):  # sorted: the order of keys in the file is not data
        spec: Distribution = robust.members[name]
        if spec.kind == 'range':
            values = rng.uniform(spec.a, spec.b, robust.draws)
        else:
            values = rng.normal(spec.a, spec.b, robust.draws)
        for draw, value in zip(draws, values):
            draw[name] = float(value)
    return draws


def drawn_vehicle(vehicle: VehicleParameters, draw: Mapping[str, float]) -> VehicleParameters:
    """Return the plant of one draw: factors on inertia, motor constants, b and d."""
    out = vehicle
    if 'inertia' in draw:
        out = out.scaled_inertia(draw['inertia'])
    axes = {f'inertia_{a}': getattr(out, f'inertia_{a}') * draw[f'inertia_{a}']
            for a in ('xx', 'yy', 'zz') if f'inertia_{a}' in draw}
    if axes:
        out = replace(out, **axes)
    motor = {k: getattr(out.motor, k) * draw[k]
             for k in ('torque_constant', 'back_emf_constant', 'resistance') if k in draw}
    if motor:
        out = replace(out, motor=replace(out.motor, **motor))
    if 'b' in draw or 'd' in draw:
        out = replace(out, thrust_model='tabulated',
                      tabulated_thrust_coefficient=out.thrust_coefficient * draw.get('b', 1.0),
                      tabulated_drag_coefficient=out.drag_coefficient * draw.get('d', 1.0))
    return out


def drawn_scenario(scenario: Scenario, draw: Mapping[str, float],
                   window: tuple[float, float]) -> Scenario:
    """Return the scenario of one draw: initial attitude offsets [deg] and a torque pulse."""
    changes: dict[str, Any] = {}
    offsets = [draw.get(f'initial_{a}_deg') for a in ('roll', 'pitch', 'yaw')]
    if any(o is not None for o in offsets):
        # in degrees, as a scenario file holds it: a written-out case loads to the same
        changes['initial_attitude'] = tuple(
            math.radians(math.degrees(base) + (o or 0.0)) if o is not None else base
            for base, o in zip(scenario.initial_attitude, offsets))
    torque = [draw.get(f'disturbance_{a}') for a in 'xyz']
    if any(t is not None for t in torque):
        changes['disturbance'] = TorquePulse(window[0], window[1],
                                             tuple(t or 0.0 for t in torque))
    return replace(scenario, **changes) if changes else scenario


def with_parameters(scenario: Scenario, study_law: str, names: Sequence[str],
                    values: Sequence[float]) -> tuple[Scenario, Optional[dict[str, Any]]]:
    """Return the scenario flown by the study's law with ``values``, and its fuzzy scales."""
    s = scenario if scenario.controller == study_law else replace(scenario,
                                                                  controller=study_law)
    given = dict(zip(names, (float(v) for v in values)))
    if study_law == 'lyapunov':
        gains = tuple(given.get(k, g) for k, g in zip(('k1', 'k2', 'k3'), s.gains))
        return replace(s, gains=gains), None
    if study_law == 'fuzzy':
        scales: dict[str, dict[str, float]] = {}
        for name, value in given.items():
            axis, key = name.split('.')
            scales.setdefault(axis, {})[key] = value
        return s, scales
    return replace(s, law_parameters={**s.law_parameters, **given}), None


def vehicle_cases(study: Study, scenario: Scenario, candidates: np.ndarray,
                  draws: Sequence[Mapping[str, float]]) -> list[Case]:
    """Return the cases (candidate-major, then draw) of one scenario."""
    nominal = vehicle_parameters.load_vehicle(scenario.vehicle_file)
    controller = vehicle_parameters.load_vehicle(scenario.controller_vehicle_file)
    window = study.robustness.disturbance_window if study.robustness else (5.0, 0.2)
    plants = [drawn_vehicle(nominal, d) for d in draws]
    cases = []
    for x in np.atleast_2d(candidates):
        tuned, scales = with_parameters(scenario, study.law, study.names, x)
        for draw, plant in zip(draws, plants):
            cases.append(Case(drawn_scenario(tuned, draw, window), plant, controller, scales))
    return cases


def records_for(metrics: Sequence[str]) -> tuple[str, ...]:
    """Return what the batched loop must record for ``metrics``."""
    out: list[str] = []
    for metric in metrics:
        for name in RECORDS_FOR[metric.split('.')[0]]:
            if name not in out:
                out.append(name)
    return tuple(out)


def _series(topic: str, t: np.ndarray, data: dict[str, np.ndarray]) -> Series:
    return Series('/' + topic, MESSAGE_TYPES[topic], t, t, data, 'header')


def vehicle_series(log: BatchedLog, j: int, label: str = 'batched') -> BagSeries:
    """
    Return vehicle ``j`` of a batched log as the topics of its bag (what a run records).

    Times are the header stamps' seconds as a bag reader makes them (``sec + 1e-9 nanosec``
    of the integer-nanosecond stamps); attitude and attitude_reference (Vector3Stamped),
    control_effort (thrust on force.z, torques) and motor_command (voltages as effort).
    """
    ns = np.rint(log.times * 1e9).astype(np.int64)
    t = (ns // NS).astype(np.float64) + 1e-9 * (ns % NS).astype(np.float64)
    series: dict[str, Series] = {}
    arrays = log.arrays
    if 'angles' in arrays:
        series['attitude'] = _series('attitude', t, {'value': arrays['angles'][:, :, j]})
    if 'reference' in arrays:
        series['attitude_reference'] = _series('attitude_reference', t,
                                               {'value': arrays['reference'][:, :, j]})
    if 'torque' in arrays:
        force = np.zeros((len(t), 3))
        force[:, 2] = arrays['thrust'][:, 0, j] if 'thrust' in arrays else np.nan
        series['control_effort'] = _series('control_effort', t, {
            'force': force, 'torque': arrays['torque'][:, :, j]})
    if 'voltages' in arrays:
        series['motor_command'] = _series('motor_command', t,
                                          {'effort': arrays['voltages'][:, :, j]})
    return BagSeries([Path(label)], '/', series, [])


class _SameReferenceFrequency:
    """
    ``tracking_metrics.dominant_frequency`` remembered per (times, reference) samples.

    The reference's dominant frequency (a least-squares scan, ~0.6 s per axis of a 63 s
    run) depends on the reference samples alone, which every vehicle of a scenario shares;
    computed once per distinct input, it is the same function with the same result.
    """

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.known: dict[tuple[bytes, bytes, tuple[Any, ...]], Any] = {}

    def __call__(self, t: np.ndarray, r: np.ndarray, *args: Any) -> Any:
        key = (hashlib.sha256(np.ascontiguousarray(t).tobytes()).digest(),
               hashlib.sha256(np.ascontiguousarray(r).tobytes()).digest(), args)
        if key not in self.known:
            if len(self.known) > 64:
                self.known.clear()
            self.known[key] = self.function(t, r, *args)
        return self.known[key]


def scenario_metrics(series: BagSeries, scenario: Scenario,
                     controller: VehicleParameters) -> dict[str, Any]:
    """Return the flat metrics of one run, with run_scenario's analysis settings."""
    motor = controller.motor
    plain = tracking_module.dominant_frequency
    tracking_module.dominant_frequency = _FREQUENCY
    try:
        results = analyze_series(series, mode=scenario.analysis, transient=scenario.transient,
                                 voltage_limits=(motor.voltage_min, motor.voltage_max))
    finally:
        tracking_module.dominant_frequency = plain
    return flatten({k: results[k] for k in ('step', 'tracking', 'regulation', 'errors',
                                            'effort', 'saturation') if results.get(k)})


_FREQUENCY = _SameReferenceFrequency(tracking_module.dominant_frequency)


def fly_cases(cases: Sequence[Case], metrics: Sequence[str], batch_size: int,
              fuzzy_file: Optional[str] = None, records: Optional[Sequence[str]] = None
              ) -> list[dict[str, Any]]:
    """Fly ``cases`` (one scenario's) in chunks; return each vehicle's flat metrics."""
    record = tuple(records) if records is not None else records_for(metrics)
    out: list[dict[str, Any]] = []
    for start in range(0, len(cases), batch_size):
        chunk = cases[start:start + batch_size]
        out.extend(fly_chunk(chunk, record))
    return out


def fly_chunk(chunk: Sequence[Case], record: Sequence[str]) -> list[dict[str, Any]]:
    """Fly one batch of cases; return each vehicle's flat metrics (a task of a scheduler)."""
    scales = [c.fuzzy_scales for c in chunk]
    loop = closed_loop_from_scenarios(
        [c.scenario for c in chunk], plant_vehicles=[c.plant for c in chunk],
        controller_vehicles=[c.controller for c in chunk],
        fuzzy_scales=scales if any(s for s in scales) else None)
    log = loop.run(chunk[0].scenario.duration, record=record)
    return [scenario_metrics(vehicle_series(log, j), c.scenario, c.controller)
            for j, c in enumerate(chunk)]


def cost_of(metrics: Mapping[str, Any], weights: Mapping[str, float],
            penalty: float, scenario: Optional[Scenario] = None) -> float:
    """
    Return the weighted sum of |metric| over the metrics that apply to ``scenario``.

    Without a scenario every metric applies; a metric that applies and that the run does
    not have (a step that never settled) counts ``penalty``.
    """
    total = 0.0
    for name, weight in weights.items():
        if scenario is not None and not applies(name, scenario):
            continue
        value = metrics.get(name)
        if value is None or not math.isfinite(value):
            value = penalty
        total += weight * abs(float(value))
    return total


def aggregate(costs: np.ndarray, study: Study) -> float:
    """Combine one candidate's draw costs: worst, a quantile or the mean (study file)."""
    robust = study.robustness
    if robust is None or robust.aggregate == 'worst':
        return float(np.max(costs))
    if robust.aggregate == 'mean':
        return float(np.mean(costs))
    return float(np.quantile(costs, robust.quantile))


def evaluate(study: Study, candidates: np.ndarray,
             draws: Optional[Sequence[Mapping[str, float]]] = None,
             chunk_runner: Any = None, on_chunk: Optional[Callable[[int, int], None]] = None,
             record: Optional[Sequence[str]] = None
             ) -> tuple[np.ndarray, list[list[dict[str, Any]]]]:
    """
    Return (costs (M,), per-candidate lists of per-(scenario, draw) flat metrics).

    The cost of a draw is the sum over the scenarios of the weighted metrics; the draws
    are combined by :func:`aggregate`. ``chunk_runner(chunks, record)`` may fly the chunks
    elsewhere (Dask); default: here, in order, calling ``on_chunk(done, total)`` after each.
    ``record``: what the loop records (default: what the cost and the criteria need).
    """
    candidates = np.atleast_2d(np.asarray(candidates, dtype=np.float64))
    draws = draw_set(study) if draws is None else list(draws)
    m, d = len(candidates), len(draws)
    per_case = np.zeros((m, d))
    details: list[list[dict[str, Any]]] = [[] for _ in range(m)]
    if record is None:  # what the cost and the criteria need, no more (memory)
        record = records_for(list(study.cost) + list(study.success))
    for scenario in study.scenarios:
        cases = vehicle_cases(study, scenario, candidates, draws)
        chunks = [cases[i:i + study.batch_size]
                  for i in range(0, len(cases), study.batch_size)]
        if chunk_runner is None:
            results = []
            for chunk in chunks:
                results.append(fly_chunk(chunk, record))
                if on_chunk is not None:
                    on_chunk(len(results), len(chunks))
        else:
            results = chunk_runner(chunks, record)
        flat = [metrics for result in results for metrics in result]
        for k, metrics in enumerate(flat):
            i, j = divmod(k, d)
            per_case[i, j] += cost_of(metrics, study.cost, study.missing_penalty, scenario)
            details[i].append({'scenario': scenario.name, 'draw': j, **metrics})
    costs = np.array([aggregate(per_case[i], study) for i in range(m)])
    return costs, details
