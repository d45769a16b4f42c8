"""
The geometric SO(3) law (:mod:`quad_control.laws.geometric`) for N vehicles, own gains each.

Lee-Leok-McClamroch with the inertia-normalised gains k_R J, k_Omega J and the antipodal
extension, per vehicle with its own inertia, k_R, k_Omega and floor (the ``geometric.*``
parameter table, validated by the scalar law itself). R comes from each vehicle's IMU
quaternion, normalised as ``state_from_imu`` does (the scalar law's ``state.orientation``),
R_d and W_d from the reference's angles and angle rates. Every expression is the scalar
law's, with its operations in its order, element-wise (no matmul): the only transcendental
functions are sin and cos, so the torques are bit-identical to the scalar law's where numpy's
sin and cos round as libm's (docs/BATCHED.md). The antipodal axis (errors beyond 90 degrees
with |e_R| below the floor) is computed for those vehicles only, gathered by index.
Body-rate references (rate_setpoint) are not batched (BatchedReference has none).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from quad_control.batched.scalar_laws import per_vehicle_laws
from quad_control.laws.geometric import GeometricLaw
from quad_msgs_util.vehicle_parameters import VehicleParameters

Rows = tuple[np.ndarray, ...]


def rotation_matrices(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> Rows:
    """attitude_math.rotation_matrix element-wise: nine (N,) entries, row-major."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr)


def rotation_matrices_from_quaternions(quaternions: np.ndarray) -> Rows:
    """attitude_math.rotation_matrix_from_quaternion of the normalised quaternions (4, N)."""
    x, y, z, w = quaternions
    # normalized_quaternion (state_from_imu's orientation)
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


def attitude_errors(rotation: Rows, desired: Rows) -> tuple[np.ndarray, Rows, Rows]:
    """geometric.attitude_errors element-wise: Psi, e_R (3 rows), E = R_d^T R (9 rows)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = desired
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation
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
    return psi, e_r, (e00, e01, e02, e10, e11, e12, e20, e21, e22)


def antipodal_axes(error: np.ndarray, psi: np.ndarray, e_r: np.ndarray) -> np.ndarray:
    """
    geometric.antipodal_axis for M vehicles: error (3, 3, M), psi (M,), e_r (3, M) -> (3, M).

    Python's ``max`` over indices keeps the first of equal keys, as ``argmax`` does; the
    sums are Python's ``sum`` (0 + a + b + c: the same value as a + b + c for these terms).
    """
    m = psi.shape[0]
    cosine = 1.0 - psi
    outer = 0.5 * (error + error.transpose(1, 0, 2))
    for i in range(3):
        outer[i, i] = outer[i, i] - cosine
    columns = np.argmax(np.stack([outer[0, 0], outer[1, 1], outer[2, 2]]), axis=0)
    picked = np.arange(m)
    axis = outer[:, columns, picked]  # (3, M): row i of the chosen column
    norm = np.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    axis = axis / norm
    dot = axis[0] * e_r[0] + axis[1] * e_r[1] + axis[2] * e_r[2]
    largest = axis[np.argmax(np.abs(axis), axis=0), picked]
    flip = (dot < 0.0) | ((dot == 0.0) & (largest < 0.0))
    return np.where(flip, -axis, axis)


def cross(a: Rows, b: Rows) -> Rows:
    """geometric.cross element-wise."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class BatchedGeometricLaw:
    """Body torques (3, N) of Lee's law per vehicle; V = Psi (in x, as GeometricLaw)."""

    name = 'geometric'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 parameters: Optional[Sequence[Optional[Mapping[str, Any]]]] = None) -> None:
        laws = per_vehicle_laws(vehicles, parameters, GeometricLaw)
        self.count = len(vehicles)
        self.k_r = np.array([law.k_r for law in laws], dtype=np.float64)
        self.k_omega = np.array([law.k_omega for law in laws], dtype=np.float64)
        self.floor = np.array([law.floor for law in laws], dtype=np.float64)
        self.inertia = np.array([(v.inertia_xx, v.inertia_yy, v.inertia_zz)
                                 for v in vehicles], dtype=np.float64).T.copy()

    @staticmethod
    def rotation(angles: Sequence[np.ndarray], quaternions: Optional[np.ndarray]) -> Rows:
        """R of each vehicle: from its quaternion when given (GeometricLaw.rotation)."""
        if quaternions is not None:
            return rotation_matrices_from_quaternions(np.asarray(quaternions))
        return rotation_matrices(angles[0], angles[1], angles[2])

    def errors(self, angles: Sequence[np.ndarray], reference: np.ndarray,
               reference_rates: np.ndarray, quaternions: Optional[np.ndarray] = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return Psi (N,), e_R as used (3, N) and R^T R_d W_d (3, N) (GeometricLaw.errors)."""
        rotation = self.rotation(angles, quaternions)
        desired = rotation_matrices(reference[0], reference[1], reference[2])
        psi, e_r_rows, error = attitude_errors(rotation, desired)
        e_r = np.stack(e_r_rows)
        floor = self.floor
        candidates = np.flatnonzero((psi > 1.0) & (floor > 0.0))
        if candidates.size:
            e = e_r[:, candidates]
            size = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            chosen = candidates[size < floor[candidates]]
            if chosen.size:
                matrix = np.stack(error).reshape(3, 3, -1)[:, :, chosen]
                axis = antipodal_axes(matrix, psi[chosen], e_r[:, chosen])
                e_r[:, chosen] = axis * floor[chosen]
        # R^T R_d = transpose(E): row i of it is column i of E
        e00, e01, e02, e10, e11, e12, e20, e21, e22 = error
        roll_rate, pitch_rate, yaw_rate = (reference_rates[0], reference_rates[1],
                                           reference_rates[2])
        moving = (roll_rate != 0.0) | (pitch_rate != 0.0) | (yaw_rate != 0.0)
        if moving.any():
            # body_rates_of_euler_rates, then apply(relative, desired_rates)
            sr, cr = np.sin(reference[0]), np.cos(reference[0])
            sp, cp = np.sin(reference[1]), np.cos(reference[1])
            d0 = roll_rate - yaw_rate * sp
            d1 = pitch_rate * cr + yaw_rate * sr * cp
            d2 = -pitch_rate * sr + yaw_rate * cr * cp
            carried = np.stack([e00 * d0 + e10 * d1 + e20 * d2,
                                e01 * d0 + e11 * d1 + e21 * d2,
                                e02 * d0 + e12 * d1 + e22 * d2])
            carried = np.where(moving, carried, 0.0)
        else:
            carried = np.zeros((3, self.count))
        return psi, e_r, carried

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray, cosines: Optional[tuple] = None,
                quaternions: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Return M [N m], shape (3, N), as GeometricLaw.torques.

        ``quaternions`` (4, N), (x, y, z, w): the IMU orientation the angles came from (the
        closed loop passes it; without it R is built from the angles, as the scalar law does
        for a state without ``orientation``). ``cosines`` is unused (the loop's signature).
        """
        _, e_r, carried = self.errors(angles, reference, reference_rates, quaternions)
        w = (rates[0], rates[1], rates[2])
        e_w = (w[0] - carried[0], w[1] - carried[1], w[2] - carried[2])
        jx, jy, jz = self.inertia
        momentum = (jx * w[0], jy * w[1], jz * w[2])
        gyro = cross(w, momentum)
        transport = cross(w, (carried[0], carried[1], carried[2]))
        k_r, k_w = self.k_r, self.k_omega
        return np.stack([j * (-k_r * er - k_w * ew - t) + g
                         for j, er, ew, t, g in zip(self.inertia, e_r, e_w, transport, gyro)])

    def lyapunov(self, angles: Sequence[np.ndarray], rates: np.ndarray,
                 reference: np.ndarray, reference_rates: np.ndarray,
                 quaternions: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Return (Psi, 0, 0) per vehicle, (3, N) (GeometricLaw.lyapunov: 2 |vec(q_d^* q)|^2).

        ``quaternions`` as in :meth:`torques` (without them, those of the angles).
        """
        if quaternions is not None:
            x, y, z, w = np.asarray(quaternions)
            norm = np.sqrt(x * x + y * y + z * z + w * w)
            x, y, z, w = x / norm, y / norm, z / norm, w / norm
        else:
            x, y, z, w = quaternions_from_euler(angles[0], angles[1], angles[2])
        dx, dy, dz, dw = quaternions_from_euler(reference[0], reference[1], reference[2])
        ex = dw * x - dx * w - dy * z + dz * y
        ey = dw * y - dy * w - dz * x + dx * z
        ez = dw * z - dz * w - dx * y + dy * x
        psi = 2.0 * (ex * ex + ey * ey + ez * ez)
        zero = np.zeros_like(psi)
        return np.stack([psi, zero, zero])


def quaternions_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> Rows:
    """attitude_math.quaternion_from_euler element-wise: (x, y, z, w), (N,) each."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)
