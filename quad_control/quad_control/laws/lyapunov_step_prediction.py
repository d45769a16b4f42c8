"""
Closed-form prediction of the Lyapunov roll step, to explain the reproduction numbers.

With small angles and instant motors, U1 = -(1/b1)(phi - phi_d) - k1 p and
phi'' = b1 U1 give phi'' + b1 k1 phi' + (phi - phi_d) = 0: natural frequency
1 rad/s whatever the vehicle, damping ratio zeta = b1 k1 / 2 with b1 = l / Ixx.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quad_msgs_util.vehicle_parameters import VehicleParameters


@dataclass(frozen=True)
class SecondOrderStep:
    """Step metrics of the unit-frequency second-order closed loop."""

    damping_ratio: float
    overshoot_pct: float
    settling_time: float
    rise_time: float


def lyapunov_roll_step(vehicle: VehicleParameters, k1: float, band: float = 0.02,
                       step: float = 1e-4, horizon: float = 60.0) -> SecondOrderStep:
    """Overshoot, 2 % settling and 10-90 % rise of phi'' + b1 k1 phi' + phi = 1."""
    zeta = vehicle.arm_length / vehicle.inertia_xx * k1 / 2.0
    overshoot = (100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
                 if zeta < 1.0 else 0.0)
    # Exact response sampled finely: y(t) = 1 - e^{-zeta t}(cos wd t + zeta/wd sin wd t).
    settling = rise_start = rise_end = math.nan
    count = int(horizon / step)
    for index in range(count + 1):
        t = index * step
        if zeta < 1.0:
            wd = math.sqrt(1.0 - zeta * zeta)
            y = 1.0 - math.exp(-zeta * t) * (math.cos(wd * t) + zeta / wd * math.sin(wd * t))
        else:
            y = 1.0 - math.exp(-t) * (1.0 + t)  # critically damped bound
        if math.isnan(rise_start) and y >= 0.1:
            rise_start = t
        if math.isnan(rise_end) and y >= 0.9:
            rise_end = t
        if abs(y - 1.0) > band:
            settling = t + step
    return SecondOrderStep(zeta, overshoot, settling, rise_end - rise_start)
