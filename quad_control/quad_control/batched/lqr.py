"""
The LQR law (:mod:`quad_control.laws.lqr`) for N vehicles, own weights and inertia each.

The gains come from the scalar law itself (one ``LqrLaw`` per distinct inertia and weights,
so scipy's Riccati solution is the scalar one); the run-time law tau = -K x is applied with
its operations in its order: per axis ``-k_angle * e - k_rate * e_dot``.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from quad_control.batched.lyapunov import wrap_angles
from quad_control.batched.scalar_laws import parameters_key, per_vehicle_laws
from quad_control.laws.lqr import LqrLaw
from quad_msgs_util.vehicle_parameters import VehicleParameters


def _inertia_and_parameters(vehicle: VehicleParameters, values: Any) -> tuple:
    """Key of an LqrLaw: its gains depend on the inertia as well as on the weights."""
    return ((vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz),
            parameters_key(vehicle, values))


class BatchedLqrLaw:
    """Body torques (3, N) from the LQR gains of each vehicle."""

    name = 'lqr'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 parameters: Optional[Sequence[Optional[Mapping[str, Any]]]] = None) -> None:
        laws = per_vehicle_laws(vehicles, parameters, LqrLaw, _inertia_and_parameters)
        self.count = len(vehicles)
        array = np.array([law.gains for law in laws], dtype=np.float64)  # (N, axis, (angle, rate))
        self.angle_gains = array[:, :, 0].T.copy()
        self.rate_gains = array[:, :, 1].T.copy()

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray, cosines: Optional[tuple] = None) -> np.ndarray:
        """Return tau = -K x [N m], shape (3, N) (LqrLaw.torques)."""
        e = np.stack([angles[0] - reference[0], angles[1] - reference[1],
                      wrap_angles(angles[2] - reference[2])])
        e_dot = rates - reference_rates
        return -self.angle_gains * e - self.rate_gains * e_dot
