"""
Newton-Euler rigid body with four motor-driven rotors (the corrected seed Eq. 1).

State layout (all SI, see docs/PHYSICS.md for the derivation and sign conventions):

====  ==========================================================
0-2   roll, pitch, yaw (ZYX Euler, body FLU to world ENU) [rad]
3-5   body rates p, q, r [rad/s]
6-9   propeller speeds w1..w4 [rad/s], rotor 1 front, 2 right, 3 rear, 4 left
10-12 position x, y, z in ENU [m]            (free flight only)
13-15 velocity vx, vy, vz in ENU [m/s]       (free flight only)
====  ==========================================================

Body rates follow I dw/dt = tau - w x (I w + h_r) with the rotor angular momentum
h_r = Jr (w1 - w2 + w3 - w4) z_b = -Jr Omega z_b; the yaw torque includes the
reaction to rotor acceleration, -Jr d/dt(w1 - w2 + w3 - w4).
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from quad_plant.vehicle import VehicleParameters

ATTITUDE_STATE_SIZE = 10
FREE_FLIGHT_STATE_SIZE = 16
ROLL, PITCH, YAW, P, Q, R = range(6)
ROTORS = slice(6, 10)
POSITION = slice(10, 13)
VELOCITY = slice(13, 16)

#: f(state, voltages, b, d, disturbance_torque) -> state derivative
Derivative = Callable[[Sequence[float], Sequence[float], float, float, Sequence[float]],
                      list[float]]


def make_derivative(vehicle: VehicleParameters, free_flight: bool) -> Derivative:
    """
    Return the state derivative for ``vehicle`` with its constants bound for speed.

    In attitude mode (the paper's test stand) translation is locked and only the
    first ten states exist.
    """
    ixx, iyy, izz = vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz
    arm = vehicle.arm_length
    jr = vehicle.rotor_inertia
    mass, gravity = vehicle.mass, vehicle.gravity
    motor = vehicle.motor
    gear = motor.gear_ratio
    electrical_gain = motor.torque_constant / motor.resistance
    back_emf = motor.back_emf_constant * gear
    load_gain = 1.0 / (motor.gearbox_efficiency * gear)
    inverse_inertia = 1.0 / (gear * motor.reflected_inertia)
    v_min, v_max = motor.voltage_min, motor.voltage_max
    sin, cos, tan = math.sin, math.cos, math.tan

    def derivative(x: Sequence[float], voltages: Sequence[float], b: float, d: float,
                   disturbance: Sequence[float]) -> list[float]:
        phi, theta, _psi, p, q, r, w1, w2, w3, w4 = x[:10]
        u1, u2, u3, u4 = voltages
        u1 = v_min if u1 < v_min else v_max if u1 > v_max else u1
        u2 = v_min if u2 < v_min else v_max if u2 > v_max else u2
        u3 = v_min if u3 < v_min else v_max if u3 > v_max else u3
        u4 = v_min if u4 < v_min else v_max if u4 > v_max else u4
        s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
        dl = d * load_gain
        dw1 = (electrical_gain * (u1 - back_emf * w1) - dl * s1) * inverse_inertia
        dw2 = (electrical_gain * (u2 - back_emf * w2) - dl * s2) * inverse_inertia
        dw3 = (electrical_gain * (u3 - back_emf * w3) - dl * s3) * inverse_inertia
        dw4 = (electrical_gain * (u4 - back_emf * w4) - dl * s4) * inverse_inertia
        omega_residual = w2 + w4 - w1 - w3
        tau_x = arm * b * (s4 - s2) + disturbance[0]
        tau_y = arm * b * (s3 - s1) + disturbance[1]
        tau_z = (d * (s2 + s4 - s1 - s3) - jr * (dw1 - dw2 + dw3 - dw4)
                 + disturbance[2])
        dp = ((iyy - izz) * q * r + jr * omega_residual * q + tau_x) / ixx
        dq = ((izz - ixx) * p * r - jr * omega_residual * p + tau_y) / iyy
        dr = ((ixx - iyy) * p * q + tau_z) / izz
        sp, cp = sin(phi), cos(phi)
        ct = cos(theta)
        lift = q * sp + r * cp
        rates = [p + lift * tan(theta), q * cp - r * sp, lift / ct,
                 dp, dq, dr, dw1, dw2, dw3, dw4]
        if not free_flight:
            return rates
        psi = x[2]
        st, cs, ss = sin(theta), cos(psi), sin(psi)
        specific_thrust = b * (s1 + s2 + s3 + s4) / mass
        rates.extend(x[13:16])
        rates.append((cs * st * cp + ss * sp) * specific_thrust)
        rates.append((ss * st * cp - cs * sp) * specific_thrust)
        rates.append(ct * cp * specific_thrust - gravity)
        return rates

    return derivative


def body_torques(vehicle: VehicleParameters, rotor_speeds: Sequence[float], b: float,
                 d: float) -> tuple[float, float, float]:
    """Steady body torques (no rotor-acceleration reaction) of four rotor speeds."""
    s1, s2, s3, s4 = (w * w for w in rotor_speeds)
    arm = vehicle.arm_length
    return arm * b * (s4 - s2), arm * b * (s3 - s1), d * (s2 + s4 - s1 - s3)
