"""
Geometric attitude control on SO(3) (Lee, Leok and McClamroch, CDC 2010).

T. Lee, M. Leok, N. H. McClamroch, "Geometric tracking control of a quadrotor UAV on
SE(3)", 49th IEEE CDC, 2010, the attitude part (their Eqs. 10-11, 16 and Proposition 1).
With R the body-to-world rotation and R_d the desired one::

    Psi   = 1/2 tr(I - R_d^T R)                     attitude error function, in [0, 2]
    e_R   = 1/2 vee(R_d^T R - R^T R_d)              attitude error vector
    e_W   = W - R^T R_d W_d                         angular velocity error
    M     = J (-k_R e_R - k_W e_W) + W x J W - J (hat(W) R^T R_d W_d - R^T R_d dW_d/dt)

We write the gain matrices as k_R J and k_W J (the inertia-normalised form RotorPy's SE3
controller uses), so that the closed loop is J-independent: de_W/dt = -k_R e_R - k_W e_W
exactly on the rigid body. Lee's Proposition 1 then gives exponential stability for
Psi(0) < 2, and along the closed loop dPsi/dt = e_R . e_W (constant R_d).

Like every continuous feedback on SO(3), Lee's law has a second equilibrium at a
180 degree error (e_R = 0 there, Psi = 2) from which it never leaves: upside down with
a level setpoint, the law commands nothing. We add one documented extension: in the
cap Psi > 1 (error > 90 degrees) the error vector keeps at least the magnitude
``antipodal_floor`` along the error axis (at exactly 180 degrees, where the axis has no
sign, the one whose largest component is positive), so the law leaves the antipodal
equilibrium along the shortest rotation. Outside that cap, and whenever |e_R| >= the
floor, the law is Lee's verbatim.

R comes from the IMU quaternion (``AttitudeState.orientation``; from the Euler angles
when a state has none), R_d and W_d from the reference's ZYX angles and angle rates;
the reference carries no accelerations, so dW_d/dt = 0 (the feed-forward term is then
exact for setpoints and piecewise-constant rates only). A body-rate reference
(``AttitudeReference.body_rates``, from ``rate_setpoint``) sets R_d = R and W_d = those rates:
e_R = 0, e_W = W - W_d, so M = J (-k_Omega e_W - W x W_d) + W x J W, Lee's angular velocity
loop alone (Psi stays 0).

V: Psi, a single number (not a sum over axes), reported in x of ``lyapunov`` (y, z = 0).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Optional

from quad_control.laws.parameters import defaults, gain, validated
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.attitude_math import (quaternion_from_euler, rotation_matrix,
                                          rotation_matrix_from_quaternion)
from quad_msgs_util.vehicle_parameters import VehicleParameters

Matrix = tuple[tuple[float, float, float], tuple[float, float, float],
               tuple[float, float, float]]
Vector = tuple[float, float, float]

PARAMETERS = (
    gain('geometric.k_r', 20.0, 0.01, 1000.0, '1/s^2',
         'attitude gain k_R: angular acceleration per unit of e_R (the matrix '
         'gain is k_R J)'),
    gain('geometric.k_omega', 10.0, 0.01, 200.0, '1/s',
         'angular velocity gain k_Omega (the matrix gain is k_Omega J)'),
    gain('geometric.antipodal_floor', 0.5, 0.0, 1.0, '',
         'least norm of e_R used beyond 90 degrees of error, so that a 180 degree error '
         '(upside down) is left; 0 = Lee verbatim'),
)


def transpose(a: Matrix) -> Matrix:
    """Matrix transpose."""
    return tuple(zip(*a))  # type: ignore[return-value]


def apply(a: Matrix, v: Vector) -> Vector:
    """Matrix-vector product a v."""
    return tuple(row[0] * v[0] + row[1] * v[1] + row[2] * v[2] for row in a)  # type: ignore


def cross(a: Vector, b: Vector) -> Vector:
    """Vector cross product a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def body_rates_of_euler_rates(roll: float, pitch: float, roll_rate: float,
                              pitch_rate: float, yaw_rate: float) -> Vector:
    """Body rates (p, q, r) of ZYX Euler angle rates: the inverse of the kinematics."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    return (roll_rate - yaw_rate * sp,
            pitch_rate * cr + yaw_rate * sr * cp,
            -pitch_rate * sr + yaw_rate * cr * cp)


def attitude_errors(rotation: Matrix, desired: Matrix) -> tuple[float, Vector, Matrix]:
    """Return Psi, e_R and E = R_d^T R (written out: this runs at every control update)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = desired
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation
    e00 = a00 * r00 + a10 * r10 + a20 * r20
    e01 = a00 * r01 + a10 * r11 + a20 * r21
    e02 = a00 * r02 + a10 * r12 + a20 * r22
    e10 = a01 * r00 + a11 * r10 + a21 * r20
    e11 = a01 * r01 + a11 * r11 + a21 * r21
    e12 = a01 * r02 + a11 * r12 + a21 * r22
    e20 = a02 * r00 + a12 * r10 + a22 * r20
    e21 = a02 * r01 + a12 * r11 + a22 * r21
    e22 = a02 * r02 + a12 * r12 + a22 * r22
    psi = 0.5 * (3.0 - e00 - e11 - e22)
    e_r = (0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01))
    return psi, e_r, ((e00, e01, e02), (e10, e11, e12), (e20, e21, e22))


def antipodal_axis(error: Matrix, psi: float, e_r: Vector) -> Vector:
    """
    Return the unit rotation axis of R_d^T R for an error beyond 90 degrees.

    From the symmetric part, (E + E^T)/2 - cos(theta) I = (1 - cos(theta)) a a^T; the sign
    follows e_R where e_R has one, else the largest component is taken positive.
    """
    cosine = 1.0 - psi
    outer = [[0.5 * (error[i][j] + error[j][i]) - (cosine if i == j else 0.0)
              for j in range(3)] for i in range(3)]
    column = max(range(3), key=lambda i: outer[i][i])
    axis = [outer[i][column] for i in range(3)]
    norm = math.sqrt(sum(a * a for a in axis))
    axis = [a / norm for a in axis]
    dot = sum(a * e for a, e in zip(axis, e_r))
    if dot < 0.0 or (dot == 0.0 and axis[max(range(3), key=lambda i: abs(axis[i]))] < 0.0):
        axis = [-a for a in axis]
    return tuple(axis)  # type: ignore[return-value]


class GeometricLaw:
    """Lee-Leok-McClamroch attitude controller; V = Psi (total, in x)."""

    name = 'geometric'
    lyapunov_layout = 'total'
    #: body-rate setpoints (rate_setpoint): R_d = R, W_d = the rates (Lee's e_W loop alone)
    supports_body_rates = True
    PARAMETERS = PARAMETERS

    def __init__(self, vehicle: VehicleParameters,
                 parameters: Optional[Mapping[str, Any]] = None) -> None:
        self.vehicle = vehicle
        self.inertia = (vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz)
        self.parameters = validated(PARAMETERS, defaults(PARAMETERS), parameters or {})
        self._apply()

    def set_parameters(self, updates: Mapping[str, Any]) -> None:
        """Change gains (all validated first; nothing changes on error)."""
        self.parameters = validated(PARAMETERS, self.parameters, updates)
        self._apply()

    def _apply(self) -> None:
        self.k_r = self.parameters['geometric.k_r']
        self.k_omega = self.parameters['geometric.k_omega']
        self.floor = self.parameters['geometric.antipodal_floor']

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    @staticmethod
    def rotation(state: AttitudeState) -> Matrix:
        """Body-to-world rotation of the state (from its quaternion when it has one)."""
        if state.orientation is not None:
            return rotation_matrix_from_quaternion(*state.orientation)  # type: ignore
        return rotation_matrix(state.roll, state.pitch, state.yaw)  # type: ignore

    def errors(self, state: AttitudeState, reference: AttitudeReference
               ) -> tuple[float, Vector, Vector, Vector, Matrix]:
        """Return Psi, e_R as used (with the antipodal extension), e_W, W_d, R^T R_d."""
        rotation = self.rotation(state)
        if reference.body_rates is not None:
            identity = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
            carried = reference.body_rates
            e_w = (state.p - carried[0], state.q - carried[1], state.r - carried[2])
            return 0.0, (0.0, 0.0, 0.0), e_w, carried, identity  # type: ignore[return-value]
        desired = rotation_matrix(reference.roll, reference.pitch, reference.yaw)
        psi, e_r, error = attitude_errors(rotation, desired)  # type: ignore[arg-type]
        if psi > 1.0 and self.floor > 0.0:
            size = math.sqrt(sum(e * e for e in e_r))
            if size < self.floor:
                axis = antipodal_axis(error, psi, e_r)
                e_r = (axis[0] * self.floor, axis[1] * self.floor, axis[2] * self.floor)
        relative = transpose(error)  # R^T R_d
        if reference.roll_rate or reference.pitch_rate or reference.yaw_rate:
            desired_rates = body_rates_of_euler_rates(
                reference.roll, reference.pitch, reference.roll_rate, reference.pitch_rate,
                reference.yaw_rate)
            carried = apply(relative, desired_rates)
        else:
            carried = (0.0, 0.0, 0.0)
        e_w = (state.p - carried[0], state.q - carried[1], state.r - carried[2])
        return psi, e_r, e_w, carried, relative

    def torques(self, state: AttitudeState,
                reference: AttitudeReference) -> tuple[float, float, float]:
        """Body torques M [N m] of Lee's law (inertia-normalised gains)."""
        _, e_r, e_w, carried, _ = self.errors(state, reference)
        w = (state.p, state.q, state.r)
        jx, jy, jz = self.inertia
        momentum = (jx * w[0], jy * w[1], jz * w[2])
        gyro = cross(w, momentum)
        # -J (hat(W) R^T R_d W_d - R^T R_d dW_d/dt) with dW_d/dt = 0.
        transport = cross(w, carried)
        k_r, k_w = self.k_r, self.k_omega
        return tuple(j * (-k_r * er - k_w * ew - t) + g  # type: ignore[return-value]
                     for j, er, ew, t, g in zip(self.inertia, e_r, e_w, transport, gyro))

    def lyapunov(self, state: AttitudeState,
                 reference: AttitudeReference) -> tuple[float, float, float]:
        """
        (Psi, 0, 0): Lee's attitude error function, not split by axis.

        Computed as 2 |vec(q_d^* q)|^2 (= 1 - cos(error angle), the same Psi as the trace
        form) so that it keeps full relative precision near zero error. 0 under a body-rate
        reference (R_d = R).
        """
        if reference.body_rates is not None:
            return 0.0, 0.0, 0.0
        x, y, z, w = (state.orientation if state.orientation is not None
                      else quaternion_from_euler(state.roll, state.pitch, state.yaw))
        dx, dy, dz, dw = quaternion_from_euler(reference.roll, reference.pitch, reference.yaw)
        # Vector part of conj(q_d) (x) q.
        ex = dw * x - dx * w - dy * z + dz * y
        ey = dw * y - dy * w - dz * x + dx * z
        ez = dw * z - dz * w - dx * y + dy * x
        return 2.0 * (ex * ex + ey * ey + ez * ez), 0.0, 0.0
