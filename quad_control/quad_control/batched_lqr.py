"""
The LQR law (:mod:`quad_control.laws.lqr`) for N vehicles, own weights and inertia each.

The gains come from the scalar law itself (one ``LqrLaw`` per distinct inertia and weights,
so scipy's Riccati solution is the scalar one); the run-time law tau = -K x is applied with
its operations in its order: per axis ``-k_angle * e - k_rate * e_dot``.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from quad_control.batched_lyapunov import wrap_angles
from quad_control.laws.lqr import LqrLaw
from quad_plant.vehicle import VehicleParameters


class BatchedLqrLaw:
    """Body torques (3, N) from the LQR gains of each vehicle."""

    name = 'lqr'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 parameters: Optional[Sequence[Optional[Mapping[str, Any]]]] = None) -> None:
        n = len(vehicles)
        if parameters is not None and len(parameters) != n:
            raise ValueError(f'parameters: {len(parameters)} for {n} vehicles: must be one '
                             '(or None) per vehicle')
        laws: dict[tuple, LqrLaw] = {}
        gains = []
        for vehicle, values in zip(vehicles, parameters or [None] * n):
            key = ((vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz),
                   tuple(sorted((values or {}).items())))
            if key not in laws:
                laws[key] = LqrLaw(vehicle, values)
            gains.append(laws[key].gains)
        self.count = n
        array = np.array(gains, dtype=np.float64)  # (N, axis, (angle, rate))
        self.angle_gains = array[:, :, 0].T.copy()
        self.rate_gains = array[:, :, 1].T.copy()

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray, cosines: Optional[tuple] = None) -> np.ndarray:
        """Return tau = -K x [N m], shape (3, N) (LqrLaw.torques)."""
        e = np.stack([angles[0] - reference[0], angles[1] - reference[1],
                      wrap_angles(angles[2] - reference[2])])
        e_dot = rates - reference_rates
        return -self.angle_gains * e - self.rate_gains * e_dot
