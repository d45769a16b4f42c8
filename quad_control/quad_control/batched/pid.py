"""
The cascaded PID law (:mod:`quad_control.laws.pid`) for N vehicles, own gains each.

Angle P loop -> rate PID per axis, derivative on the measured rate through a first-order
low-pass, integrator clamped and frozen in the direction the mixer cut that axis on the
previous update (``observe_saturation``, fed by the closed loop from the batched mixer's
``axis_saturation``). The clock is common to the batch, so the time step, the "first update
or gap" rule and the repeated-stamp rule are decided once, as the scalar law decides them;
the per-vehicle arithmetic has the scalar law's operations in its order.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from quad_control.batched.lyapunov import wrap_angles
from quad_control.batched.scalar_laws import per_vehicle_laws
from quad_control.laws.pid import MAX_STEP, PidLaw
from quad_msgs_util.vehicle_parameters import VehicleParameters


class BatchedPidLaw:
    """Body torques (3, N) from N cascaded PIDs; stateful (integrators, filter, last sample)."""

    name = 'pid'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 parameters: Optional[Sequence[Optional[Mapping[str, Any]]]] = None) -> None:
        chosen = per_vehicle_laws(vehicles, parameters, PidLaw)
        self.count = len(vehicles)

        def rows(name: str) -> np.ndarray:
            return np.array([getattr(law, name) for law in chosen], dtype=np.float64).T.copy()

        self.angle_p = rows('angle_p')
        self.rate_p = rows('rate_p')
        self.rate_i = rows('rate_i')
        self.rate_d = rows('rate_d')
        self.max_rate = rows('max_rate')
        self.integrator_limit = rows('integrator_limit')
        self.torque_limit = rows('torque_limit')
        self.filter_time_constant = np.array([law.filter_time_constant for law in chosen])
        self.reset()

    def reset(self) -> None:
        """Forget integrators, derivative filters and the last sample (PidLaw.reset)."""
        n = self.count
        self.integrators = np.zeros((3, n))
        self.derivatives = np.zeros((3, n))
        self.saturation = np.zeros((3, n), dtype=np.int8)
        self._last_time: Optional[float] = None
        self._last_rates = np.zeros((3, n))
        self._last_torques = np.zeros((3, n))

    def observe_saturation(self, signs: np.ndarray) -> None:
        """Per-axis (body torque signs) mixer saturation of the last command, (3, N)."""
        self.saturation = np.asarray(signs, dtype=np.int8)

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray, cosines: Optional[tuple] = None,
                time: float = 0.0) -> np.ndarray:
        """Return tau [N m], shape (3, N); advances integrators and filters (PidLaw)."""
        if self._last_time is not None and time == self._last_time:
            return self._last_torques
        dt = None if self._last_time is None else time - self._last_time
        fresh = dt is not None and 0.0 < dt <= MAX_STEP
        errors = np.stack([reference[0] - angles[0], reference[1] - angles[1],
                           wrap_angles(reference[2] - angles[2])])
        limit = self.max_rate
        setpoints = np.maximum(-limit, np.minimum(limit, self.angle_p * errors
                                                  + reference_rates))
        error = setpoints - rates
        if fresh:
            push = np.where(error > 0.0, 1, np.where(error < 0.0, -1, 0))
            free = (push == 0) | (push != self.saturation)
            limit = self.integrator_limit
            value = self.integrators + self.rate_i * error * dt
            self.integrators = np.where(free, np.maximum(-limit, np.minimum(limit, value)),
                                        self.integrators)
            raw = (rates - self._last_rates) / dt
            alpha = dt / (dt + self.filter_time_constant)
            self.derivatives = self.derivatives + alpha * (raw - self.derivatives)
        else:
            self.derivatives = np.zeros_like(self.derivatives)
        torque = self.rate_p * error + self.integrators - self.rate_d * self.derivatives
        limit = self.torque_limit
        out = np.maximum(-limit, np.minimum(limit, torque))
        self._last_time = time
        self._last_rates = np.array(rates, dtype=np.float64)
        self._last_torques = out
        return out
