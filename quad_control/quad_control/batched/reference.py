"""
References for N vehicles: a held setpoint per vehicle, optionally a sampled trajectory.

The trajectories share their sample times (one clock for every vehicle) and have their own
positions and rates per vehicle; sampling is :meth:`SampledTrajectory.sample` (linear or
cubic Hermite) with the interval and basis computed once as Python floats and applied to
every vehicle with the same operations, so each vehicle gets bit for bit the reference a
scalar :class:`~quad_control.reference.ReferenceGenerator` with the same setpoint and a
trajectory started at t = 0 gives (the only kind a scenario file builds).
"""

from __future__ import annotations

import bisect
from typing import Optional, Sequence

import numpy as np

from quad_control.reference import AXES, SampledTrajectory


class BatchedReference:
    """
    Setpoints (3, N) and optional common-time trajectories started at t = 0.

    ``trajectories[k]`` None: vehicle k holds its setpoint (a batch may mix both).
    """

    def __init__(self, setpoints: np.ndarray,
                 trajectories: Optional[Sequence[Optional[SampledTrajectory]]] = None
                 ) -> None:
        points = np.array(setpoints, dtype=np.float64)
        if points.ndim != 2 or points.shape[0] != 3 or not np.isfinite(points).all():
            raise ValueError(f'setpoints: shape {points.shape}: must be (3, N) finite numbers')
        self.setpoints = points
        self.count = points.shape[1]
        self._times: Optional[list[float]] = None
        if trajectories is None or all(t is None for t in trajectories):
            return
        if len(trajectories) != self.count:
            raise ValueError(f'trajectories: {len(trajectories)} for {self.count} vehicles: '
                             'must be one (or None) per vehicle')
        first = next(t for t in trajectories if t is not None)
        self._some = np.array([t is None for t in trajectories])
        for k, traj in enumerate(trajectories):
            if traj is None:
                continue
            if traj.times != first.times or traj.axes != first.axes:
                raise ValueError(f'trajectories[{k}]: must have the sample times and axes of '
                                 'trajectories[0] (one clock for the batch)')
            if (traj.velocities is None) != (first.velocities is None):
                raise ValueError(f'trajectories[{k}]: all or none must carry rates')
        self._times = list(first.times)
        self._rows = [AXES.index(a) for a in first.axes]
        # Distinct trajectories once (K, axes, M), each vehicle an index into them (a fleet
        # flying one trajectory stores it once); M-th column zeros for setpoint vehicles.
        distinct: dict[int, int] = {}
        tables = []
        for traj in trajectories:
            if traj is not None and id(traj) not in distinct:
                distinct[id(traj)] = len(tables)
                tables.append(traj)
        zeros = np.zeros((len(first.times), len(first.axes)))
        self._which = np.array([len(tables) if t is None else distinct[id(t)]
                                for t in trajectories])
        self._positions = np.stack([np.array(t.positions) for t in tables] + [zeros], axis=-1)
        self._velocities = (None if first.velocities is None else np.stack(
            [np.array(t.velocities) for t in tables] + [zeros], axis=-1))
        self._single = len(tables) == 1 and not self._some.any()

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Angles (3, N) and angle rates (3, N) at ``t`` (ReferenceGenerator.sample)."""
        angles = self.setpoints.copy()
        rates = np.zeros((3, self.count))
        times = self._times
        if times is None:
            return angles, rates
        rows = self._rows
        held = self.setpoints[rows]
        if t <= times[0]:
            angles[rows] = self._column(self._positions[0])
        elif t >= times[-1]:
            angles[rows] = self._column(self._positions[-1])
        else:
            self._interpolate(t, angles, rates)
        if self._some.any():
            angles[rows] = np.where(self._some, held, angles[rows])
            rates[rows] = np.where(self._some, 0.0, rates[rows])
        return angles, rates

    def _column(self, table: np.ndarray) -> np.ndarray:
        """Each vehicle's column of a (axes, M) table: (axes, N), or (axes, 1) for all alike."""
        return table[:, :1] if self._single else table[:, self._which]

    def _interpolate(self, t: float, angles: np.ndarray, rates: np.ndarray) -> None:
        """SampledTrajectory.sample between two samples, every vehicle at once."""
        times = self._times
        assert times is not None
        rows = self._rows
        i = bisect.bisect_right(times, t) - 1
        t0, t1 = times[i], times[i + 1]
        h = t1 - t0
        s = (t - t0) / h
        column = self._column
        p0, p1 = column(self._positions[i]), column(self._positions[i + 1])
        if self._velocities is None:
            angles[rows] = p0 + s * (p1 - p0)
            rates[rows] = (p1 - p0) / h
            return
        v0, v1 = column(self._velocities[i]), column(self._velocities[i + 1])
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        angles[rows] = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
        rates[rows] = (d00 * p0 + d10 * h * v0 + d01 * p1 + d11 * h * v1) / h
