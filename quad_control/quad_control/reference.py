"""
What the controller tracks: a held setpoint, a sampled attitude trajectory or body rates.

Trajectories come as samples (time, roll/pitch/yaw positions, optional rates),
the way trajectory_msgs/JointTrajectory carries them, and are interpolated with
cubic Hermite splines when rates are given and linearly otherwise.

Beside the attitude, :class:`ReferenceGenerator` holds the two streamed setpoints of a
flight stack, each fresh for a timeout after its receipt, counted in the states' time (the
``t`` of :meth:`ReferenceGenerator.sample`: simulated time in lockstep, the IMU stamps of a
replay), never from the message's own stamp:

* a collective thrust [N] (``thrust_setpoint``): replaces the hover feed-forward while
  fresh. When it expires the controller goes back to the hover feed-forward, not to the last
  thrust: with no altitude loop here, holding a climb or descent thrust would keep climbing or
  descending, while the feed-forward (weight over the tilt cosine) holds the vertical speed.
  PX4 likewise leaves offboard control when its setpoint stream stops (COM_OF_LOSS_T).
* body rates [rad/s] (``rate_setpoint``): while fresh the reference is the measured attitude
  (no attitude error) with these body rates, which the laws that take them track
  (:attr:`AttitudeReference.body_rates`). When they expire the vehicle is levelled at its
  current heading (roll = pitch = 0, yaw = the state's): what a pilot's stabilised mode
  does; the last attitude setpoint may be far from where the rates took the vehicle.

The latest command wins: a setpoint or trajectory ends the body rates, body rates end a
trajectory (and replace the held setpoint while they last). The thrust is independent of
the attitude source. A clock going backwards (a restarted simulation) restarts the age of a
held thrust or rate from the new time. Every expiry is said once in :attr:`events` (the node
logs and drains them).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import Any, Optional, Sequence

import numpy as np
from quad_msgs_util.attitude_math import quaternion_from_euler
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
    #: collective thrust [N] to apply instead of the hover feed-forward (None: feed-forward)
    thrust: Optional[float] = None
    #: body rates (p, q, r) [rad/s] to track instead of an attitude (None: attitude control);
    #: the angles then are the measured attitude, the angle rates 0
    body_rates: Optional[tuple[float, float, float]] = None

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


Quaternion = tuple[float, float, float, float]


def multiply(a: Sequence[float], b: Sequence[float]) -> Quaternion:
    """Hamilton product a b of quaternions (x, y, z, w): b first, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


#: Turn the x axis onto x, y and z (an arrow marker points along its x axis).
_AXIS_TURNS = ((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)),
               (0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5)))


def ghost_triad(body: Sequence[float], angles: Sequence[float]) -> list[Quaternion]:
    """
    Return the orientations, in the body frame, of arrows along the reference's x, y, z axes.

    ``body`` is the measured attitude (x, y, z, w: body -> world), ``angles`` the reference
    roll, pitch, yaw. Each is conj(q_body) q_ref q_axis: drawn in the body frame (through TF
    at the state's stamp) the arrows show the reference's axes in the world, at the vehicle.
    """
    x, y, z, w = body
    relative = multiply((-x, -y, -z, w), quaternion_from_euler(*angles))
    return [multiply(relative, turn) for turn in _AXIS_TURNS]


class StreamedSetpoint:
    """
    A value that is fresh for ``timeout`` seconds after its receipt (states' time).

    The receipt time is the latest state's time when the value came (None: it came before
    any state, so its age starts at the next sample).
    """

    def __init__(self, name: str, timeout: float) -> None:
        self.name = name
        self.timeout = timeout
        self.value: Any = None
        self.received: Optional[float] = None
        self.expired = False
        self.expiries = 0  # how often a value went stale (/diagnostics)

    def hold(self, value: Any, now: Optional[float]) -> None:
        """Hold ``value`` from ``now`` (the latest state's time, None before the first)."""
        self.value, self.received, self.expired = value, now, False

    def clear(self) -> None:
        """Forget the value (not an expiry)."""
        self.value, self.received, self.expired = None, None, False

    def fresh(self, t: float) -> bool:
        """Return whether the value is still fresh at ``t``; False (and expired) once old."""
        if self.value is None:
            return False
        if self.received is None or t < self.received:
            self.received = t  # the first state after it, or the clock went back
        if t - self.received > self.timeout:
            self.value, self.expired = None, True
            self.expiries += 1
            return False
        return True

    def age(self, t: Optional[float]) -> Optional[float]:
        """Return the age [s] at ``t`` of a held value (None: none held, or no time yet)."""
        if self.value is None or self.received is None or t is None:
            return None
        return max(t - self.received, 0.0)


class ReferenceGenerator:
    """Holds the active setpoint (or trajectory, or body rates) and the streamed thrust."""

    def __init__(self, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 thrust_timeout: float = 0.5, rate_timeout: float = 0.5) -> None:
        self._setpoint = [float(v) for v in setpoint]
        self._trajectory: Optional[SampledTrajectory] = None
        self._start: Optional[float] = 0.0
        self.thrust = StreamedSetpoint('thrust_setpoint', thrust_timeout)
        self.rates = StreamedSetpoint('rate_setpoint', rate_timeout)
        #: one line per expiry since the node last drained it
        self.events: list[str] = []

    @property
    def trajectory(self) -> Optional[SampledTrajectory]:
        """Return the trajectory being followed (or waiting for its start), if any."""
        return self._trajectory

    @property
    def start_time(self) -> Optional[float]:
        """Start of the trajectory (clock of ``sample``); None until the first sample."""
        return self._start if self._trajectory is not None else None

    @property
    def setpoint(self) -> tuple[float, float, float]:
        """Return the attitude held (roll, pitch, yaw) [rad], the rates' fallback aside."""
        return tuple(self._setpoint)  # type: ignore[return-value]

    def set_setpoint(self, roll: float, pitch: float, yaw: float) -> None:
        """Hold a constant attitude; cancels any trajectory and body rates."""
        self._setpoint = [roll, pitch, yaw]
        self._trajectory = None
        self.rates.clear()

    def set_thrust(self, thrust: float, now: Optional[float]) -> None:
        """Apply a collective thrust [N] from ``now`` (latest state's time) for its timeout."""
        self.thrust.hold(float(thrust), now)

    def set_body_rates(self, rates: Sequence[float], now: Optional[float]) -> None:
        """Track body rates [rad/s] from ``now`` for their timeout; cancels a trajectory."""
        self.rates.hold(tuple(float(v) for v in rates), now)
        self._trajectory = None

    def end_body_rates(self, heading: Optional[float]) -> bool:
        """
        End body-rate tracking now (e.g. a law that takes none): level at ``heading``.

        Return whether rates were being tracked. ``heading`` None keeps the held yaw.
        """
        if self.rates.value is None:
            return False
        self.rates.clear()
        self._level(heading)
        return True

    def _level(self, heading: Optional[float]) -> None:
        self._setpoint = [0.0, 0.0, self._setpoint[2] if heading is None else heading]

    def set_trajectory(self, trajectory: SampledTrajectory,
                       start_time: Optional[float]) -> None:
        """
        Follow ``trajectory`` from ``start_time`` (seconds, same clock as ``sample``).

        None starts it at the next :meth:`sample` (a JointTrajectory stamped 0: "start on
        receipt", i.e. at the state that follows it).
        """
        self._trajectory = trajectory
        self._start = start_time
        self.rates.clear()

    def sample(self, t: float,
               attitude: Optional[Sequence[float]] = None) -> AttitudeReference:
        """
        Return the reference at time ``t``; when a trajectory ends its last point is held.

        ``attitude`` is the measured (roll, pitch, yaw): the angles of a body-rate reference,
        and the heading the vehicle is levelled at when the rates expire (without it, the
        held setpoint's angles and yaw).
        """
        thrust = self.thrust.value if self.thrust.fresh(t) else None
        if self.thrust.expired:
            self.thrust.expired = False
            self.events.append(f'thrust_setpoint: none for more than thrust_timeout '
                               f"{self.thrust.timeout:g} s (states' time): back to the hover "
                               'feed-forward')
        if self.rates.fresh(t):
            angles = list(attitude) if attitude is not None else list(self._setpoint)
            return AttitudeReference(*angles, 0.0, 0.0, 0.0, thrust=thrust,
                                     body_rates=self.rates.value)
        if self.rates.expired:
            self.rates.expired = False
            self._level(None if attitude is None else attitude[2])
            self.events.append(f'rate_setpoint: none for more than rate_timeout '
                               f"{self.rates.timeout:g} s (states' time): levelled at yaw "
                               f'{self._setpoint[2]:.3f} rad')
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
        return AttitudeReference(*angles, *rates, thrust=thrust)
