"""
The position-controller example's parameters as one table, and what they build (no ROS).

The node (quad_control.examples.position_controller_node) declares every parameter of
:data:`POSITION_PARAMETERS` with its descriptor and checks each value twice, as the plant and
the controller do: the start-up overrides before anything is declared (a bad value is a
one-line error naming it) and every run-time change before it is applied (a refused value
keeps the old one). :func:`settings_from_values` turns checked values into the law's objects,
so a combination the table cannot express (thrust limits around the weight) is refused the
same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from quad_control.examples.position_law import (PositionGains, VehicleLimits, Waypoint,
                                                waypoints_from_flat)
from quad_msgs_util.parameter_table import by_name, check_value, ParameterSpec

#: The gains of :class:`~quad_control.examples.position_law.PositionGains`, one parameter each.
GAIN_PARAMETERS = (
    ParameterSpec('horizontal_p', 0.6, 'position error -> velocity setpoint, x and y',
                  minimum=0.0, maximum=20.0, unit='1/s'),
    ParameterSpec('vertical_p', 1.5, 'position error -> velocity setpoint, z',
                  minimum=0.0, maximum=20.0, unit='1/s'),
    ParameterSpec('horizontal_v', 1.6, 'velocity error -> acceleration, x and y',
                  minimum=0.0, maximum=50.0, unit='1/s'),
    ParameterSpec('vertical_v', 4.0, 'velocity error -> acceleration, z',
                  minimum=0.0, maximum=50.0, unit='1/s'),
    ParameterSpec('horizontal_i', 0.0, 'velocity error integral -> acceleration, x and y '
                  '(0: the plant has no wind; set it against wind or an attitude bias)',
                  minimum=0.0, maximum=50.0, unit='1/s^2'),
    ParameterSpec('vertical_i', 0.3, 'velocity error integral -> acceleration, z',
                  minimum=0.0, maximum=50.0, unit='1/s^2'),
    ParameterSpec('integral_limit', 1.0, 'most acceleration the integral may give, per axis',
                  minimum=0.0, maximum=20.0, unit='m/s^2'),
    ParameterSpec('max_speed_horizontal', 1.0, 'speed limit of the approach, x and y',
                  minimum=0.01, maximum=20.0, unit='m/s'),
    ParameterSpec('max_speed_vertical', 0.5, 'speed limit of the approach, z',
                  minimum=0.01, maximum=20.0, unit='m/s'),
    ParameterSpec('max_tilt', 0.35, 'most angle between body z and world z asked for',
                  minimum=0.01, maximum=1.2, unit='rad'),
)

POSITION_PARAMETERS = (
    ParameterSpec('waypoints', [0.0, 0.0, 1.0, 0.0], 'x, y, z [m] (world ENU) and yaw [rad] '
                  'of each waypoint, one flat array, flown in order; a new value restarts the '
                  'mission from its first waypoint'),
    ParameterSpec('vehicle_file', '', 'vehicle YAML (mass, gravity and the motors give the '
                  'thrust limits); empty = the installed os4.yaml', read_only=True),
    ParameterSpec('control_rate', 50.0, 'outer-loop rate, in the time of the odom stamps '
                  '(simulated time in lockstep)', read_only=True, minimum=1.0, maximum=1000.0,
                  unit='Hz'),
    ParameterSpec('arrival_radius', 0.05, 'arrival: within this distance of the waypoint',
                  minimum=0.001, maximum=100.0, unit='m'),
    ParameterSpec('arrival_speed', 0.1, 'arrival: and slower than this', minimum=0.001,
                  maximum=100.0, unit='m/s'),
    ParameterSpec('dwell', 0.5, 'arrival: both for this long without a break', minimum=0.0,
                  maximum=600.0, unit='s'),
    *GAIN_PARAMETERS,
    ParameterSpec('thrust_min_fraction', 0.3, 'least thrust asked for, as a fraction of the '
                  'weight (keeps the attitude controllable in a fast descent)',
                  minimum=0.0, maximum=0.99),
    ParameterSpec('thrust_max_fraction', 0.8, 'most thrust asked for, as a fraction of the '
                  "four motors' thrust at full voltage (leaves torque for the attitude)",
                  minimum=0.01, maximum=1.0),
)
SPECS = by_name(POSITION_PARAMETERS)
#: Run-time changes that rebuild the law's gains or limits (the integral is kept).
LAW_NAMES = (frozenset(spec.name for spec in GAIN_PARAMETERS)
             | {'thrust_min_fraction', 'thrust_max_fraction'})
SEQUENCER_NAMES = frozenset({'waypoints', 'arrival_radius', 'arrival_speed', 'dwell'})


@dataclass(frozen=True)
class VehicleNumbers:
    """The vehicle's numbers the limits come from (read from its file by the node)."""

    mass: float  # kg
    gravity: float  # m/s^2
    max_thrust: float  # N: four rotors at the motors' top steady speed


@dataclass(frozen=True)
class PositionSettings:
    """Everything the node builds from its parameters: checked, consistent, ready to fly."""

    waypoints: tuple[Waypoint, ...]
    gains: PositionGains
    limits: VehicleLimits
    arrival_radius: float
    arrival_speed: float
    dwell: float
    control_period: float  # s


def check_parameter(name: str, value: Any) -> str | None:
    """Return why ``value`` is refused for parameter ``name`` (one line), or None."""
    spec = SPECS.get(name)
    if spec is None:
        return None
    if name == 'waypoints':
        if hasattr(value, 'typecode'):  # array.array from rclpy
            value = list(value)
        if isinstance(value, (list, tuple)) and not value:
            return ('parameter waypoints = []: must be x, y, z, yaw per waypoint (a non-empty '
                    'multiple of 4 numbers)')
        reason = check_value(spec, value)
        if reason:
            return reason
        try:
            waypoints_from_flat(value)
        except ValueError as error:
            return f'parameter {error}'
        return None
    return check_value(spec, value)


def settings_from_values(values: Mapping[str, Any], vehicle: VehicleNumbers) -> PositionSettings:
    """
    Build the settings from parameter values (every name of the table).

    Raises a one-line ValueError naming the parameter when a value, or a combination (thrust
    limits that do not bracket the weight), is refused.
    """
    for name in SPECS:
        reason = check_parameter(name, values[name])
        if reason:
            raise ValueError(reason)
    gains = PositionGains(**{spec.name: float(values[spec.name]) for spec in GAIN_PARAMETERS})
    try:
        limits = VehicleLimits.from_vehicle(vehicle.mass, vehicle.gravity, vehicle.max_thrust,
                                            values['thrust_min_fraction'],
                                            values['thrust_max_fraction'])
    except ValueError as error:
        raise ValueError(f'parameters thrust_min_fraction = {values["thrust_min_fraction"]}, '
                         f'thrust_max_fraction = {values["thrust_max_fraction"]}: {error}'
                         ) from None
    return PositionSettings(waypoints_from_flat(values['waypoints']), gains, limits,
                            values['arrival_radius'], values['arrival_speed'], values['dwell'],
                            1.0 / values['control_rate'])
