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

AXES = ('roll', 'pitch', 'yaw')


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
        if not times:
            raise ValueError('trajectory: must have at least one point')
        unknown = [a for a in axes if a not in AXES]
        if unknown or len(set(axes)) != len(axes) or not axes:
            raise ValueError(f'trajectory joint names {list(axes)}: must be distinct names '
                             f'from {", ".join(AXES)}')
        if len(positions) != len(times):
            raise ValueError(f'trajectory: {len(positions)} position rows for {len(times)} '
                             'times: must be equal')
        if velocities is not None and len(velocities) != len(times):
            raise ValueError(f'trajectory: {len(velocities)} velocity rows for {len(times)} '
                             'times: must be equal (or none)')
        width = len(axes)
        for index, t in enumerate(times):
            if not math.isfinite(t) or t < 0.0:
                raise ValueError(f'trajectory point {index}: time_from_start {t}: must be '
                                 'finite and >= 0')
            if index and t <= times[index - 1]:
                raise ValueError(f'trajectory point {index}: time_from_start {t}: must be '
                                 f'greater than the previous {times[index - 1]}')
            rows = [('positions', positions[index])]
            if velocities is not None:
                rows.append(('velocities', velocities[index]))
            for label, row in rows:
                if len(row) != width:
                    raise ValueError(f'trajectory point {index}: {len(row)} {label} for '
                                     f'{width} joints: must be equal')
                if not all(math.isfinite(v) for v in row):
                    raise ValueError(f'trajectory point {index}: {label} {list(row)}: must '
                                     'be finite')
        self.axes = tuple(axes)
        self.times = [float(t) for t in times]
        self.positions = [[float(v) for v in row] for row in positions]
        self.velocities = (None if velocities is None
                           else [[float(v) for v in row] for row in velocities])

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
            return list(self.positions[0]), [0.0] * len(self.axes)
        if t >= times[-1]:
            return list(self.positions[-1]), [0.0] * len(self.axes)
        i = bisect.bisect_right(times, t) - 1
        t0, t1 = times[i], times[i + 1]
        h = t1 - t0
        s = (t - t0) / h
        p0, p1 = self.positions[i], self.positions[i + 1]
        if self.velocities is None:
            return ([a + s * (b - a) for a, b in zip(p0, p1)],
                    [(b - a) / h for a, b in zip(p0, p1)])
        v0, v1 = self.velocities[i], self.velocities[i + 1]
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        positions = [h00 * a + h10 * h * va + h01 * b + h11 * h * vb
                     for a, b, va, vb in zip(p0, p1, v0, v1)]
        rates = [(d00 * a + d10 * h * va + d01 * b + d11 * h * vb) / h
                 for a, b, va, vb in zip(p0, p1, v0, v1)]
        return positions, rates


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
        self._start = 0.0

    @property
    def trajectory(self) -> Optional[SampledTrajectory]:
        """Return the trajectory being followed, if any."""
        return self._trajectory

    def set_setpoint(self, roll: float, pitch: float, yaw: float) -> None:
        """Hold a constant attitude; cancels any trajectory."""
        self._setpoint = [roll, pitch, yaw]
        self._trajectory = None

    def set_trajectory(self, trajectory: SampledTrajectory, start_time: float) -> None:
        """Follow ``trajectory`` from ``start_time`` (seconds, same clock as ``sample``)."""
        self._trajectory = trajectory
        self._start = start_time

    def sample(self, t: float) -> AttitudeReference:
        """Return the reference at time ``t``; when a trajectory ends its last point is held."""
        angles = list(self._setpoint)
        rates = [0.0, 0.0, 0.0]
        trajectory = self._trajectory
        if trajectory is not None:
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
