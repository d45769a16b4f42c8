"""
LQR on the attitude dynamics linearised at hover.

Linearised at hover (zero attitude error, zero body rates, equal rotor speeds so that
the residual rotor momentum vanishes), the rigid body I dw/dt = tau - w x (I w + h_r) and
the kinematics deta/dt = W(eta) w become three decoupled double integrators::

    d/dt [e_i, w_i] = [[0, 1], [0, 0]] [e_i, w_i] + [0, 1/J_i] tau_i,   i = roll, pitch, yaw

with x = (e_roll, e_pitch, e_yaw, p - p_ref, q - q_ref, r - r_ref), e the Euler-angle
errors (yaw wrapped) and the reference rates taken as body rates (small angles). J_i are
the vehicle file's principal inertias. The motors (a 67 ms lag on the OS4) are not in
the model: keep the closed-loop bandwidth well below 1 / motor time constant.

The law minimises the integral of x' Q x + tau' R tau with Q = diag(q_angle, q_rate)
per axis and R = diag(r_torque): tau = -K x, K = R^-1 B' P, P from scipy's
``solve_continuous_are`` on the full 6-state model. With diagonal weights P is block
diagonal (one 2 x 2 block per axis; the coupling blocks come out as zero), so
V = x' P x splits exactly into per-axis terms, reported on ``lyapunov`` (x roll, y pitch,
z yaw). Gains are recomputed whenever a weight changes.

Closed form per axis (quad_control/test/test_control_laws.py checks it): k_angle = sqrt(q_angle /
r),
k_rate = sqrt((q_rate + 2 J sqrt(q_angle r)) / r), closed-loop poles the roots of
s^2 + (k_rate / J) s + k_angle / J.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np
from quad_control.attitude_errors import angle_and_rate_errors
from quad_control.laws.parameters import AXES, defaults, gain, per_axis, validated
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import VehicleParameters

_DEFAULTS = {  # (q_angle [1/rad^2], q_rate [1/(rad/s)^2], r_torque [1/(N m)^2])
    'roll': (1.0, 0.15, 200.0), 'pitch': (1.0, 0.15, 200.0), 'yaw': (1.0, 0.4, 400.0)}

PARAMETERS = tuple(
    spec for axis in AXES for spec in (
        gain(f'lqr.{axis}_q_angle', _DEFAULTS[axis][0], 1e-9, 1e9, '1/rad^2',
             f'state weight on the {axis} angle error'),
        gain(f'lqr.{axis}_q_rate', _DEFAULTS[axis][1], 0.0, 1e9,
             '1/(rad/s)^2', f'state weight on the {axis} rate error'),
        gain(f'lqr.{axis}_r_torque', _DEFAULTS[axis][2], 1e-9, 1e12,
             '1/(N m)^2', f'input weight on the {axis} torque'),
    ))


def linearised_model(inertia: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Return A (6 x 6) and B (6 x 3) of x = (e_roll, e_pitch, e_yaw, p, q, r), u = torque."""
    a = np.zeros((6, 6))
    a[0:3, 3:6] = np.eye(3)
    b = np.zeros((6, 3))
    b[3:6, 0:3] = np.diag([1.0 / j for j in inertia])
    return a, b


class LqrLaw:
    """tau = -K x with K from the continuous algebraic Riccati equation; V = x' P x."""

    name = 'lqr'
    lyapunov_layout = 'per_axis'
    #: takes no body-rate setpoints (rate_setpoint): its law is built on the attitude error
    supports_body_rates = False
    PARAMETERS = PARAMETERS

    def __init__(self, vehicle: VehicleParameters,
                 parameters: Optional[Mapping[str, Any]] = None) -> None:
        self.vehicle = vehicle
        self.inertia = (vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz)
        self.a, self.b = linearised_model(self.inertia)
        self.parameters = validated(PARAMETERS, defaults(PARAMETERS), parameters or {})
        self._solve()

    def set_parameters(self, updates: Mapping[str, Any]) -> None:
        """Change weights and recompute K and P (nothing changes on a bad value)."""
        self.parameters = validated(PARAMETERS, self.parameters, updates)
        self._solve()

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def _solve(self) -> None:
        from scipy.linalg import solve_continuous_are
        values = self.parameters
        q = np.diag(per_axis(values, 'lqr', 'q_angle') + per_axis(values, 'lqr', 'q_rate'))
        r = np.diag(per_axis(values, 'lqr', 'r_torque'))
        p = solve_continuous_are(self.a, self.b, q, r)
        p = 0.5 * (p + p.T)
        self.p = p
        self.k = np.linalg.solve(r, self.b.T @ p)
        # Per-axis gains (angle, rate) and 2 x 2 blocks of P: the model decouples by axis.
        self.gains = tuple((float(self.k[i, i]), float(self.k[i, i + 3])) for i in range(3))
        self.blocks = tuple((float(p[i, i]), float(p[i, i + 3]), float(p[i + 3, i + 3]))
                            for i in range(3))
        self.closed_loop_poles = np.linalg.eigvals(self.a - self.b @ self.k)

    #: Return the angle errors (yaw wrapped) and rate errors of x.
    state_vector = staticmethod(angle_and_rate_errors)

    def torques(self, state: AttitudeState,
                reference: AttitudeReference) -> tuple[float, float, float]:
        """Body torques tau = -K x [N m]."""
        e, e_dot = self.state_vector(state, reference)
        return tuple(-ka * ea - kr * er  # type: ignore[return-value]
                     for (ka, kr), ea, er in zip(self.gains, e, e_dot))

    def lyapunov(self, state: AttitudeState,
                 reference: AttitudeReference) -> tuple[float, float, float]:
        """Per-axis terms x_i' P_i x_i of V = x' P x."""
        e, e_dot = self.state_vector(state, reference)
        return tuple(p11 * ea * ea + 2.0 * p12 * ea * er + p22 * er * er  # type: ignore
                     for (p11, p12, p22), ea, er in zip(self.blocks, e, e_dot))
