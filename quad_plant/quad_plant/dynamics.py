"""
Newton-Euler rigid body with four motor-driven rotors (the corrected seed Eq. 1).

Two attitude models share the rotor and body-rate equations and differ only in how
the attitude is carried (all SI, see docs/PHYSICS.md for the derivation and signs):

``quaternion`` (the default of :class:`quad_plant.simulation.Simulation`): a unit
quaternion, no singularity, so any attitude (pitch through +-90 degrees, upside down)
can be simulated. State layout:

====  ==========================================================
0-3   attitude quaternion qx, qy, qz, qw (body FLU to world ENU)
4-6   body rates p, q, r [rad/s]
7-10  propeller speeds w1..w4 [rad/s], rotor 1 front, 2 right, 3 rear, 4 left
11-13 position x, y, z in ENU [m]            (free flight only)
14-16 velocity vx, vy, vz in ENU [m/s]       (free flight only)
====  ==========================================================

``euler`` (the model of the first releases, kept for comparison): ZYX Euler angles,
singular at pitch +-90 degrees. State layout:

====  ==========================================================
0-2   roll, pitch, yaw (ZYX Euler, body FLU to world ENU) [rad]
3-5   body rates p, q, r [rad/s]
6-9   propeller speeds w1..w4 [rad/s]
10-12 position x, y, z in ENU [m]            (free flight only)
13-15 velocity vx, vy, vz in ENU [m/s]       (free flight only)
====  ==========================================================

Body rates follow I dw/dt = tau - w x (I w + h_r) with the rotor angular momentum
h_r = Jr (w1 - w2 + w3 - w4) z_b = -Jr Omega z_b; the yaw torque includes the
reaction to rotor acceleration, -Jr d/dt(w1 - w2 + w3 - w4). The quaternion obeys
dq/dt = 1/2 q (x) (0, w) (body rates); :class:`~quad_plant.simulation.Simulation`
renormalises it after every RK4 step.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Sequence

from quad_msgs_util.vehicle_parameters import VehicleParameters

ATTITUDE_MODELS = ('quaternion', 'euler')

#: f(state, voltages, b, d, disturbance_torque) -> state derivative
Derivative = Callable[[Sequence[float], Sequence[float], float, float, Sequence[float]],
                      list[float]]
#: g(p, q, r, w1..w4, voltages, b, d, disturbance) -> [dp, dq, dr, dw1..dw4]
BodyRates = Callable[..., list[float]]


@dataclass(frozen=True)
class StateLayout:
    """Where each quantity sits in the state vector of one attitude model."""

    attitude: slice
    rates: slice
    rotors: slice
    position: slice
    velocity: slice

    def size(self, free_flight: bool) -> int:
        """Length of the state vector (attitude mode: no position and velocity)."""
        return self.velocity.stop if free_flight else self.rotors.stop


LAYOUTS = {
    'euler': StateLayout(slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 16)),
    'quaternion': StateLayout(slice(0, 4), slice(4, 7), slice(7, 11), slice(11, 14),
                              slice(14, 17)),
}


def make_body_rates(vehicle: VehicleParameters) -> BodyRates:
    """Return the rotor and body-rate derivatives, the part both attitude models share."""
    ixx, iyy, izz = vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz
    arm = vehicle.arm_length
    jr = vehicle.rotor_inertia
    motor = vehicle.motor
    gear = motor.gear_ratio
    electrical_gain = motor.torque_constant / motor.resistance
    back_emf = motor.back_emf_constant * gear
    load_gain = 1.0 / (motor.gearbox_efficiency * gear)
    inverse_inertia = 1.0 / (gear * motor.reflected_inertia)
    v_min, v_max = motor.voltage_min, motor.voltage_max

    def body_rates(p: float, q: float, r: float, w1: float, w2: float, w3: float, w4: float,
                   voltages: Sequence[float], b: float, d: float,
                   disturbance: Sequence[float]) -> list[float]:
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
        return [((iyy - izz) * q * r + jr * omega_residual * q + tau_x) / ixx,
                ((izz - ixx) * p * r - jr * omega_residual * p + tau_y) / iyy,
                ((ixx - iyy) * p * q + tau_z) / izz,
                dw1, dw2, dw3, dw4]

    return body_rates


def make_derivative(vehicle: VehicleParameters, free_flight: bool,
                    attitude_model: str = 'euler') -> Derivative:
    """
    Return the state derivative for ``vehicle`` with its constants bound for speed.

    In attitude mode (the paper's test stand) translation is locked and the position
    and velocity states do not exist. ``attitude_model`` selects the layout above.
    """
    if attitude_model == 'quaternion':
        return _make_quaternion_derivative(vehicle, free_flight)
    if attitude_model != 'euler':
        raise ValueError(f'attitude_model = {attitude_model!r}: must be one of '
                         f'{", ".join(ATTITUDE_MODELS)}')
    body_rates = make_body_rates(vehicle)
    mass, gravity = vehicle.mass, vehicle.gravity
    sin, cos, tan = math.sin, math.cos, math.tan

    def derivative(x: Sequence[float], voltages: Sequence[float], b: float, d: float,
                   disturbance: Sequence[float]) -> list[float]:
        phi, theta, _psi, p, q, r, w1, w2, w3, w4 = x[:10]
        sp, cp = sin(phi), cos(phi)
        ct = cos(theta)
        lift = q * sp + r * cp
        rates = [p + lift * tan(theta), q * cp - r * sp, lift / ct]
        rates.extend(body_rates(p, q, r, w1, w2, w3, w4, voltages, b, d, disturbance))
        if not free_flight:
            return rates
        psi = x[2]
        st, cs, ss = sin(theta), cos(psi), sin(psi)
        specific_thrust = b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4) / mass
        rates.extend(x[13:16])
        rates.append((cs * st * cp + ss * sp) * specific_thrust)
        rates.append((ss * st * cp - cs * sp) * specific_thrust)
        rates.append(ct * cp * specific_thrust - gravity)
        return rates

    return derivative


def _make_quaternion_derivative(vehicle: VehicleParameters, free_flight: bool) -> Derivative:
    """State derivative of the quaternion model (layout ``LAYOUTS['quaternion']``)."""
    body_rates = make_body_rates(vehicle)
    mass, gravity = vehicle.mass, vehicle.gravity

    def derivative(x: Sequence[float], voltages: Sequence[float], b: float, d: float,
                   disturbance: Sequence[float]) -> list[float]:
        qx, qy, qz, qw, p, q, r, w1, w2, w3, w4 = x[:11]
        # dq/dt = 1/2 q (x) (0, w): body rates act on the right.
        rates = [0.5 * (qw * p + qy * r - qz * q),
                 0.5 * (qw * q + qz * p - qx * r),
                 0.5 * (qw * r + qx * q - qy * p),
                 -0.5 * (qx * p + qy * q + qz * r)]
        rates.extend(body_rates(p, q, r, w1, w2, w3, w4, voltages, b, d, disturbance))
        if not free_flight:
            return rates
        specific_thrust = b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4) / mass
        rates.extend(x[14:17])
        # Third column of R(q): the body z axis in the world frame.
        rates.append(2.0 * (qx * qz + qw * qy) * specific_thrust)
        rates.append(2.0 * (qy * qz - qw * qx) * specific_thrust)
        rates.append((1.0 - 2.0 * (qx * qx + qy * qy)) * specific_thrust - gravity)
        return rates

    return derivative


def body_torques(vehicle: VehicleParameters, rotor_speeds: Sequence[float], b: float,
                 d: float) -> tuple[float, float, float]:
    """Steady body torques (no rotor-acceleration reaction) of four rotor speeds."""
    s1, s2, s3, s4 = (w * w for w in rotor_speeds)
    arm = vehicle.arm_length
    return arm * b * (s4 - s2), arm * b * (s3 - s1), d * (s2 + s4 - s1 - s3)
