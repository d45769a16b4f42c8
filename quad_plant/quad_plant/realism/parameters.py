"""
The realism models as plant node parameters: the table, and the way to and from a config.

Every key of a scenario file's ``realism:`` section is a read-only plant parameter of the same
name under ``realism.`` (``realism.imu.gyroscope_noise_density``, ``realism.battery.enabled``),
except two:

* ``realism.imu.update_rate`` is the plant's ``publish_rate`` (the controller answers every imu
  sample, so the IMU rate is the control rate; a scenario's ``update_rate`` sets or must equal
  its ``control_rate``);
* ``realism.faults`` is one string holding the fault list as YAML (or JSON) flow text, as in the
  scenario file: ``[{kind: efficiency, motor: 2, start: 3.0, scale: 0.8}]`` ('' = no faults).
  A list of mappings is no ROS parameter type.

:func:`realism_parameters` writes a validated :class:`RealismConfig` as these parameters (what
the scenario runner passes to a plant process); :func:`realism_from_parameters` reads them back
(what the plant node does): ``realism_from_parameters(realism_parameters(c)) == c``. The values
are checked twice, like every plant parameter: by the table (type, range) and by the models'
own validation (whole physics steps, fault windows, OCV tables), each a one-line error.
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping

from quad_msgs_util.parameter_table import ParameterSpec
from quad_plant.realism.battery import DEFAULT_OCV_CELL_VOLTAGE, DEFAULT_OCV_SOC
from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.config import realism_from_mapping, RealismConfig
from quad_plant.realism.orientation import ESTIMATORS
from quad_plant.realism.wind import MAX_ALTITUDE_M
import yaml

PREFIX = 'realism.'
FAULTS = 'realism.faults'
#: Longest ``realism.faults`` text read (a list of a few faults is a few hundred characters).
MAX_FAULTS_TEXT = 20_000

_DENSITY_UNITS = {
    'gyroscope_noise_density': 'rad/s/sqrt(Hz)', 'gyroscope_random_walk': 'rad/s^2/sqrt(Hz)',
    'gyroscope_turn_on_bias_sigma': 'rad/s', 'accelerometer_noise_density': 'm/s^2/sqrt(Hz)',
    'accelerometer_random_walk': 'm/s^3/sqrt(Hz)', 'accelerometer_turn_on_bias_sigma': 'm/s^2'}


def _spec(name: str, default: Any, description: str, minimum: float | None = None,
          maximum: float | None = None, **extra: Any) -> ParameterSpec:
    return ParameterSpec(PREFIX + name, default, description, True, minimum, maximum, **extra)


REALISM_PARAMETERS = (
    _spec('seed', 0, 'seed of every random stream (one per vehicle and model)', 0, 2 ** 62),
    *(_spec(f'imu.{name}', 0.0, f'IMU {name.replace("_", " ")} [{unit}] (Kalibr/RotorS name)',
            0.0, 100.0, unit=unit) for name, unit in _DENSITY_UNITS.items()),
    _spec('imu.delay', 0.0, 'IMU transport delay [s], a whole number of physics steps', 0.0,
          1.0, unit='s'),
    _spec('orientation.estimator', 'exact', 'orientation in imu: exact or mahony (estimated '
          'from the noisy gyro and accelerometer; attitude mode only)', choices=ESTIMATORS),
    _spec('orientation.kp', 2.0, 'Mahony proportional gain [rad/s]', 1e-6, 1000.0),
    _spec('orientation.ki', 1.0, 'Mahony integral gain [rad/s^2]', 0.0, 1000.0),
    _spec('battery.enabled', False, 'LiPo pack: voltages capped by the sagging pack voltage; '
          'BatteryState on battery'),
    _spec('battery.cells', 3, 'series cells', 1, 24),
    _spec('battery.capacity', 2.2, 'capacity [Ah]', 1e-3, 1000.0, unit='Ah'),
    _spec('battery.internal_resistance', 0.045, 'pack internal resistance [ohm]', 0.0, 10.0,
          unit='ohm'),
    _spec('battery.initial_soc', 1.0, 'initial state of charge', 0.0, 1.0),
    _spec('battery.efficiency', 1.0, 'ESC efficiency (motor power / battery power)', 0.01, 1.0),
    _spec('battery.cutoff_cell_voltage', 3.0, 'cell voltage below which health is DEAD [V]',
          0.0, 5.0, unit='V'),
    _spec('battery.ocv_soc', list(DEFAULT_OCV_SOC), 'OCV table: state of charge points'),
    _spec('battery.ocv_cell_voltage', list(DEFAULT_OCV_CELL_VOLTAGE),
          'OCV table: cell open-circuit voltage [V] at each point'),
    _spec('faults', '', "motor faults as YAML flow text, e.g. '[{kind: efficiency, motor: 2, "
          "start: 3.0, scale: 0.8}]'; empty = none"),
    _spec('wind.enabled', False, 'mean wind with Dryden gusts (MIL-F-8785C)'),
    _spec('wind.speed_20ft', 0.0, 'mean wind 20 ft above ground, W20 [m/s]', 0.0, 60.0,
          unit='m/s'),
    _spec('wind.direction', 0.0, 'where the wind blows to, ENU, from +x to +y [rad]',
          -2.0 * math.pi, 2.0 * math.pi, unit='rad'),
    _spec('wind.altitude', 2.0, 'altitude of the vehicle above ground [m]', 1e-3, MAX_ALTITUDE_M,
          unit='m'),
    _spec('wind.gusts', True, 'Dryden turbulence on top of the mean wind'),
    _spec('wind.airspeed_floor', 1.0, 'least airspeed in the Dryden filters [m/s]', 1e-3, 100.0,
          unit='m/s'),
    _spec('drag.body', [0.0, 0.0, 0.0], 'body drag c_Dx, c_Dy, c_Dz [N/(m/s)^2]', length=3),
    _spec('drag.rotor', [0.0, 0.0], 'rotor drag k_d, k_z [N/((rad/s)(m/s))]', length=2),
    _spec('drag.rotor_height', 0.0, 'rotor hub plane above the centre of mass [m]', -1.0, 1.0,
          unit='m'),
    _spec('drag.centre_of_pressure', [0.0, 0.0, 0.0], 'where body drag acts, body FLU [m]',
          length=3),
)


def _faults_text(config: RealismConfig) -> str:
    """Return the fault list as JSON flow text (valid YAML), '' for none."""
    if not config.faults:
        return ''
    items = []
    for fault in config.faults:
        item: dict[str, Any] = {'kind': fault.kind, 'motor': fault.motor, 'start': fault.start}
        if fault.end != math.inf:
            item['end'] = fault.end
        if fault.kind == 'efficiency':
            item['scale'] = fault.scale
        elif fault.kind == 'propeller':
            item.update(thrust_scale=fault.thrust_scale, drag_scale=fault.drag_scale)
        items.append(item)
    return json.dumps(items)


def realism_parameters(config: RealismConfig) -> dict[str, Any]:
    """Return the plant parameters (name -> value) that give ``config``."""
    values: dict[str, Any] = {'realism.seed': config.seed}
    sections = {'imu': config.imu, 'orientation': config.orientation,
                'battery': config.battery, 'wind': config.wind, 'drag': config.drag}
    for spec in REALISM_PARAMETERS:
        section, _, key = spec.name[len(PREFIX):].partition('.')
        if section in sections:
            value = getattr(sections[section], key)
            values[spec.name] = list(value) if isinstance(value, tuple) else value
    values[FAULTS] = _faults_text(config)
    return values


def _parse_faults(text: str) -> Any:
    if not text.strip():
        return None
    if len(text) > MAX_FAULTS_TEXT:
        raise RealismConfigError(f'{FAULTS}: {len(text)} characters: must be at most '
                                 f'{MAX_FAULTS_TEXT}')
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        problem = getattr(error, 'problem', None) or 'not YAML'
        raise RealismConfigError(f'{FAULTS}: not a YAML list of faults ({problem}); write '
                                 "e.g. '[{kind: dead, motor: 1, start: 2.0}]'") from None


def realism_from_parameters(values: Mapping[str, Any]) -> RealismConfig:
    """
    Build the realism config from plant parameter values (missing names take the defaults).

    Raises :class:`RealismConfigError` (a ValueError) with one line naming the key.
    """
    data: dict[str, Any] = {}
    for name, value in values.items():
        if not name.startswith(PREFIX) or name == FAULTS:
            continue
        if hasattr(value, 'typecode'):  # array.array from rclpy
            value = list(value)
        section, _, key = name[len(PREFIX):].partition('.')
        if key:
            data.setdefault(section, {})[key] = (tuple(value) if isinstance(value, list)
                                                 else value)
        else:
            data[section] = value
    faults = _parse_faults(str(values.get(FAULTS, '')))
    if faults is not None:
        data['faults'] = faults
    return realism_from_mapping(data)
