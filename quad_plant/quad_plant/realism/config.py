"""
The ``realism:`` section of a scenario file, parsed and validated into one frozen config.

Everything is off by default: an absent or empty section gives exactly today's plant (exact
state, ideal supply, healthy motors, still air). Example::

    realism:
      seed: 7
      imu: {gyroscope_noise_density: 1.7e-4, gyroscope_random_walk: 1.9e-5,
            accelerometer_noise_density: 2.0e-3, accelerometer_random_walk: 3.0e-3,
            update_rate: 500.0, delay: 0.002}
      orientation: {estimator: mahony, kp: 2.0, ki: 1.0}
      battery: {enabled: true, capacity: 2.2, internal_resistance: 0.045}
      faults:
        - {kind: propeller, motor: 2, start: 5.0, end: 10.0, thrust_scale: 0.8, drag_scale: 1.0}
      wind: {enabled: true, speed_20ft: 5.0, direction: 0.0, altitude: 2.0}
      drag: {body: [5.0e-3, 5.0e-3, 1.0e-2], rotor: [1.19e-4, 2.32e-4]}

The dict comes from the project's YAML reader; this module only checks it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from quad_plant.realism.battery import BatteryConfig
from quad_plant.realism.checks import integer, known_keys, mapping, RealismConfigError
from quad_plant.realism.faults import faults_from_list, MotorFault
from quad_plant.realism.imu import ImuConfig
from quad_plant.realism.orientation import OrientationConfig
from quad_plant.realism.wind import DragParameters, WindConfig

KEY = 'realism'
SECTIONS = ('seed', 'imu', 'orientation', 'battery', 'faults', 'wind', 'drag')


@dataclass(frozen=True)
class RealismConfig:
    """All realism models of one scenario; the defaults change nothing."""

    seed: int = 0
    imu: ImuConfig = field(default_factory=ImuConfig)
    orientation: OrientationConfig = field(default_factory=OrientationConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    faults: tuple[MotorFault, ...] = ()
    wind: WindConfig = field(default_factory=WindConfig)
    drag: DragParameters = field(default_factory=DragParameters)

    def __post_init__(self) -> None:
        """Check the seed (each section checks itself)."""
        integer(f'{KEY}.seed', self.seed, 0, 2 ** 63 - 1)

    @property
    def active(self) -> bool:
        """Whether any model changes the plant (False: the plant is exactly today's)."""
        return (self.imu.noisy or self.imu.delay > 0.0 or self.imu.update_rate is not None
                or self.orientation.estimator != 'exact' or self.battery.enabled
                or bool(self.faults) or self.wind.enabled or not self.drag.neutral)

    def check_plant_mode(self, mode: str) -> None:
        """Refuse combinations the models do not hold for (one-line error)."""
        if mode == 'free_flight' and self.orientation.estimator == 'mahony':
            raise RealismConfigError(
                f'{KEY}.orientation.estimator = mahony: allowed in attitude mode only (the '
                'filter takes the accelerometer for gravity, which holds on the test stand); '
                'use exact in free_flight')


def realism_from_mapping(data: Any, key: str = KEY) -> RealismConfig:
    """Parse a ``realism`` mapping as read from YAML (None or absent: all off)."""
    data = mapping(key, data)
    known_keys(key, data, SECTIONS)
    return RealismConfig(
        seed=data.get('seed', 0),
        imu=ImuConfig.from_mapping(data.get('imu'), f'{key}.imu'),
        orientation=OrientationConfig.from_mapping(data.get('orientation'),
                                                   f'{key}.orientation'),
        battery=BatteryConfig.from_mapping(data.get('battery'), f'{key}.battery'),
        faults=faults_from_list(data.get('faults'), f'{key}.faults'),
        wind=WindConfig.from_mapping(data.get('wind'), f'{key}.wind'),
        drag=DragParameters.from_mapping(data.get('drag'), f'{key}.drag'),
    )
