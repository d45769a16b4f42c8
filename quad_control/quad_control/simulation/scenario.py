"""
Scenario files: what to fly, with which controller, for how long, and what to compare.

A scenario is data (YAML). Loading validates every key and reports a problem as
one line naming the file, the key and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import os
from typing import Any, Mapping, Optional

from quad_control.attitude_controller import LAWS, split_law_parameters, TABLE_LAWS
from quad_control.fuzzy.system_file import default_fuzzy_file
from quad_control.laws.parameters import defaults, validated
from quad_control.reference import (PAPER_TRACKING, ReferenceGenerator, SampledTrajectory,
                                    sinusoid_trajectory)
from quad_msgs_util.vehicle_parameters import default_vehicle_file
from quad_msgs_util.yaml_reader import read_yaml
from quad_plant.disturbance import TorquePulse
from quad_plant.realism import realism_from_mapping, RealismConfig, RealismConfigError
from quad_plant.realism.faults import FaultSchedule
from quad_plant.simulation import MODES

TIME_MODES = ('lockstep', 'realtime')
ANALYSES = ('step', 'tracking')
KEYS = {'name', 'description', 'vehicle', 'controller_vehicle', 'controller', 'gains',
        'fuzzy_file', 'mode', 'time_mode', 'physics_step', 'control_rate', 'duration',
        'initial_attitude_deg', 'setpoint_deg', 'trajectory', 'disturbance', 'analysis',
        'paper', 'parameters', 'realism', 'params_file'}
#: What a ``params_file`` replaces: it names the law and its constants, in one place.
PARAMS_FILE_KEYS = ('controller', 'gains', 'parameters', 'fuzzy_file')
#: Initial roll and pitch may be anything the plant's quaternion model takes; setpoints
#: and trajectories stay within this (the controller clamps them to max_tilt anyway).
INITIAL_TILT_LIMIT = 180.0
REFERENCE_TILT_LIMIT = 85.0


class ScenarioError(ValueError):
    """A scenario file is missing, malformed or holds a value out of range."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    path: str
    description: str
    vehicle_file: str
    controller_vehicle_file: str
    controller: str
    gains: tuple[float, float, float]
    fuzzy_file: Optional[str]
    mode: str
    time_mode: str
    physics_step: float
    control_rate: float
    duration: float
    initial_attitude: tuple[float, float, float]
    setpoint: Optional[tuple[float, float, float]]
    trajectory: Optional[Mapping[str, Any]]
    disturbance: Optional[TorquePulse]
    analysis: str
    transient: float
    paper: Mapping[str, float] = field(default_factory=dict)
    #: law table parameters by full name (``pid.roll_rate_p``), as the controller node
    #: declares them; empty = every law's defaults
    law_parameters: Mapping[str, float] = field(default_factory=dict)
    #: sensor, power, fault and wind models (quad_plant.realism); the default is all off
    realism: RealismConfig = field(default_factory=RealismConfig)

    @property
    def control_period(self) -> float:
        """Seconds between control updates."""
        return 1.0 / self.control_rate

    def build_trajectory(self) -> Optional[SampledTrajectory]:
        """Return the sampled trajectory of the scenario, if it has one."""
        if self.trajectory is None:
            return None
        spec = self.trajectory
        if spec.get('preset') == 'paper':
            amplitudes = PAPER_TRACKING['amplitudes']
            frequencies = PAPER_TRACKING['frequencies']
        else:
            amplitudes = [math.radians(a) for a in spec['amplitude_deg']]
            frequencies = spec['frequency']
        return sinusoid_trajectory(amplitudes, frequencies, self.duration,
                                   spec.get('sample_period', 0.05))

    def references(self) -> ReferenceGenerator:
        """Return the reference generator the in-process loop uses (trajectory from t = 0)."""
        generator = ReferenceGenerator()
        if self.setpoint is not None:
            generator.set_setpoint(*self.setpoint)
        trajectory = self.build_trajectory()
        if trajectory is not None:
            generator.set_trajectory(trajectory, 0.0)
        return generator


def _fail(path: str, key: str, message: str) -> ScenarioError:
    """One-line error naming file and key."""
    return ScenarioError(f'{path}: {key}: {message}')


def _number(data: Mapping[str, Any], key: str, path: str, default: Any = None,
            low: Optional[float] = None, high: Optional[float] = None,
            where: str = '') -> float:
    """Return a finite number within (low, high]."""
    full = f'{where}{key}'
    value = data.get(key, default)
    if value is None:
        raise _fail(path, full, 'missing; must be a number')
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise _fail(path, full, f'{value!r} must be a finite number')
    if low is not None and value <= low:
        raise _fail(path, full, f'{value} must be > {low}')
    if high is not None and value > high:
        raise _fail(path, full, f'{value} must be <= {high}')
    return float(value)


def _triple(data: Mapping[str, Any], key: str, path: str, default: Any = None,
            limit: Optional[float] = None, where: str = '') -> Optional[tuple[float, ...]]:
    """Three finite numbers (or None when absent and no default)."""
    full = f'{where}{key}'
    value = data.get(key, default)
    if value is None:
        return None
    if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value):
        raise _fail(path, full, f'{value!r} must be a list of 3 finite numbers')
    if limit is not None and any(abs(v) > limit for v in value[:2]):
        raise _fail(path, full, f'{list(value)}: roll and pitch must be within +-{limit}')
    return tuple(float(v) for v in value)


def _with_params_file(data: Mapping[str, Any], path: str) -> dict[str, Any]:
    """
    Return ``data`` with ``params_file`` read: a ROS 2 parameters file of the controller.

    The file ``tune`` writes and ``controller_node --ros-args --params-file`` takes (one node
    section, ``/**`` or the controller's name, holding ``ros__parameters``): ``controller``,
    ``k1``-``k3``, ``fuzzy_file`` (relative to the parameters file) and the law tables'
    dotted names become the scenario's ``controller``, ``gains``, ``fuzzy_file`` and
    ``parameters``, so a tuned file flies as written. Any other parameter is refused: a
    scenario has no place for it, and dropping it silently would fly something else.
    """
    value = data['params_file']
    if not isinstance(value, str) or not value:
        raise _fail(path, 'params_file', f'{value!r} must be a path')
    clash = [key for key in PARAMS_FILE_KEYS if key in data]
    if clash:
        raise _fail(path, 'params_file', f'cannot be combined with {", ".join(clash)} (the '
                    'parameters file names the law and its constants)')
    file = os.path.normpath(os.path.join(os.path.dirname(path), value))
    where = f'params_file {value}'
    content = read_yaml(file, 'parameters', ScenarioError)
    sections = ([v for v in content.values() if isinstance(v, Mapping)]
                if isinstance(content, Mapping) else [])
    if len(sections) != 1 or not isinstance(sections[0].get('ros__parameters'), Mapping):
        raise _fail(path, where, 'must hold one node section with ros__parameters '
                    '(/**: {ros__parameters: {...}})')
    flat: dict[str, Any] = {}

    def flatten(prefix: str, mapping: Mapping[str, Any]) -> None:
        for key, item in mapping.items():
            if isinstance(item, Mapping):
                flatten(f'{prefix}{key}.', item)
            else:
                flat[f'{prefix}{key}'] = item
    flatten('', sections[0]['ros__parameters'])
    out = {k: v for k, v in data.items() if k != 'params_file'}
    gains = [0.05, 0.05, 0.5]
    law_parameters = {}
    for name, item in flat.items():
        if name == 'controller':
            out['controller'] = item
        elif name in ('k1', 'k2', 'k3'):
            gains[int(name[1]) - 1] = item
        elif name == 'fuzzy_file':
            if not isinstance(item, str):
                raise _fail(path, f'{where}: fuzzy_file', f'{item!r} must be a path')
            out['fuzzy_file'] = (item if not item or os.path.isabs(item) or
                                 (not item.endswith('.yaml') and os.sep not in item)
                                 else os.path.normpath(os.path.join(os.path.dirname(file),
                                                                    item)))
        elif name.split('.', 1)[0] in TABLE_LAWS and '.' in name:
            law_parameters[name] = item
        else:
            raise _fail(path, where, f'parameter {name!r} is not one a scenario takes '
                        '(controller, k1, k2, k3, fuzzy_file, ' +
                        ', '.join(f'{law}.*' for law in TABLE_LAWS) + ')')
    out['gains'] = gains
    if law_parameters:
        out['parameters'] = law_parameters
    return out


def _fuzzy_path(value: str, path: str) -> str:
    """Resolve a rule-base name shipped with quad_control, or a path relative to the scenario."""
    if value.endswith('.yaml') or os.sep in value:
        return os.path.normpath(os.path.join(os.path.dirname(path), value))
    try:
        return default_fuzzy_file(value)
    except (OSError, ValueError) as error:
        raise _fail(path, 'fuzzy_file', str(error)) from None


def _vehicle_path(value: Any, path: str, key: str) -> str:
    """Resolve a vehicle name shipped with quad_msgs_util, or a path relative to the scenario."""
    if not isinstance(value, str) or not value:
        raise _fail(path, key, f'{value!r} must be a vehicle name (os4) or a YAML path')
    if value.endswith('.yaml'):
        candidate = os.path.join(os.path.dirname(path), value)
        if not os.path.isfile(candidate):
            raise _fail(path, key, f'{value}: no such vehicle file next to the scenario')
        return os.path.normpath(candidate)
    try:
        return default_vehicle_file(value)
    except ValueError:
        raise _fail(path, key, f'{value!r}: no vehicle of that name in quad_msgs_util/config'
                    ) from None


def scenario_from_mapping(data: Any, path: str) -> Scenario:
    """Validate a parsed scenario document."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f'{path}: top level must be a mapping of scenario keys')
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise _fail(path, unknown[0], f'unknown key; allowed: {", ".join(sorted(KEYS))}')
    if 'params_file' in data:
        data = _with_params_file(data, path)
    name = data.get('name', os.path.splitext(os.path.basename(path))[0])
    if not isinstance(name, str) or not name or '/' in name:
        raise _fail(path, 'name', f'{name!r} must be a non-empty string without /')
    controller = data.get('controller', 'lyapunov')
    if controller not in LAWS:
        raise _fail(path, 'controller', f'{controller!r} must be one of {", ".join(LAWS)}')
    mode = data.get('mode', 'attitude')
    if mode not in MODES:
        raise _fail(path, 'mode', f'{mode!r} must be one of {", ".join(MODES)}')
    time_mode = data.get('time_mode', 'lockstep')
    if time_mode not in TIME_MODES:
        raise _fail(path, 'time_mode', f'{time_mode!r} must be one of {", ".join(TIME_MODES)}')
    vehicle = _vehicle_path(data.get('vehicle', 'os4'), path, 'vehicle')
    controller_vehicle = _vehicle_path(data.get('controller_vehicle', 'os4'), path,
                                       'controller_vehicle')
    gains = _triple(data, 'gains', path, default=[0.05, 0.05, 0.5])
    assert gains is not None
    if any(g <= 0 for g in gains):
        raise _fail(path, 'gains', f'{list(gains)} must all be > 0')
    fuzzy_file = data.get('fuzzy_file')
    if fuzzy_file is not None:
        if not isinstance(fuzzy_file, str):
            raise _fail(path, 'fuzzy_file', f'{fuzzy_file!r} must be a path')
        fuzzy_file = _fuzzy_path(fuzzy_file, path)
    physics_step = _number(data, 'physics_step', path, 0.001, 0.0, 0.01)
    realism = _realism(data.get('realism'), path, mode, physics_step)
    rate_default = 500.0 if realism.imu.update_rate is None else realism.imu.update_rate
    control_rate = _number(data, 'control_rate', path, rate_default, 0.0, 2000.0)
    if realism.imu.update_rate is not None and realism.imu.update_rate != control_rate:
        raise _fail(path, 'realism.imu.update_rate', f'{realism.imu.update_rate:g} Hz must '
                    f'equal control_rate {control_rate:g} Hz (the controller answers every '
                    'imu sample); give one of them')
    steps = round(1.0 / control_rate / physics_step)
    if steps < 1 or abs(steps * physics_step - 1.0 / control_rate) > 1e-9:
        raise _fail(path, 'control_rate', f'{control_rate}: 1/control_rate must be a '
                    f'multiple of physics_step {physics_step}')
    duration = _number(data, 'duration', path, None, 0.0, 3600.0)
    initial = _triple(data, 'initial_attitude_deg', path, [0.0, 0.0, 0.0], INITIAL_TILT_LIMIT)
    setpoint = _triple(data, 'setpoint_deg', path, None, REFERENCE_TILT_LIMIT)
    trajectory = data.get('trajectory')
    if trajectory is not None:
        if not isinstance(trajectory, Mapping):
            raise _fail(path, 'trajectory', 'must be a mapping: {preset: paper} or '
                        '{amplitude_deg: [r, p, y], frequency: [r, p, y]}')
        if trajectory.get('preset') not in (None, 'paper'):
            raise _fail(path, 'trajectory.preset', f'{trajectory.get("preset")!r} must be '
                        'paper')
        if trajectory.get('preset') is None:
            _triple(trajectory, 'amplitude_deg', path, None, REFERENCE_TILT_LIMIT,
                    'trajectory.')
            _triple(trajectory, 'frequency', path, None, None, 'trajectory.')
            if 'amplitude_deg' not in trajectory or 'frequency' not in trajectory:
                raise _fail(path, 'trajectory', 'needs amplitude_deg and frequency (or '
                            'preset: paper)')
        if 'sample_period' in trajectory:
            _number(trajectory, 'sample_period', path, None, 0.0, 1.0, 'trajectory.')
    if setpoint is None and trajectory is None:
        raise _fail(path, 'setpoint_deg', 'a scenario needs setpoint_deg or trajectory')
    disturbance = None
    spec = data.get('disturbance')
    if spec is not None:
        if not isinstance(spec, Mapping):
            raise _fail(path, 'disturbance', 'must be a mapping {start, duration, torque}')
        torque = _triple(spec, 'torque', path, None, None, 'disturbance.')
        if torque is None:
            raise _fail(path, 'disturbance.torque', 'missing; 3 numbers [N m]')
        disturbance = TorquePulse(_number(spec, 'start', path, None, -1e-12, None,
                                          'disturbance.'),
                                  _number(spec, 'duration', path, None, 0.0, None,
                                          'disturbance.'), torque)
    analysis = data.get('analysis', {}) or {}
    if not isinstance(analysis, Mapping):
        raise _fail(path, 'analysis', 'must be a mapping {kind: step|tracking, transient: s}')
    kind = analysis.get('kind', 'tracking' if trajectory is not None else 'step')
    if kind not in ANALYSES:
        raise _fail(path, 'analysis.kind', f'{kind!r} must be one of {", ".join(ANALYSES)}')
    transient = _number(analysis, 'transient', path, 0.0, -1e-12, duration, 'analysis.')
    paper = data.get('paper', {}) or {}
    if not isinstance(paper, Mapping) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in paper.values()):
        raise _fail(path, 'paper', 'must map metric names to numbers')
    law_parameters = _law_parameters(data.get('parameters'), path)
    try:
        realism.imu.timing(physics_step, control_rate)
    except RealismConfigError as error:
        raise ScenarioError(f'{path}: {error}') from None
    description = data.get('description', '')
    return Scenario(
        name=name, path=path, description=str(description), vehicle_file=vehicle,
        controller_vehicle_file=controller_vehicle, controller=controller,
        gains=gains, fuzzy_file=fuzzy_file, mode=mode,  # type: ignore[arg-type]
        time_mode=time_mode, physics_step=physics_step, control_rate=control_rate,
        duration=duration,
        initial_attitude=tuple(math.radians(v) for v in initial),  # type: ignore
        setpoint=(None if setpoint is None
                  else tuple(math.radians(v) for v in setpoint)),  # type: ignore
        trajectory=trajectory, disturbance=disturbance, analysis=kind, transient=transient,
        paper={k: float(v) for k, v in paper.items()}, law_parameters=law_parameters,
        realism=realism)


def _realism(value: Any, path: str, mode: str, physics_step: float) -> RealismConfig:
    """
    Validate ``realism:`` (quad_plant.realism.config): keys, ranges, plant mode, whole steps.

    Fault times are checked against the physics step here, so a bad file fails at load time
    with the key named, not when the plant starts.
    """
    try:
        realism = realism_from_mapping(value)
        realism.check_plant_mode(mode)
        FaultSchedule(realism.faults, physics_step)
    except RealismConfigError as error:
        raise ScenarioError(f'{path}: {error}') from None
    return realism


def _law_parameters(value: Any, path: str) -> dict[str, float]:
    """Validate ``parameters:`` (law table names to numbers) against the laws' tables."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _fail(path, 'parameters', 'must map law parameter names (pid.roll_rate_p, ...) '
                    'to numbers')
    try:
        grouped = split_law_parameters(value)
        checked: dict[str, float] = {}
        for law, updates in grouped.items():
            specs = TABLE_LAWS[law].PARAMETERS
            merged = validated(specs, defaults(specs), updates)
            checked.update({name: merged[name] for name in updates})
    except ValueError as error:
        raise _fail(path, 'parameters', str(error)) from None
    return checked


def load_scenario(path: str) -> Scenario:
    """Load and validate a scenario YAML file."""
    data = read_yaml(path, 'scenario', ScenarioError)
    return scenario_from_mapping(data, path)
