"""
Vehicle parameters: one YAML file per vehicle, validated on load.

A bad file must never reach the physics: every value is checked here and a
problem is reported as one line naming the file, the key and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
import os
from typing import Any, Mapping

from quad_msgs_util.motor_model import MotorParameters
from quad_msgs_util.propeller_model import hover_coefficients, RotorGeometry
from quad_msgs_util.yaml_reader import read_yaml

THRUST_MODELS = ('bemt', 'tabulated')


class VehicleFileError(ValueError):
    """A vehicle file is missing, malformed or holds a value out of range."""


@dataclass(frozen=True)
class VehicleParameters:
    """Physical parameters of one quadrotor (SI units, FLU body frame)."""

    name: str
    mass: float
    arm_length: float
    gravity: float
    inertia_xx: float
    inertia_yy: float
    inertia_zz: float
    rotor_inertia: float
    thrust_model: str
    tabulated_thrust_coefficient: float
    tabulated_drag_coefficient: float
    rotor: RotorGeometry
    motor: MotorParameters

    @property
    def thrust_coefficient(self) -> float:
        """Hover thrust coefficient b [N s^2] of the selected thrust model."""
        if self.thrust_model == 'tabulated':
            return self.tabulated_thrust_coefficient
        return self.rotor.thrust_factor(hover_coefficients(self.rotor)[0])

    @property
    def drag_coefficient(self) -> float:
        """Hover drag-torque coefficient d [N m s^2] of the selected thrust model."""
        if self.thrust_model == 'tabulated':
            return self.tabulated_drag_coefficient
        return self.rotor.torque_factor(hover_coefficients(self.rotor)[1])

    @property
    def hover_rotor_speed(self) -> float:
        """Propeller speed [rad/s] at which four rotors carry the weight."""
        return math.sqrt(self.mass * self.gravity / (4.0 * self.thrust_coefficient))

    def scaled_inertia(self, factor: float) -> 'VehicleParameters':
        """Return a copy with every body inertia multiplied by ``factor``."""
        return replace(self, inertia_xx=self.inertia_xx * factor,
                       inertia_yy=self.inertia_yy * factor,
                       inertia_zz=self.inertia_zz * factor)


def _number(data: Mapping[str, Any], key: str, where: str, path: str,
            minimum: float | None = None, strictly: bool = True,
            maximum: float | None = None) -> float:
    """Fetch a finite number from a mapping and check its range."""
    full = f'{where}.{key}' if where else key
    bounds = []
    if minimum is not None:
        bounds.append(f'{">" if strictly else ">="} {minimum}')
    if maximum is not None:
        bounds.append(f'<= {maximum}')
    allowed = f'a finite number {" and ".join(bounds)}'.rstrip()
    if key not in data:
        raise VehicleFileError(f'{path}: missing key {full}: must be {allowed}')
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise VehicleFileError(f'{path}: {full} = {value!r}: must be {allowed}')
    value = float(value)
    too_low = minimum is not None and (value <= minimum if strictly else value < minimum)
    if too_low or (maximum is not None and value > maximum):
        raise VehicleFileError(f'{path}: {full} = {value}: must be {allowed}')
    return value


def _section(data: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
    """Fetch a nested mapping."""
    value = data.get(key)
    if not isinstance(value, Mapping):
        raise VehicleFileError(f'{path}: {key} must be a mapping')
    return value


def vehicle_from_mapping(data: Any, path: str = '<vehicle>') -> VehicleParameters:
    """Build and validate parameters from an already parsed YAML document."""
    if not isinstance(data, Mapping):
        raise VehicleFileError(f'{path}: top level must be a mapping of vehicle keys')
    name = data.get('name', os.path.splitext(os.path.basename(path))[0])
    thrust_model = data.get('thrust_model', 'bemt')
    if thrust_model not in THRUST_MODELS:
        raise VehicleFileError(
            f'{path}: thrust_model = {thrust_model!r}: must be one of {", ".join(THRUST_MODELS)}')
    inertia = _section(data, 'inertia', path)
    tab = _section(data, 'tabulated', path)
    rotor = _section(data, 'rotor', path)
    motor = _section(data, 'motor', path)
    blades = rotor.get('blades')
    if isinstance(blades, bool) or not isinstance(blades, int) or blades < 1:
        raise VehicleFileError(f'{path}: rotor.blades = {blades!r}: must be an integer >= 1')
    geometry = RotorGeometry(
        blades=blades,
        radius=_number(rotor, 'radius', 'rotor', path, 0.0),
        chord=_number(rotor, 'chord', 'rotor', path, 0.0),
        pitch_root=_number(rotor, 'pitch_root', 'rotor', path, 0.0, maximum=math.pi / 2),
        twist=_number(rotor, 'twist', 'rotor', path, -math.pi / 2, maximum=math.pi / 2),
        lift_slope=_number(rotor, 'lift_slope', 'rotor', path, 0.0),
        profile_drag=_number(rotor, 'profile_drag', 'rotor', path, 0.0, strictly=False),
        air_density=_number(rotor, 'air_density', 'rotor', path, 0.0),
    )
    if geometry.solidity >= 1.0:
        raise VehicleFileError(
            f'{path}: rotor.chord = {geometry.chord}: solidity blades*chord/(pi*radius) '
            f'= {geometry.solidity:.3f} must be < 1')
    motor_parameters = MotorParameters(
        torque_constant=_number(motor, 'torque_constant', 'motor', path, 0.0),
        back_emf_constant=_number(motor, 'back_emf_constant', 'motor', path, 0.0),
        resistance=_number(motor, 'resistance', 'motor', path, 0.0),
        inertia=_number(motor, 'inertia', 'motor', path, 0.0, strictly=False),
        propeller_inertia=_number(motor, 'propeller_inertia', 'motor', path, 0.0),
        gear_ratio=_number(motor, 'gear_ratio', 'motor', path, 0.0),
        gearbox_efficiency=_number(motor, 'gearbox_efficiency', 'motor', path, 0.0,
                                   maximum=1.0),
        voltage_min=_number(motor, 'voltage_min', 'motor', path, 0.0, strictly=False),
        voltage_max=_number(motor, 'voltage_max', 'motor', path, 0.0),
    )
    if motor_parameters.voltage_max <= motor_parameters.voltage_min:
        raise VehicleFileError(
            f'{path}: motor.voltage_max = {motor_parameters.voltage_max}: must be > '
            f'motor.voltage_min = {motor_parameters.voltage_min}')
    vehicle = VehicleParameters(
        name=str(name),
        mass=_number(data, 'mass', '', path, 0.0),
        arm_length=_number(data, 'arm_length', '', path, 0.0),
        gravity=_number(data, 'gravity', '', path, 0.0, strictly=False),
        inertia_xx=_number(inertia, 'xx', 'inertia', path, 0.0),
        inertia_yy=_number(inertia, 'yy', 'inertia', path, 0.0),
        inertia_zz=_number(inertia, 'zz', 'inertia', path, 0.0),
        rotor_inertia=_number(data, 'rotor_inertia', '', path, 0.0, strictly=False),
        thrust_model=thrust_model,
        tabulated_thrust_coefficient=_number(tab, 'thrust_coefficient', 'tabulated', path, 0.0),
        tabulated_drag_coefficient=_number(tab, 'drag_coefficient', 'tabulated', path, 0.0),
        rotor=geometry,
        motor=motor_parameters,
    )
    ixx, iyy, izz = vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz
    if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
        raise VehicleFileError(
            f'{path}: inertia = ({ixx}, {iyy}, {izz}): principal inertias must satisfy the '
            'triangle inequality (each <= sum of the other two)')
    top_speed = motor_parameters.steady_speed(motor_parameters.voltage_max,
                                              vehicle.drag_coefficient)
    hover_speed = vehicle.hover_rotor_speed
    if top_speed <= hover_speed:
        raise VehicleFileError(
            f'{path}: motor.voltage_max = {motor_parameters.voltage_max}: gives a top rotor '
            f'speed of {top_speed:.1f} rad/s, must exceed the hover speed {hover_speed:.1f} rad/s')
    return vehicle


def load_vehicle(path: str) -> VehicleParameters:
    """Load and validate a vehicle YAML file."""
    data = read_yaml(path, 'vehicle', VehicleFileError)
    return vehicle_from_mapping(data, path)


def default_vehicle_file(name: str = 'os4') -> str:
    """Path of a vehicle file shipped with quad_msgs_util (source tree or install space)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', 'config', f'{name}.yaml')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('quad_msgs_util'), 'config',
                                       f'{name}.yaml'))
    except (ImportError, LookupError, ValueError, OSError):
        pass
    for candidate in candidates:
        if os.path.isfile(candidate):
            return os.path.normpath(candidate)
    raise VehicleFileError(f'{name}: no vehicle file {name}.yaml in {", ".join(candidates)}')
