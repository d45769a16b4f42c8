"""
Study files: what ``tune`` and ``monte_carlo`` fly, vary and score, validated before any work.

A study is data (YAML, read by the project's bounded reader). Every problem is reported as
ONE line naming the file, the key and what is allowed, before a single vehicle flies: an
unknown parameter, an empty or inverted bound, a metric the analysis does not have, N = 0.
Pure: no ROS, no simulation; the scenarios named are loaded (and so checked) here too.

::

    name: paper_step_gains
    scenarios: [../scenarios/paper_roll_step_lyapunov.yaml]   # relative to this file
    law: lyapunov                 # default: the scenarios' controller
    parameters:                   # what is tuned: name: [low, high]
      k1: [0.01, 0.5]
    cost:                         # weighted sum of metrics (names as in metrics.json;
                                  # step metrics score step scenarios, tracking ones
                                  # tracking scenarios: see applies)
      step.roll.settling_time: 1.0
      errors.roll.ise: 10.0
    missing_penalty: 1000.0       # a metric a run does not have (never settled) counts this
    robustness:                   # optional: N draws per candidate, the same N for all
      draws: 8
      aggregate: worst            # worst | quantile | mean over the draws
      quantile: 0.9               # with aggregate: quantile
      inertia: {range: [0.7, 1.3]}        # a factor; or {normal: [mean, std]}
      initial_roll_deg: {normal: [0.0, 5.0]}
    success:                      # monte_carlo: a draw succeeds when every bound holds
      step.roll.overshoot_pct: {max: 20.0}
    optimizer: {popsize: 10, maxiter: 20, tol: 0.0}
    seed: 1

Tunable parameters by law: ``k1 k2 k3`` (lyapunov); ``<axis>.<e|e_dot|u>`` (fuzzy: the
scale of that variable's universe and sets, :mod:`quad_control.batched.fuzzy_lyapunov`);
the law table names (``lqr.roll_q_angle``, ``pid.roll_rate_p``, ...) for lqr and pid.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import hashlib
import json
import math
import os
from typing import Any, Mapping, Optional

from quad_control.attitude_controller import TABLE_LAWS
from quad_control.batched.fuzzy_lyapunov import AXES as FUZZY_AXES, SCALE_KEYS
from quad_control.simulation.batched_closed_loop import BATCHED_LAWS
from quad_control.simulation.scenario import load_scenario, Scenario, ScenarioError
from quad_msgs_util.interface import AXIS_NAMES as AXES
from quad_msgs_util.yaml_reader import read_yaml

KEYS = ('name', 'description', 'scenarios', 'law', 'parameters', 'cost', 'missing_penalty',
        'robustness', 'success', 'optimizer', 'seed', 'batch_size')
#: The Lyapunov law's gains, as the controller node names them (> 0, at most 100).
LYAPUNOV_GAINS = ('k1', 'k2', 'k3')
GAIN_RANGE = (1e-6, 100.0)
#: Fuzzy scales: a dilation of a variable's universe and sets; kept within this range.
SCALE_RANGE = (1e-3, 1e3)
EFFORT_AXES = ('thrust', 'tau_x', 'tau_y', 'tau_z')
#: Every metric a cost or a success criterion may name: the keys of the per-run analysis
#: (metrics.json, ``analyze_series``) that the batched core can produce.
METRICS: tuple[str, ...] = tuple(
    [f'step.{a}.{m}' for a in AXES for m in ('rise_time', 'settling_time', 'overshoot_pct',
                                             'steady_state_error', 'peak_time')]
    + [f'tracking.{a}.{m}' for a in AXES for m in ('rms_error', 'max_error', 'mean_error')]
    + [f'regulation.{a}.{m}' for a in AXES for m in ('peak_error', 'recovery_time',
                                                     'final_error')]
    + [f'errors.{a}.{m}' for a in AXES for m in ('ise', 'iae', 'itae')]
    + [f'effort.{a}.{m}' for a in EFFORT_AXES for m in ('rms', 'peak', 'total_variation_rate')]
    + ['saturation.time_saturated', 'saturation.fraction'])
#: Robustness set members: what each draw changes (factors multiply the plant's nominal).
FACTORS = ('inertia', 'inertia_xx', 'inertia_yy', 'inertia_zz', 'torque_constant',
           'back_emf_constant', 'resistance', 'b', 'd')
OFFSETS = ('initial_roll_deg', 'initial_pitch_deg', 'initial_yaw_deg',
           'disturbance_x', 'disturbance_y', 'disturbance_z')
ROBUST_KEYS = ('draws', 'aggregate', 'quantile', 'disturbance_window', *FACTORS, *OFFSETS)
AGGREGATES = ('worst', 'quantile', 'mean')
DISTRIBUTIONS = ('range', 'normal')
OPTIMIZER_KEYS = {'popsize': (int, 1, 1000), 'maxiter': (int, 1, 100000),
                  'tol': (float, 0.0, 1e6), 'atol': (float, 0.0, 1e12),
                  'recombination': (float, 0.0, 1.0), 'mutation': (float, 0.0, 2.0)}
OPTIMIZER_DEFAULTS = {'popsize': 10, 'maxiter': 30, 'tol': 0.0, 'atol': 0.0,
                      'recombination': 0.7, 'mutation': 0.7}
MAX_DRAWS = 1_000_000


class StudyError(ValueError):
    """A study file that cannot be run; the message is one line naming the key."""


@dataclass(frozen=True)
class Distribution:
    """One robustness member: uniform over ``[a, b]`` (range) or normal (mean a, std b)."""

    kind: str
    a: float
    b: float


@dataclass(frozen=True)
class Robustness:
    """N draws per candidate and how their costs combine."""

    draws: int
    aggregate: str
    quantile: float
    members: Mapping[str, Distribution]
    #: (start, duration) [s] of the torque pulse the disturbance_* members set
    disturbance_window: tuple[float, float] = (5.0, 0.2)


@dataclass(frozen=True)
class Study:
    """A validated study."""

    name: str
    path: str
    description: str
    scenarios: tuple[Scenario, ...]
    law: str
    parameters: Mapping[str, tuple[float, float]]
    cost: Mapping[str, float]
    missing_penalty: float
    robustness: Optional[Robustness]
    success: Mapping[str, tuple[Optional[float], Optional[float]]]
    optimizer: Mapping[str, float]
    seed: int
    batch_size: int
    #: sha256 of what decides a candidate's cost (everything but optimizer and success)
    digest: str = field(default='')

    @property
    def names(self) -> tuple[str, ...]:
        """Return the tuned parameters in order (the optimiser's vector)."""
        return tuple(self.parameters)

    @property
    def bounds(self) -> list[tuple[float, float]]:
        """Return the bounds in the order of :attr:`names`."""
        return [self.parameters[n] for n in self.names]


def applies(metric: str, scenario: Scenario) -> bool:
    """
    Tell whether ``metric`` counts for ``scenario``.

    Step and regulation metrics count in step scenarios, tracking metrics in tracking
    ones, the others (errors, effort, saturation) in all: in a study of a step and a
    tracking task the step's settling time scores the step alone. A metric that applies
    and is missing (never settled) costs the penalty.
    """
    group = metric.split('.')[0]
    if group in ('step', 'regulation'):
        return scenario.analysis == 'step'
    if group == 'tracking':
        return scenario.analysis == 'tracking'
    return True


def _fail(path: str, key: str, message: str) -> StudyError:
    return StudyError(f'{path}: {key}: {message}')


def _finite(value: Any) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _number(value: Any, path: str, key: str, low: Optional[float] = None,
            high: Optional[float] = None, integer: bool = False) -> float:
    kind = 'an integer' if integer else 'a finite number'
    limits = ' in [{}, {}]'.format(low, high) if low is not None and high is not None else ''
    if integer and (isinstance(value, bool) or not isinstance(value, int)):
        raise _fail(path, key, f'{value!r}: must be {kind}{limits}')
    if not _finite(value):
        raise _fail(path, key, f'{value!r}: must be {kind}{limits}')
    if (low is not None and value < low) or (high is not None and value > high):
        raise _fail(path, key, f'{value}: must be {kind}{limits}')
    return float(value)


def law_parameters(law: str) -> dict[str, tuple[float, float]]:
    """Return the tunable parameters of ``law`` with the range each may be bounded within."""
    if law == 'lyapunov':
        return dict.fromkeys(LYAPUNOV_GAINS, GAIN_RANGE)
    if law == 'fuzzy':
        return {f'{axis}.{key}': SCALE_RANGE for axis in FUZZY_AXES for key in SCALE_KEYS}
    return {spec.name: (float(spec.minimum), float(spec.maximum))
            for spec in TABLE_LAWS[law].PARAMETERS}


def _parameters(value: Any, law: str, path: str) -> dict[str, tuple[float, float]]:
    allowed = law_parameters(law)
    if not isinstance(value, Mapping) or not value:
        raise _fail(path, 'parameters', f'must map at least one {law} parameter to [low, high] '
                    f'(allowed: {", ".join(allowed)})')
    out = {}
    for name, bound in value.items():
        key = f'parameters.{name}'
        if name not in allowed:
            raise _fail(path, key, f'unknown parameter of the {law} law; allowed: '
                        f'{", ".join(allowed)}')
        low, high = allowed[name]
        if not isinstance(bound, (list, tuple)) or len(bound) != 2 \
                or not all(_finite(b) for b in bound):
            raise _fail(path, key, f'{bound!r}: must be [low, high], two finite numbers')
        lo, hi = float(bound[0]), float(bound[1])
        if not lo < hi:
            raise _fail(path, key, f'[{lo}, {hi}]: empty or inverted bound: low must be < '
                        'high')
        if lo < low or hi > high:
            raise _fail(path, key, f'[{lo}, {hi}]: must lie within [{low}, {high}]')
        out[str(name)] = (lo, hi)
    return out


def _metric_map(value: Any, path: str, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping) or not value:
        raise _fail(path, key, 'must map at least one metric to a value; metrics: '
                    'step.<axis>.settling_time, errors.<axis>.ise, ... (see METRICS)')
    for name in value:
        if name not in METRICS:
            groups = sorted({m.split('.')[0] for m in METRICS})
            near = [m for m in METRICS if str(name).split('.')[-1] == m.split('.')[-1]]
            hint = f'; did you mean {near[0]}?' if near else ''
            raise _fail(path, f'{key}.{name}', f'unknown metric{hint} (groups: '
                        f'{", ".join(groups)}; axes {", ".join(AXES)}; effort axes '
                        f'{", ".join(EFFORT_AXES)})')
    return value


def _distribution(value: Any, path: str, key: str) -> Distribution:
    if not isinstance(value, Mapping) or len(value) != 1 or next(iter(value)) not in \
            DISTRIBUTIONS:
        raise _fail(path, key, f'{value!r}: must be {{range: [low, high]}} or '
                    '{normal: [mean, std]}')
    kind, pair = next(iter(value.items()))
    if not isinstance(pair, (list, tuple)) or len(pair) != 2 \
            or not all(_finite(v) for v in pair):
        raise _fail(path, f'{key}.{kind}', f'{pair!r}: must be two finite numbers')
    a, b = float(pair[0]), float(pair[1])
    if kind == 'range' and not a <= b:
        raise _fail(path, f'{key}.range', f'[{a}, {b}]: inverted: low must be <= high')
    if kind == 'normal' and b < 0:
        raise _fail(path, f'{key}.normal', f'std {b}: must be >= 0')
    if key.split('.')[-1] in FACTORS:
        low = a if kind == 'range' else a - 6.0 * b
        if low <= 0:
            raise _fail(path, key, f'a factor must stay > 0 (here down to {low:g}; '
                        'a normal is checked at mean - 6 std)')
    return Distribution(kind, a, b)


def _robustness(value: Any, path: str, scenarios: tuple[Scenario, ...]
                ) -> Optional[Robustness]:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise _fail(path, 'robustness', 'must be a mapping {draws: N, aggregate, members...}')
    for key in value:
        if key not in ROBUST_KEYS:
            raise _fail(path, f'robustness.{key}', f'unknown key; allowed: '
                        f'{", ".join(ROBUST_KEYS)}')
    if 'draws' not in value:
        raise _fail(path, 'robustness.draws', 'missing: the number of draws N >= 1')
    draws = int(_number(value['draws'], path, 'robustness.draws', 1, MAX_DRAWS, True))
    aggregate = value.get('aggregate', 'worst')
    if aggregate not in AGGREGATES:
        raise _fail(path, 'robustness.aggregate', f'{aggregate!r}: must be one of '
                    f'{", ".join(AGGREGATES)}')
    quantile = 1.0
    if 'quantile' in value:
        if aggregate != 'quantile':
            raise _fail(path, 'robustness.quantile', 'only with aggregate: quantile')
        quantile = _number(value['quantile'], path, 'robustness.quantile', 0.0, 1.0)
    elif aggregate == 'quantile':
        raise _fail(path, 'robustness.quantile', 'missing: a number in [0, 1]')
    members = {key: _distribution(spec, path, f'robustness.{key}')
               for key, spec in value.items() if key in FACTORS or key in OFFSETS}
    if not members:
        raise _fail(path, 'robustness', f'names no member to draw; allowed: '
                    f'{", ".join(FACTORS + OFFSETS)}')
    if 'inertia' in members and any(k in members for k in FACTORS[1:4]):
        raise _fail(path, 'robustness.inertia', 'give inertia (all three axes) or '
                    'inertia_xx/yy/zz, not both')
    if ('b' in members or 'd' in members) and any(s.mode != 'attitude' for s in scenarios):
        raise _fail(path, 'robustness.b', 'b and d can be drawn in attitude mode only (in '
                    'free flight BEMT sets them from the inflow)')
    window = value.get('disturbance_window', [5.0, 0.2])
    if not isinstance(window, (list, tuple)) or len(window) != 2:
        raise _fail(path, 'robustness.disturbance_window', f'{window!r}: must be [start, '
                    'duration] in s')
    start = _number(window[0], path, 'robustness.disturbance_window', 0.0, 3600.0)
    length = _number(window[1], path, 'robustness.disturbance_window', 0.0, 3600.0)
    if length <= 0:
        raise _fail(path, 'robustness.disturbance_window', 'duration must be > 0')
    if any(k.startswith('disturbance_') for k in members) and any(
            s.disturbance is not None for s in scenarios):
        raise _fail(path, 'robustness.disturbance_x', 'a scenario has its own disturbance: '
                    'drawn pulses replace it; remove one of the two')
    return Robustness(draws, aggregate, quantile, members, (start, length))


def _success(value: Any, path: str) -> dict[str, tuple[Optional[float], Optional[float]]]:
    if value is None:
        return {}
    out = {}
    for name, bound in _metric_map(value, path, 'success').items():
        key = f'success.{name}'
        if not isinstance(bound, Mapping) or not bound or set(bound) - {'min', 'max'}:
            raise _fail(path, key, f'{bound!r}: must be {{max: x}}, {{min: x}} or both')
        low = _number(bound['min'], path, f'{key}.min') if 'min' in bound else None
        high = _number(bound['max'], path, f'{key}.max') if 'max' in bound else None
        if low is not None and high is not None and low > high:
            raise _fail(path, key, f'min {low} > max {high}: empty')
        out[str(name)] = (low, high)
    return out


def _optimizer(value: Any, path: str) -> dict[str, float]:
    out: dict[str, float] = dict(OPTIMIZER_DEFAULTS)
    if value is None:
        return out
    if not isinstance(value, Mapping):
        raise _fail(path, 'optimizer', 'must be a mapping')
    for key, setting in value.items():
        if key not in OPTIMIZER_KEYS:
            raise _fail(path, f'optimizer.{key}', f'unknown key; allowed: '
                        f'{", ".join(OPTIMIZER_KEYS)}')
        kind, low, high = OPTIMIZER_KEYS[key]
        number = _number(setting, path, f'optimizer.{key}', low, high, kind is int)
        out[key] = int(number) if kind is int else number
    return out


def _scenarios(value: Any, path: str) -> tuple[Scenario, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value \
            or not all(isinstance(v, str) for v in value):
        raise _fail(path, 'scenarios', 'must be a list of one or more scenario file paths '
                    '(relative to the study file)')
    out = []
    for k, item in enumerate(value):
        full = os.path.normpath(os.path.join(os.path.dirname(path), item))
        if not os.path.isfile(full):
            raise _fail(path, f'scenarios[{k}]', f'{item}: no such scenario file')
        try:
            out.append(load_scenario(full))
        except ScenarioError as error:
            raise _fail(path, f'scenarios[{k}]', str(error)) from None
    return tuple(out)


def _file_hash(path: Optional[str]) -> str:
    if not path:
        return ''
    try:
        with open(path, 'rb') as stream:
            return hashlib.sha256(stream.read()).hexdigest()
    except OSError:
        return f'unreadable:{path}'


def _digest(data: Mapping[str, Any], scenarios: tuple[Scenario, ...]) -> str:
    """
    Hash what decides a cost: the study's evaluation keys and what the scenarios fly.

    Scenarios count by their flown fields and the contents of their vehicle and fuzzy
    files, not by where the files are: a moved study keeps its results file.
    """
    relevant = {k: data.get(k) for k in ('law', 'parameters', 'cost', 'missing_penalty',
                                         'robustness', 'seed')}
    parts = [json.dumps(relevant, sort_keys=True, default=repr)]
    for s in scenarios:
        flown = {k: v for k, v in asdict(s).items()
                 if k not in ('name', 'path', 'description', 'paper', 'vehicle_file',
                              'controller_vehicle_file', 'fuzzy_file')}
        parts.append(repr(sorted(flown.items())))
        parts += [_file_hash(s.vehicle_file), _file_hash(s.controller_vehicle_file),
                  _file_hash(s.fuzzy_file)]
    return hashlib.sha256('\n'.join(parts).encode()).hexdigest()


def study_from_mapping(data: Any, path: str) -> Study:
    """Validate a parsed study document; raise StudyError with one line."""
    if not isinstance(data, Mapping):
        raise StudyError(f'{path}: top level must be a mapping of study keys')
    for key in data:
        if key not in KEYS:
            raise _fail(path, str(key), f'unknown key; allowed: {", ".join(KEYS)}')
    name = data.get('name', os.path.splitext(os.path.basename(path))[0])
    if not isinstance(name, str) or not name or '/' in name:
        raise _fail(path, 'name', f'{name!r}: must be a non-empty string without /')
    if 'scenarios' not in data:
        raise _fail(path, 'scenarios', 'missing: a list of scenario files')
    scenarios = _scenarios(data['scenarios'], path)
    law = data.get('law', scenarios[0].controller)
    if law not in BATCHED_LAWS:
        raise _fail(path, 'law', f'{law!r}: must be one of {", ".join(BATCHED_LAWS)} (the '
                    'batched laws)')
    for k, s in enumerate(scenarios):
        if (s.physics_step, s.control_rate) != (scenarios[0].physics_step,
                                                scenarios[0].control_rate):
            raise _fail(path, f'scenarios[{k}]', 'physics_step and control_rate must equal '
                        'those of scenarios[0] (one clock)')
    parameters = _parameters(data.get('parameters'), law, path)
    cost = {}
    for metric, weight in _metric_map(data.get('cost'), path, 'cost').items():
        cost[str(metric)] = _number(weight, path, f'cost.{metric}', 0.0, 1e12)
    if not any(w > 0 for w in cost.values()):
        raise _fail(path, 'cost', 'every weight is 0: at least one must be > 0')
    for metric in list(cost) + list(data.get('success') or {}):
        if str(metric) in METRICS and not any(applies(str(metric), s) for s in scenarios):
            kind = 'tracking' if metric.startswith('tracking.') else 'step'
            raise _fail(path, f'cost.{metric}' if metric in cost else f'success.{metric}',
                        f'no scenario of the study is a {kind} one (analysis kind): the '
                        'metric would never be measured')
    penalty = _number(data.get('missing_penalty', 1000.0), path, 'missing_penalty', 0.0, 1e300)
    robustness = _robustness(data.get('robustness'), path, scenarios)
    success = _success(data.get('success'), path)
    optimizer = _optimizer(data.get('optimizer'), path)
    seed = int(_number(data.get('seed', 0), path, 'seed', 0, 2 ** 63 - 1, True))
    batch = int(_number(data.get('batch_size', 256), path, 'batch_size', 1, 1 << 20, True))
    description = data.get('description', '')
    return Study(name=name, path=path, description=str(description), scenarios=scenarios,
                 law=law, parameters=parameters, cost=cost, missing_penalty=penalty,
                 robustness=robustness, success=success, optimizer=optimizer, seed=seed,
                 batch_size=batch, digest=_digest(data, scenarios))


def load_study(path: str) -> Study:
    """Load and validate a study YAML file (the bounded reader; one-line errors)."""
    data = read_yaml(path, 'study', StudyError)
    return study_from_mapping(data, path)
