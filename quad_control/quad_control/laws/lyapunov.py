"""
Direct Lyapunov attitude law (seed Eqs. 5-6, with a corrected, consistent sign).

Lyapunov function (inertia-weighted, see docs/PHYSICS.md)::

    V = 1/2 w^T I w + 1/2 (Ixx e_phi^2 + Iyy e_theta^2 + Izz e_psi^2)

with w = (p, q, r) the body rates and e the Euler angle errors (yaw wrapped).
Along the rigid body I dw/dt = tau - w x (I w + h_r), w . (w x .) = 0, so the
gyroscopic and rotor terms drop out and, with deta/dt = W(eta) w,

    dV/dt = w^T (tau + W(eta)^T K e),  K = diag(Ixx, Iyy, Izz).

The law tau = -W(eta)^T K e - D w with D = diag(l k1, l k2, k3) gives
dV/dt = -(l k1 p^2 + l k2 q^2 + k3 r^2) <= 0, and LaSalle gives asymptotic
stability for a constant setpoint. At small angles W = 1 and the law is the
paper's U1 = -(1/b1) e_phi - k1 p, U2 = -(1/b2) e_theta - k2 q, with the yaw
law written with the sign that damps: U3 = +(1/b3) e_psi + k3 r (tau_z = -U3).
The printed U3 = (1/b3) e - k3 r would give dV/dt = +b3 k3 r^2 (erratum 2).
"""

from __future__ import annotations

import math
from typing import Sequence

from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.attitude_math import wrap_angle
from quad_msgs_util.vehicle_parameters import VehicleParameters

DEFAULT_GAINS = (0.05, 0.05, 0.5)


def check_gains(gains: Sequence[float]) -> tuple[float, float, float]:
    """Validate (k1, k2, k3): three finite positive numbers."""
    values = tuple(float(g) for g in gains)
    if len(values) != 3 or not all(math.isfinite(g) and g > 0.0 for g in values):
        raise ValueError(f'gains = {list(gains)}: must be 3 finite numbers > 0 (k1, k2, k3)')
    return values  # type: ignore[return-value]


class LyapunovLaw:
    """Body torques from the attitude error and body rates."""

    name = 'lyapunov'
    lyapunov_layout = 'per_axis'
    #: takes no body-rate setpoints (rate_setpoint): its law is built on the attitude error
    supports_body_rates = False

    def __init__(self, vehicle: VehicleParameters,
                 gains: Sequence[float] = DEFAULT_GAINS) -> None:
        self.vehicle = vehicle
        self.stiffness = (vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz)
        self.set_gains(gains)

    def reset(self) -> None:
        """Stateless: nothing to reset on a switch to this law."""

    def set_gains(self, gains: Sequence[float]) -> None:
        """Change k1, k2, k3 (validated)."""
        k1, k2, k3 = check_gains(gains)
        self.gains = (k1, k2, k3)
        arm = self.vehicle.arm_length
        self.damping = (arm * k1, arm * k2, k3)

    def errors(self, state: AttitudeState,
               reference: AttitudeReference) -> tuple[float, float, float]:
        """Return the roll, pitch and wrapped yaw attitude errors [rad]."""
        return (state.roll - reference.roll, state.pitch - reference.pitch,
                wrap_angle(state.yaw - reference.yaw))

    def restoring_torque(self, state: AttitudeState,
                         reference: AttitudeReference) -> tuple[float, float, float]:
        """W(eta)^T K e: the gradient of the potential part of V mapped to body axes."""
        ex, ey, ez = self.errors(state, reference)
        kx, ky, kz = self.stiffness
        gx, gy, gz = kx * ex, ky * ey, kz * ez
        sr, cr = math.sin(state.roll), math.cos(state.roll)
        cp, tp = math.cos(state.pitch), math.tan(state.pitch)
        # W rows are [1, sr tp, cr tp], [0, cr, -sr], [0, sr/cp, cr/cp].
        return (gx,
                sr * tp * gx + cr * gy + sr / cp * gz,
                cr * tp * gx - sr * gy + cr / cp * gz)

    def torques(self, state: AttitudeState,
                reference: AttitudeReference) -> tuple[float, float, float]:
        """Body torques tau = -W^T K e - D w [N m]."""
        wx, wy, wz = self.restoring_torque(state, reference)
        dx, dy, dz = self.damping
        return -wx - dx * state.p, -wy - dy * state.q, -wz - dz * state.r

    def lyapunov(self, state: AttitudeState,
                 reference: AttitudeReference) -> tuple[float, float, float]:
        """Per-axis terms of V [J]; their sum is V."""
        ex, ey, ez = self.errors(state, reference)
        kx, ky, kz = self.stiffness
        return (0.5 * (kx * state.p ** 2 + kx * ex * ex),
                0.5 * (ky * state.q ** 2 + ky * ey * ey),
                0.5 * (kz * state.r ** 2 + kz * ez * ez))

    def lyapunov_rate(self, state: AttitudeState, reference: AttitudeReference,
                      applied_torque: Sequence[float]) -> float:
        """dV/dt for a given applied body torque, constant reference."""
        wx, wy, wz = self.restoring_torque(state, reference)
        tx, ty, tz = applied_torque
        return state.p * (tx + wx) + state.q * (ty + wy) + state.r * (tz + wz)
