"""
The direct Lyapunov law (:mod:`quad_control.laws.lyapunov`) for N vehicles, own gains each.

tau = -W(eta)^T K e - D w with K = diag(Ixx, Iyy, Izz) and D = diag(l k1, l k2, k3), written
with the scalar law's operations in its order. The only transcendental functions are sin, cos
and tan (numpy's vs libm's: see docs/BATCHED.md for when they round alike).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from quad_control.laws.lyapunov import check_gains
from quad_msgs_util.vehicle_parameters import VehicleParameters

TWO_PI = 2.0 * math.pi


def wrap_angles(angle: np.ndarray) -> np.ndarray:
    """attitude.wrap_angle element-wise: numpy's float % has Python's semantics."""
    return (angle + math.pi) % TWO_PI - math.pi


class BatchedLyapunovLaw:
    """Body torques (3, N) from Euler angles, body rates and references, per vehicle."""

    name = 'lyapunov'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 gains: Sequence[Sequence[float]]) -> None:
        if len(gains) != len(vehicles):
            raise ValueError(f'gains: {len(gains)} triples for {len(vehicles)} vehicles: '
                             'must be one (k1, k2, k3) per vehicle')
        checked = [check_gains(g) for g in gains]
        self.count = len(vehicles)
        self.gains = np.array(checked, dtype=np.float64).T
        self.kx = np.array([v.inertia_xx for v in vehicles], dtype=np.float64)
        self.ky = np.array([v.inertia_yy for v in vehicles], dtype=np.float64)
        self.kz = np.array([v.inertia_zz for v in vehicles], dtype=np.float64)
        self.dx = np.array([v.arm_length * g[0] for v, g in zip(vehicles, checked)])
        self.dy = np.array([v.arm_length * g[1] for v, g in zip(vehicles, checked)])
        self.dz = np.array([g[2] for g in checked], dtype=np.float64)

    def errors(self, angles: Sequence[np.ndarray], reference: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the roll, pitch and wrapped yaw errors, (N,) each."""
        roll, pitch, yaw = angles
        return roll - reference[0], pitch - reference[1], wrap_angles(yaw - reference[2])

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray,
                cosines: Optional[tuple[np.ndarray, np.ndarray]] = None) -> np.ndarray:
        """
        Return tau [N m], shape (3, N), as LyapunovLaw does; reference rates unused.

        ``cosines``: cos(roll), cos(pitch) when the caller has them (the thrust needs them too).
        """
        ex, ey, ez = self.errors(angles, reference)
        gx, gy, gz = self.kx * ex, self.ky * ey, self.kz * ez
        roll, pitch = angles[0], angles[1]
        cr, cp = cosines if cosines is not None else (np.cos(roll), np.cos(pitch))
        sr, tp = np.sin(roll), np.tan(pitch)
        wy = sr * tp * gx + cr * gy + sr / cp * gz
        wz = cr * tp * gx - sr * gy + cr / cp * gz
        p, q, r = rates[0], rates[1], rates[2]
        return np.stack([-gx - self.dx * p, -wy - self.dy * q, -wz - self.dz * r])

    def lyapunov(self, angles: Sequence[np.ndarray], rates: np.ndarray,
                 reference: np.ndarray, reference_rates: np.ndarray) -> np.ndarray:
        """Return the per-axis terms of V (3, N) [J] (LyapunovLaw.lyapunov)."""
        ex, ey, ez = self.errors(angles, reference)
        p, q, r = rates[0], rates[1], rates[2]
        kx, ky, kz = self.kx, self.ky, self.kz
        return np.stack([0.5 * (kx * p ** 2 + kx * ex * ex),
                         0.5 * (ky * q ** 2 + ky * ey * ey),
                         0.5 * (kz * r ** 2 + kz * ez * ez)])
