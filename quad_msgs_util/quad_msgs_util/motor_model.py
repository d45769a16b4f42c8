"""
Brushless DC motor with gearbox driving a propeller (seed Eq. 2).

(J_p / (eta r^2) + J_m) dw_m/dt = k_t / R (u - k_w w_m) - d w_m^2 / (eta r^3),
with motor speed w_m = r w, w the propeller speed. The plant integrates the
propeller speed w, so the equation is divided through by r.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class MotorParameters:
    """Electrical and mechanical constants of one motor + gearbox + propeller."""

    torque_constant: float
    back_emf_constant: float
    resistance: float
    inertia: float
    propeller_inertia: float
    gear_ratio: float
    gearbox_efficiency: float
    voltage_min: float
    voltage_max: float

    @property
    def reflected_inertia(self) -> float:
        """Inertia seen by the motor shaft, J_p / (eta r^2) + J_m [kg m^2]."""
        r = self.gear_ratio
        return self.propeller_inertia / (self.gearbox_efficiency * r * r) + self.inertia

    def propeller_acceleration(self, voltage: float, speed: float, drag: float) -> float:
        """Propeller angular acceleration [rad/s^2] from seed Eq. (2)."""
        r = self.gear_ratio
        electrical = self.torque_constant / self.resistance * (
            voltage - self.back_emf_constant * r * speed)
        load = drag * speed * speed / (self.gearbox_efficiency * r)
        return (electrical - load) / (r * self.reflected_inertia)

    def steady_voltage(self, speed: float, drag: float) -> float:
        """Voltage that holds the propeller at ``speed`` in steady state."""
        r = self.gear_ratio
        return (self.back_emf_constant * r * speed
                + self.resistance * drag * speed * speed
                / (self.gearbox_efficiency * r * self.torque_constant))

    def steady_speed(self, voltage: float, drag: float) -> float:
        """Propeller speed reached in steady state at ``voltage`` (>= 0)."""
        r = self.gear_ratio
        a = self.resistance * drag / (self.gearbox_efficiency * r * self.torque_constant)
        b = self.back_emf_constant * r
        if voltage <= 0.0:
            return 0.0
        return (-b + math.sqrt(b * b + 4.0 * a * voltage)) / (2.0 * a)

    def time_constant(self, speed: float, drag: float) -> float:
        """Small-signal time constant [s] of the propeller speed around ``speed``."""
        r = self.gear_ratio
        damping = (self.torque_constant * self.back_emf_constant * r / self.resistance
                   + 2.0 * drag * speed / (self.gearbox_efficiency * r))
        return r * self.reflected_inertia / damping
