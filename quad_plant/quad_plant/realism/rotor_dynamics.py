"""
The plant's state derivative with per-rotor factors and a body force (faults, wind drag).

:func:`quad_plant.dynamics.make_derivative` takes one thrust coefficient ``b`` and one drag
coefficient ``d`` for all four rotors and no force but thrust: what a healthy vehicle in still
air needs, and what the plant uses whenever realism is off (so the paper's numbers never
change). With a fault (quad_plant.realism.faults) or wind drag in free flight
(quad_plant.realism.wind) the simulation uses this derivative instead, for the quaternion
attitude model only. It is the same seed Eq. (1)-(2) with, for rotor i,

    dw_i/dt = (s_i k_t/R (u_i - k_w r w_i) - d_i w_i^2 / (eta r)) / (r J)    torque scale s_i
    T_i = b_i w_i^2,   Q_i = d_i w_i^2,   b_i = b t_i,   d_i = d q_i         thrust/drag scales

and, in free flight, a body-frame force ``F`` (drag) added to the thrust before it is turned
into the world frame. With every factor one and no force it equals the healthy derivative
(quad_plant/test/test_realism_plant.py checks it to rounding).
"""

from __future__ import annotations

from typing import Callable, Sequence

from quad_msgs_util.vehicle_parameters import VehicleParameters

#: f(state, voltages, b, d, disturbance, torque_scale, thrust_scale, drag_scale, body_force)
RealisticDerivative = Callable[..., list[float]]


def make_realistic_derivative(vehicle: VehicleParameters,
                              free_flight: bool) -> RealisticDerivative:
    """Return the quaternion-model derivative with per-rotor factors and a body force."""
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
    mass, gravity = vehicle.mass, vehicle.gravity

    def derivative(x: Sequence[float], voltages: Sequence[float], b: float, d: float,
                   disturbance: Sequence[float], torque_scale: Sequence[float],
                   thrust_scale: Sequence[float], drag_scale: Sequence[float],
                   body_force: Sequence[float]) -> list[float]:
        qx, qy, qz, qw, p, q, r = x[:7]
        speeds = x[7:11]
        rates = [0.5 * (qw * p + qy * r - qz * q),
                 0.5 * (qw * q + qz * p - qx * r),
                 0.5 * (qw * r + qx * q - qy * p),
                 -0.5 * (qx * p + qy * q + qz * r)]
        dw, thrust, torque = [], [], []
        for i in range(4):
            u = voltages[i]
            u = v_min if u < v_min else v_max if u > v_max else u
            w = speeds[i]
            square = w * w
            d_i = d * drag_scale[i]
            dw.append((torque_scale[i] * electrical_gain * (u - back_emf * w)
                       - d_i * load_gain * square) * inverse_inertia)
            thrust.append(b * thrust_scale[i] * square)
            torque.append(d_i * square)
        w1, w2, w3, w4 = speeds
        omega_residual = w2 + w4 - w1 - w3
        tau_x = arm * (thrust[3] - thrust[1]) + disturbance[0]
        tau_y = arm * (thrust[2] - thrust[0]) + disturbance[1]
        tau_z = (torque[1] + torque[3] - torque[0] - torque[2]
                 - jr * (dw[0] - dw[1] + dw[2] - dw[3]) + disturbance[2])
        rates += [((iyy - izz) * q * r + jr * omega_residual * q + tau_x) / ixx,
                  ((izz - ixx) * p * r - jr * omega_residual * p + tau_y) / iyy,
                  ((ixx - iyy) * p * q + tau_z) / izz]
        rates += dw
        if not free_flight:
            return rates
        fx, fy = body_force[0] / mass, body_force[1] / mass
        fz = (thrust[0] + thrust[1] + thrust[2] + thrust[3] + body_force[2]) / mass
        rates.extend(x[14:17])
        # R(q) (fx, fy, fz): body force and thrust in the world frame.
        rates.append((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
                     + 2.0 * (qx * qz + qw * qy) * fz)
        rates.append(2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
                     + 2.0 * (qy * qz - qw * qx) * fz)
        rates.append(2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
                     + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz - gravity)
        return rates

    return derivative
