"""
What a study writes for the nodes: ROS 2 parameter files, scenario files, vehicle files.

Every number is written with ``repr`` (YAML reads it back to the same float64) and every
angle so that the scenario loader's ``math.radians`` gives back the radians flown
(:func:`exact_degrees`), so a written case reruns over DDS with the very values the batched
core flew.
"""

from __future__ import annotations

from dataclasses import replace
import math
import os
from typing import Any, Mapping, Optional

from quad_control.simulation.scenario import Scenario
from quad_msgs_util.vehicle_parameters import VehicleParameters
import yaml


def exact_degrees(radians: float) -> float:
    """Return degrees ``d`` with ``math.radians(d) == radians`` (the nearest such float)."""
    d = math.degrees(radians)
    if math.radians(d) == radians:
        return d
    for steps in range(1, 64):
        for direction in (math.inf, -math.inf):
            c = d
            for _ in range(steps):
                c = math.nextafter(c, direction)
            if math.radians(c) == radians:
                return c
    raise ValueError(f'{radians!r} rad: no float64 degree value maps back to it')


def parameters_mapping(law: str, values: Mapping[str, float],
                       fuzzy_file: Optional[str] = None) -> dict[str, Any]:
    """
    Return the controller's parameters as a ROS 2 parameters file (``/**: ros__parameters``).

    Dotted law table names (``lqr.roll_q_angle``) are nested as ROS reads them.
    """
    params: dict[str, Any] = {'controller': law}
    if fuzzy_file is not None:
        params['fuzzy_file'] = fuzzy_file
    for name, value in values.items():
        if law == 'fuzzy':
            continue  # the scales are in the fuzzy file
        node = params
        *groups, leaf = name.split('.')
        for group in groups:
            node = node.setdefault(group, {})
        node[leaf] = float(value)
    return {'/**': {'ros__parameters': params}}


def vehicle_mapping(vehicle: VehicleParameters) -> dict[str, Any]:
    """Return a vehicle file's mapping holding ``vehicle`` (read by load_vehicle)."""
    r, m = vehicle.rotor, vehicle.motor
    return {
        'name': vehicle.name, 'mass': vehicle.mass, 'arm_length': vehicle.arm_length,
        'gravity': vehicle.gravity,
        'inertia': {'xx': vehicle.inertia_xx, 'yy': vehicle.inertia_yy,
                    'zz': vehicle.inertia_zz},
        'rotor_inertia': vehicle.rotor_inertia, 'thrust_model': vehicle.thrust_model,
        'tabulated': {'thrust_coefficient': vehicle.tabulated_thrust_coefficient,
                      'drag_coefficient': vehicle.tabulated_drag_coefficient},
        'rotor': {'blades': r.blades, 'radius': r.radius, 'chord': r.chord,
                  'pitch_root': r.pitch_root, 'twist': r.twist, 'lift_slope': r.lift_slope,
                  'profile_drag': r.profile_drag, 'air_density': r.air_density},
        'motor': {'torque_constant': m.torque_constant,
                  'back_emf_constant': m.back_emf_constant, 'resistance': m.resistance,
                  'inertia': m.inertia, 'propeller_inertia': m.propeller_inertia,
                  'gear_ratio': m.gear_ratio, 'gearbox_efficiency': m.gearbox_efficiency,
                  'voltage_min': m.voltage_min, 'voltage_max': m.voltage_max},
    }


def scenario_mapping(scenario: Scenario, vehicle: str, controller_vehicle: str,
                     description: str = '') -> dict[str, Any]:
    """Return a scenario file's mapping flying ``scenario`` (vehicle entries as given)."""
    data: dict[str, Any] = {
        'name': scenario.name, 'description': description or scenario.description,
        'vehicle': vehicle, 'controller_vehicle': controller_vehicle,
        'controller': scenario.controller, 'gains': [float(g) for g in scenario.gains],
        'mode': scenario.mode, 'time_mode': scenario.time_mode,
        'physics_step': scenario.physics_step, 'control_rate': scenario.control_rate,
        'duration': scenario.duration,
        'initial_attitude_deg': [exact_degrees(a) for a in scenario.initial_attitude],
    }
    if scenario.fuzzy_file:
        data['fuzzy_file'] = scenario.fuzzy_file
    if scenario.setpoint is not None:
        data['setpoint_deg'] = [exact_degrees(a) for a in scenario.setpoint]
    if scenario.trajectory is not None:
        data['trajectory'] = dict(scenario.trajectory)
    if scenario.disturbance is not None:
        pulse = scenario.disturbance
        data['disturbance'] = {'start': pulse.start, 'duration': pulse.duration,
                               'torque': [float(t) for t in pulse.torque]}
    data['analysis'] = {'kind': scenario.analysis, 'transient': scenario.transient}
    if scenario.law_parameters:
        data['parameters'] = {k: float(v) for k, v in scenario.law_parameters.items()}
    return data


def write_yaml(path: str, data: Mapping[str, Any], comment: str = '') -> str:
    """Write ``data`` as YAML (a ``#`` comment first); return the path."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    head = ''.join(f'# {line}\n' for line in comment.splitlines())
    with open(path, 'w', encoding='utf8') as stream:
        stream.write(head + yaml.safe_dump(dict(data), sort_keys=False,
                                           default_flow_style=None, width=100))
    return path


def write_case(directory: str, name: str, scenario: Scenario,
               plant: Optional[VehicleParameters] = None, comment: str = '') -> str:
    """
    Write ``scenario`` (flown on ``plant`` when given) as ``<name>.yaml`` in ``directory``.

    A drawn plant goes beside it as ``<name>_vehicle.yaml``; the controller keeps the
    scenario's controller vehicle file. Returns the scenario file's path.
    """
    vehicle = os.path.abspath(scenario.vehicle_file)
    if plant is not None:
        vehicle_file = os.path.join(directory, f'{name}_vehicle.yaml')
        write_yaml(vehicle_file, vehicle_mapping(replace(plant, name=f'{name}_vehicle')),
                   'drawn plant of a robustness study')
        vehicle = os.path.basename(vehicle_file)
    data = scenario_mapping(replace(scenario, name=name), vehicle,
                            os.path.abspath(scenario.controller_vehicle_file))
    return write_yaml(os.path.join(directory, f'{name}.yaml'), data, comment)
