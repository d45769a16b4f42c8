"""
LiPo battery: open-circuit voltage from state of charge, internal resistance, coulomb counting.

Model (the "Rint" equivalent circuit, the simplest that sags under load):

    V_oc  = cells * OCV_cell(SoC)               piecewise-linear table
    V     = V_oc - I R                           terminal voltage under load current I
    dSoC/dt = -I / (3600 C)                       C in Ah

The motors draw electrical power ``P = sum max(u_k i_k, 0)`` with the armature current
``i_k = (u_k - k_w r w_k) / R_m`` of seed Eq. (2) (no regeneration: ESCs of small quadrotors
do not feed braking energy back). The pack delivers ``P / efficiency`` at its terminals, so the
load current solves ``I (V_oc - I R) = P / efficiency``:
``I = 2 P' / (V_oc + sqrt(V_oc^2 - 4 R P'))``. The voltage a motor can get is the terminal
voltage of the previous physics step (one step of lag, 1 ms, which keeps the step explicit).
A load above the pack's maximum power ``V_oc^2 / 4R`` gets that maximum (``I = V_oc / 2R``,
``overloaded``), not the negative terminal voltage the constant-power solution would give.

Default OCV table: the Li-ion polymer cell fit of Chen and Rincon-Mora, "Accurate electrical
battery model capable of predicting runtime and I-V performance", IEEE Trans. Energy
Conversion 21(2), 2006 (as widely reproduced; primary PDF not checked by us):
``V_oc(SoC) = -1.031 exp(-35 SoC) + 3.685 + 0.2156 SoC - 0.1178 SoC^2 + 0.3201 SoC^3`` [V per
cell], sampled every 5 % of SoC. A linear table keeps the model exact to reason about (on one
segment the constant-current sag has a closed form, which the test checks).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from quad_msgs_util.motor_model import MotorParameters
from quad_plant.realism.checks import (boolean, finite_number, integer, known_keys, mapping,
                                       RealismConfigError, vector)

KEY = 'realism.battery'

#: sensor_msgs/BatteryState constants used here (a test checks them against the message).
POWER_SUPPLY_STATUS_DISCHARGING = 2
POWER_SUPPLY_STATUS_NOT_CHARGING = 3
POWER_SUPPLY_HEALTH_GOOD = 1
POWER_SUPPLY_HEALTH_DEAD = 3
POWER_SUPPLY_TECHNOLOGY_LIPO = 3


def chen_rincon_mora_ocv(soc: Any) -> np.ndarray:
    """Open-circuit voltage [V] of one Li-ion polymer cell at ``soc`` (Chen & Rincon-Mora 2006)."""
    s = np.asarray(soc, dtype=float)
    return -1.031 * np.exp(-35.0 * s) + 3.685 + 0.2156 * s - 0.1178 * s * s + 0.3201 * s ** 3


DEFAULT_OCV_SOC = tuple(round(0.05 * k, 2) for k in range(21))
DEFAULT_OCV_CELL_VOLTAGE = tuple(round(float(v), 4)
                                 for v in chen_rincon_mora_ocv(DEFAULT_OCV_SOC))


@dataclass(frozen=True)
class BatteryConfig:
    """Battery pack; ``enabled: false`` (the default) leaves the motor supply ideal."""

    enabled: bool = False
    cells: int = 3
    capacity: float = 2.2                 # Ah [ours: a typical 3S pack for a 0.65 kg vehicle]
    internal_resistance: float = 0.045    # ohm, whole pack [ours: 15 mOhm per cell, typical]
    initial_soc: float = 1.0
    efficiency: float = 1.0               # ESC: motor electrical power / battery power
    cutoff_cell_voltage: float = 3.0      # V: below it the pack reports health DEAD
    ocv_soc: tuple[float, ...] = field(default=DEFAULT_OCV_SOC)
    ocv_cell_voltage: tuple[float, ...] = field(default=DEFAULT_OCV_CELL_VOLTAGE)

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        boolean(f'{KEY}.enabled', self.enabled)
        integer(f'{KEY}.cells', self.cells, 1, 24)
        finite_number(f'{KEY}.capacity', self.capacity, 0.0, strictly_above=True)
        finite_number(f'{KEY}.internal_resistance', self.internal_resistance, 0.0)
        finite_number(f'{KEY}.initial_soc', self.initial_soc, 0.0, 1.0)
        finite_number(f'{KEY}.efficiency', self.efficiency, 0.0, 1.0, strictly_above=True)
        finite_number(f'{KEY}.cutoff_cell_voltage', self.cutoff_cell_voltage, 0.0)
        for name in ('ocv_soc', 'ocv_cell_voltage'):
            if not isinstance(getattr(self, name), (list, tuple)):
                raise RealismConfigError(f'{KEY}.{name} = {getattr(self, name)!r}: must be a '
                                         'list of numbers')
        soc = vector(f'{KEY}.ocv_soc', self.ocv_soc, len(self.ocv_soc), 0.0)
        volts = vector(f'{KEY}.ocv_cell_voltage', self.ocv_cell_voltage,
                       len(self.ocv_cell_voltage), 0.0)
        if len(soc) < 2 or len(soc) != len(volts):
            raise RealismConfigError(
                f'{KEY}.ocv_soc / ocv_cell_voltage: must be two lists of the same length >= 2 '
                f'(got {len(soc)} and {len(volts)})')
        if soc[0] != 0.0 or soc[-1] != 1.0 or any(b <= a for a, b in zip(soc, soc[1:])):
            raise RealismConfigError(
                f'{KEY}.ocv_soc = {list(soc)}: must rise strictly from 0 to 1')
        if any(b < a for a, b in zip(volts, volts[1:])):
            raise RealismConfigError(
                f'{KEY}.ocv_cell_voltage = {list(volts)}: must not decrease with SoC')
        object.__setattr__(self, 'ocv_soc', soc)
        object.__setattr__(self, 'ocv_cell_voltage', volts)

    @classmethod
    def from_mapping(cls, data: Any, key: str = KEY) -> 'BatteryConfig':
        """Parse the ``realism.battery`` mapping (missing keys take the defaults)."""
        data = mapping(key, data)
        known_keys(key, data, ('enabled', 'cells', 'capacity', 'internal_resistance',
                               'initial_soc', 'efficiency', 'cutoff_cell_voltage', 'ocv_soc',
                               'ocv_cell_voltage'))
        return cls(**dict(data))

    def open_circuit_voltage(self, soc: Any) -> np.ndarray:
        """Pack open-circuit voltage [V] at ``soc`` (linear between the table's points)."""
        return self.cells * np.interp(np.clip(soc, 0.0, 1.0), self.ocv_soc,
                                      self.ocv_cell_voltage)


def motor_electrical_power(motor: MotorParameters, voltages: Any, speeds: Any) -> np.ndarray:
    """
    Electrical power [W] the motors of each vehicle draw, (n, 4) voltages/speeds -> (n,).

    ``i = (u - k_w r w) / R`` per motor (seed Eq. 2), ``P = sum max(u i, 0)``: a motor driven
    above its back-EMF speed (braking) draws nothing and returns nothing.
    """
    u = np.asarray(voltages, dtype=float)
    w = np.asarray(speeds, dtype=float)
    current = (u - motor.back_emf_constant * motor.gear_ratio * w) / motor.resistance
    return np.sum(np.maximum(u * current, 0.0), axis=-1)


def cap_voltages(voltages: Any, available: Any, voltage_min: float = 0.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """
    Cap commanded voltages (n, 4) by the voltage each pack can give (n,): (capped, saturated).

    ``saturated`` (n, 4) marks the motors the battery limited, for the bag and /diagnostics.
    The cap never goes below ``voltage_min`` (a flat pack still cannot drive a motor backwards).
    """
    u = np.asarray(voltages, dtype=float)
    limit = np.maximum(np.asarray(available, dtype=float), voltage_min)[..., None]
    return np.minimum(u, limit), u > limit


@dataclass(frozen=True)
class BatteryStateFields:
    """The values of a sensor_msgs/BatteryState (header excluded), no ROS import needed."""

    voltage: float
    temperature: float
    current: float
    charge: float
    capacity: float
    design_capacity: float
    percentage: float
    power_supply_status: int
    power_supply_health: int
    power_supply_technology: int
    present: bool
    cell_voltage: tuple[float, ...]
    cell_temperature: tuple[float, ...]
    location: str
    serial_number: str


class Battery:
    """Batched battery packs (leading axis = vehicle), all of one configuration."""

    def __init__(self, config: BatteryConfig, vehicles: int = 1) -> None:
        self.config = config
        self.vehicles = integer('vehicles', vehicles, 1)
        self.soc = np.full(vehicles, config.initial_soc)
        self.current = np.zeros(vehicles)
        self.voltage = config.open_circuit_voltage(self.soc)
        #: Whether the load asked for more than the pack's maximum power V_oc^2 / 4R.
        self.overloaded = np.zeros(vehicles, dtype=bool)

    @property
    def available_voltage(self) -> np.ndarray:
        """Voltage [V] a motor can get now: the terminal voltage at the last load (inf if off)."""
        if not self.config.enabled:
            return np.full(self.vehicles, math.inf)
        return self.voltage

    def step_current(self, current: Any, dt: float) -> np.ndarray:
        """Draw ``current`` [A] (n,) for ``dt`` [s]; return the terminal voltage at the end."""
        current = np.broadcast_to(np.asarray(current, dtype=float), (self.vehicles,)).copy()
        self.soc = np.clip(self.soc - current * dt / (3600.0 * self.config.capacity), 0.0, 1.0)
        self.current = current
        self.voltage = (self.config.open_circuit_voltage(self.soc)
                        - current * self.config.internal_resistance)
        return self.voltage

    def load_current(self, power: Any) -> np.ndarray:
        """Return the current [A] delivering ``power`` [W] (n,) to the ESCs at the present SoC."""
        p = np.maximum(np.asarray(power, dtype=float), 0.0) / self.config.efficiency
        ocv = self.config.open_circuit_voltage(self.soc)
        r = self.config.internal_resistance
        discriminant = ocv * ocv - 4.0 * r * p
        self.overloaded = discriminant < 0.0
        root = np.sqrt(np.maximum(discriminant, 0.0))
        with np.errstate(divide='ignore', invalid='ignore'):
            current = np.where(p > 0.0, 2.0 * p / (ocv + root), 0.0)
            # More than the pack can give: it gives its most, at the maximum-power point
            # I = V_oc / 2R (terminal voltage V_oc / 2), not the negative voltage of 2P/V_oc.
            current = np.where(self.overloaded, ocv / (2.0 * r), current)
        return current

    def step_power(self, power: Any, dt: float) -> np.ndarray:
        """Deliver ``power`` [W] (n,) for ``dt`` [s] (per physics step); return the voltage."""
        return self.step_current(self.load_current(power), dt)

    def step_power_one(self, power: float, dt: float) -> float:
        """
        :meth:`step_power` of a one-pack battery in plain floats (the plant calls it per step).

        The same equations (np.interp's formula for the table), at a tenth of the cost of
        numpy on arrays of one; a test checks both agree.
        """
        c = self.config
        r = c.internal_resistance
        soc = float(self.soc[0])
        p = max(float(power), 0.0) / c.efficiency
        ocv = self._ocv_one(soc)
        discriminant = ocv * ocv - 4.0 * r * p
        overloaded = discriminant < 0.0
        if overloaded:
            current = ocv / (2.0 * r)
        else:
            current = 2.0 * p / (ocv + math.sqrt(discriminant)) if p > 0.0 else 0.0
        soc = min(max(soc - current * dt / (3600.0 * c.capacity), 0.0), 1.0)
        voltage = self._ocv_one(soc) - current * r
        self.overloaded[0], self.soc[0], self.current[0], self.voltage[0] = (
            overloaded, soc, current, voltage)
        return voltage

    def _ocv_one(self, soc: float) -> float:
        """Pack open-circuit voltage at one ``soc`` (np.interp's formula, clipped to [0, 1])."""
        xs, ys = self.config.ocv_soc, self.config.ocv_cell_voltage
        x = min(max(soc, 0.0), 1.0)
        j = min(max(bisect_right(xs, x) - 1, 0), len(xs) - 2)
        slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
        return self.config.cells * (slope * (x - xs[j]) + ys[j])

    def state_fields(self, index: int = 0) -> BatteryStateFields:
        """sensor_msgs/BatteryState values of vehicle ``index`` (current < 0 while discharging)."""
        c = self.config
        voltage = float(self.voltage[index])
        current = float(self.current[index])
        cell = voltage / c.cells
        return BatteryStateFields(
            voltage=voltage, temperature=math.nan, current=-current,
            charge=float(self.soc[index]) * c.capacity, capacity=c.capacity,
            design_capacity=c.capacity, percentage=float(self.soc[index]),
            power_supply_status=(POWER_SUPPLY_STATUS_DISCHARGING if current > 0.0
                                 else POWER_SUPPLY_STATUS_NOT_CHARGING),
            power_supply_health=(POWER_SUPPLY_HEALTH_DEAD if cell < c.cutoff_cell_voltage
                                 else POWER_SUPPLY_HEALTH_GOOD),
            power_supply_technology=POWER_SUPPLY_TECHNOLOGY_LIPO, present=True,
            cell_voltage=(cell,) * c.cells, cell_temperature=(math.nan,) * c.cells,
            location='', serial_number='')
