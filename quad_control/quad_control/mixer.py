"""
From collective thrust and the paper's U1-U3 to rotor speeds and motor voltages.

T = b sum(w_i^2), U1 = b (w4^2 - w2^2), U2 = b (w3^2 - w1^2),
U3 = d (w1^2 - w2^2 + w3^2 - w4^2); inverted exactly, then each squared speed is
clamped to what the motors can reach, and voltages come from the motor model at
steady state (the inverse of seed Eq. 2 with dw/dt = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quad_plant.vehicle import VehicleParameters


@dataclass(frozen=True)
class MixerOutput:
    """Rotor speeds aimed at, the voltages that hold them, and whether any was clamped."""

    rotor_speeds: tuple[float, float, float, float]
    voltages: tuple[float, float, float, float]
    saturated: bool


class Mixer:
    """Exact inverse of the rotor allocation, with saturation reported."""

    def __init__(self, vehicle: VehicleParameters) -> None:
        self.vehicle = vehicle
        self.b = vehicle.thrust_coefficient
        self.d = vehicle.drag_coefficient
        motor = vehicle.motor
        self.max_speed = motor.steady_speed(motor.voltage_max, self.d)
        self.min_speed = motor.steady_speed(motor.voltage_min, self.d)

    def mix(self, thrust: float, u1: float, u2: float, u3: float) -> MixerOutput:
        """Rotor speeds and voltages for thrust [N], U1, U2 [N] and U3 [N m]."""
        b, d = self.b, self.d
        sum13 = 0.5 * (thrust / b + u3 / d)
        sum24 = 0.5 * (thrust / b - u3 / d)
        squares = (0.5 * (sum13 - u2 / b), 0.5 * (sum24 - u1 / b),
                   0.5 * (sum13 + u2 / b), 0.5 * (sum24 + u1 / b))
        low, high = self.min_speed ** 2, self.max_speed ** 2
        saturated = False
        speeds = []
        for square in squares:
            if square < low:
                square, saturated = low, True
            elif square > high:
                square, saturated = high, True
            speeds.append(math.sqrt(square))
        motor = self.vehicle.motor
        voltages = tuple(min(max(motor.steady_voltage(w, d), motor.voltage_min),
                             motor.voltage_max) for w in speeds)
        return MixerOutput(tuple(speeds), voltages, saturated)  # type: ignore[arg-type]
