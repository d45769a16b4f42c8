"""
What the controller tracks: a held setpoint or a sampled attitude trajectory.

Trajectories come as samples (time, roll/pitch/yaw positions, optional rates),
the way trajectory_msgs/JointTrajectory carries them, and are interpolated with
cubic Hermite splines when rates are given and linearly otherwise.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from quad_msgs_util.interface import AXIS_NAMES as AXES


@dataclass(frozen=True)
class AttitudeReference:
    """Desired attitude [rad] and attitude rates [rad/s] at one instant."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    roll_rate: float = 0.0
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0

    @property
    def angles(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw)."""
        return self.roll, self.pitch, self.yaw

    @property
    def rates(self) -> tuple[float, float, float]:
        """(roll_rate, pitch_rate, yaw_rate)."""
        return self.roll_rate, self.pitch_rate, self.yaw_rate


class SampledTrajectory:
    """An attitude trajectory given by samples, times relative to its start."""

    def __init__(self, times: Sequence[float], positions: Sequence[Sequence[float]],
                 velocities: Optional[Sequence[Sequence[float]]] = None,
                 axes: Sequence[str] = AXES) -> None:
        """
        Check and keep the samples; raise a one-line ValueError naming the first bad point.

        The checks run on numpy arrays and the samples stay in them (the controller builds
        a trajectory of up to max_trajectory_points in its control thread: turning 5,000
        rows into Python lists took longer than all the checks); :meth:`sample` takes the
        two rows it interpolates as lists, and the times as a list for ``bisect``.
        """
        unknown = [a for a in axes if a not in AXES]
        if unknown or len(set(axes)) != len(axes) or not axes:
            raise ValueError(f'trajectory joint names {_names(axes)}: must be distinct names '
                             f'from {", ".join(AXES)}')
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if not t.size:
            raise ValueError('trajectory: must have at least one point')
        if len(positions) != t.size:
            raise ValueError(f'trajectory: {len(positions)} position rows for {t.size} '
                             'times: must be equal')
        if velocities is not None and len(velocities) != t.size:
            raise ValueError(f'trajectory: {len(velocities)} velocity rows for {t.size} '
                             'times: must be equal (or none)')
        bad = np.flatnonzero(~(np.isfinite(t) & (t >= 0.0)))
        if bad.size:
            index = int(bad[0])
            raise ValueError(f'trajectory point {index}: time_from_start {t[index]}: must be '
                             'finite and >= 0')
        bad = np.flatnonzero(np.diff(t) <= 0.0)
        if bad.size:
            index = int(bad[0]) + 1
            raise ValueError(f'trajectory point {index}: time_from_start {t[index]}: must be '
                             f'greater than the previous {t[index - 1]}')
        width = len(axes)
        rows = {'positions': _matrix(positions, width, 'positions')}
        if velocities is not None:
            rows['velocities'] = _matrix(velocities, width, 'velocities')
        for label, matrix in rows.items():
            bad = np.flatnonzero(~np.isfinite(matrix).all(axis=1))
            if bad.size:
                index = int(bad[0])
                raise ValueError(f'trajectory point {index}: {label} {matrix[index].tolist()}:'
                                 ' must be finite')
        self.axes = tuple(axes)
        self.times: list[float] = t.tolist()
        self._positions = rows['positions']
        self._velocities = rows.get('velocities')

    @property
    def positions(self) -> list[list[float]]:
        """Return the position rows [rad] as lists."""
        return self._positions.tolist()

    @property
    def velocities(self) -> Optional[list[list[float]]]:
        """Return the rate rows [rad/s] as lists, or None when the samples have none."""
        return None if self._velocities is None else self._velocities.tolist()

    @property
    def duration(self) -> float:
        """Time of the last sample."""
        return self.times[-1]

    def sample(self, t: float) -> tuple[list[float], list[float]]:
        """
        Positions and rates of the trajectory's axes at ``t`` after its start.

        Before the first sample the first is held; after the last the last is
        held with zero rate.
        """
        times = self.times
        if t <= times[0]:
            return self._positions[0].tolist(), [0.0] * len(self.axes)
        if t >= times[-1]:
            return self._positions[-1].tolist(), [0.0] * len(self.axes)
        i = bisect.bisect_right(times, t) - 1
        t0, t1 = times[i], times[i + 1]
        h = t1 - t0
        s = (t - t0) / h
        p0, p1 = self._positions[i].tolist(), self._positions[i + 1].tolist()
        if self._velocities is None:
            return ([a + s * (b - a) for a, b in zip(p0, p1)],
                    [(b - a) / h for a, b in zip(p0, p1)])
        v0, v1 = self._velocities[i].tolist(), self._velocities[i + 1].tolist()
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        positions = [h00 * a + h10 * h * va + h01 * b + h11 * h * vb
                     for a, b, va, vb in zip(p0, p1, v0, v1)]
        rates = [(d00 * a + d10 * h * va + d01 * b + d11 * h * vb) / h
                 for a, b, va, vb in zip(p0, p1, v0, v1)]
        return positions, rates


def _names(axes: Sequence[str]) -> list[str]:
    """Return at most six joint names, each cut to 20 characters, for a message."""
    return [name if len(name) <= 20 else f'{name[:17]}...' for name in list(axes)[:6]]


def _matrix(rows: Sequence[Sequence[float]], width: int, label: str) -> np.ndarray:
    """Return the rows as an (N, width) float array; a ValueError names the first bad row."""
    if isinstance(rows, np.ndarray) and rows.ndim == 2 and rows.shape[1] == width:
        return np.array(rows, dtype=np.float64)  # a copy: the caller keeps its array
    for index, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f'trajectory point {index}: {len(row)} {label} for {width} '
                             'joints: must be equal')
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), width)


def sinusoid_trajectory(amplitudes: Sequence[float], frequencies: Sequence[float],
                        duration: float, sample_period: float = 0.05,
                        axes: Sequence[str] = AXES) -> SampledTrajectory:
    """Sample A sin(w t) per axis (amplitude rad, frequency rad/s) with exact rates."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration = {duration}: must be > 0')
    if not (math.isfinite(sample_period) and 0.0 < sample_period <= duration):
        raise ValueError(f'sample_period = {sample_period}: must be in (0, duration]')
    count = int(math.floor(duration / sample_period + 1e-9)) + 1
    times = [k * sample_period for k in range(count)]
    positions = [[a * math.sin(w * t) for a, w in zip(amplitudes, frequencies)] for t in times]
    velocities = [[a * w * math.cos(w * t) for a, w in zip(amplitudes, frequencies)]
                  for t in times]
    return SampledTrajectory(times, positions, velocities, axes)


#: The paper's tracking task: roll 20 deg at 0.5 rad/s, yaw 10 deg at 0.1 rad/s.
PAPER_TRACKING = {'amplitudes': (math.radians(20.0), 0.0, math.radians(10.0)),
                  'frequencies': (0.5, 0.0, 0.1)}


class ReferenceGenerator:
    """Holds the active setpoint, optionally overridden by a trajectory in progress."""

    def __init__(self, setpoint: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self._setpoint = [float(v) for v in setpoint]
        self._trajectory: Optional[SampledTrajectory] = None
        self._start: Optional[float] = 0.0

    @property
    def trajectory(self) -> Optional[SampledTrajectory]:
        """Return the trajectory being followed (or waiting for its start), if any."""
        return self._trajectory

    @property
    def start_time(self) -> Optional[float]:
        """Start of the trajectory (clock of ``sample``); None until the first sample."""
        return self._start if self._trajectory is not None else None

    def set_setpoint(self, roll: float, pitch: float, yaw: float) -> None:
        """Hold a constant attitude; cancels any trajectory."""
        self._setpoint = [roll, pitch, yaw]
        self._trajectory = None

    def set_trajectory(self, trajectory: SampledTrajectory,
                       start_time: Optional[float]) -> None:
        """
        Follow ``trajectory`` from ``start_time`` (seconds, same clock as ``sample``).

        None starts it at the next :meth:`sample` (a JointTrajectory stamped 0: "start on
        receipt", i.e. at the state that follows it).
        """
        self._trajectory = trajectory
        self._start = start_time

    def sample(self, t: float) -> AttitudeReference:
        """Return the reference at time ``t``; when a trajectory ends its last point is held."""
        angles = list(self._setpoint)
        rates = [0.0, 0.0, 0.0]
        trajectory = self._trajectory
        if trajectory is not None:
            if self._start is None:
                self._start = t
            positions, velocities = trajectory.sample(t - self._start)
            for axis, position, velocity in zip(trajectory.axes, positions, velocities):
                index = AXES.index(axis)
                angles[index] = position
                rates[index] = velocity
            if t - self._start >= trajectory.duration:
                for axis, position in zip(trajectory.axes, positions):
                    self._setpoint[AXES.index(axis)] = position
                self._trajectory = None
        return AttitudeReference(*angles, *rates)
