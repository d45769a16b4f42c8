"""
The mixer for N vehicles: :class:`quad_control.mixer.Mixer` vectorised over a vehicle axis.

Same exact inverse of the rotor allocation, same attitude-first desaturation (collective
moved so that roll and pitch fit, roll and pitch scaled together only if they alone do not
fit, yaw cut last), written with the scalar mixer's floating-point operations in its order,
element-wise, so every vehicle's rotor speeds and voltages are bit for bit those of a scalar
``Mixer`` of the same vehicle (tests/integration/test_batched_core.py checks random commands,
inside and
beyond the limits). The desaturation runs only on the vehicles that need it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from quad_control.mixer import SATURATION_TOLERANCE
from quad_msgs_util.vehicle_parameters import VehicleParameters


@dataclass(frozen=True)
class BatchedMixerOutput:
    """Rotor speeds (4, N), voltages (4, N) and per-vehicle saturation (N,) bool."""

    rotor_speeds: np.ndarray
    voltages: np.ndarray
    saturated: np.ndarray


class BatchedMixer:
    """Exact inverse of the allocation with attitude-first desaturation, per vehicle."""

    def __init__(self, vehicles: Sequence[VehicleParameters]) -> None:
        if not vehicles:
            raise ValueError('vehicles: must be at least one vehicle')
        self.count = len(vehicles)

        def column(values: Sequence[float]) -> np.ndarray:
            return np.array([float(v) for v in values], dtype=np.float64)

        self.b = column([v.thrust_coefficient for v in vehicles])
        self.d = column([v.drag_coefficient for v in vehicles])
        motors = [v.motor for v in vehicles]
        max_speed = [m.steady_speed(m.voltage_max, d) for m, d in zip(motors, self.d)]
        min_speed = [m.steady_speed(m.voltage_min, d) for m, d in zip(motors, self.d)]
        self.low = column([w ** 2 for w in min_speed])
        self.high = column([w ** 2 for w in max_speed])
        # motor.steady_voltage(w, d) = back_emf * r * w + resistance * d * w * w / (eta r kt)
        self._emf = column([m.back_emf_constant * m.gear_ratio for m in motors])
        self._rd = column([m.resistance * d for m, d in zip(motors, self.d)])
        self._den = column([m.gearbox_efficiency * m.gear_ratio * m.torque_constant
                            for m in motors])
        self.voltage_min = column([m.voltage_min for m in motors])
        self.voltage_max = column([m.voltage_max for m in motors])

    def mix(self, thrust: np.ndarray, u1: np.ndarray, u2: np.ndarray,
            u3: np.ndarray) -> BatchedMixerOutput:
        """Rotor speeds and voltages for thrust [N], U1, U2 [N], U3 [N m], each (N,)."""
        b, d = self.b, self.d
        tb = thrust / b
        ud = u3 / d
        sum13 = 0.5 * (tb + ud)
        sum24 = 0.5 * (tb - ud)
        u1b = u1 / b
        u2b = u2 / b
        squares = np.stack([0.5 * (sum13 - u2b), 0.5 * (sum24 - u1b),
                            0.5 * (sum13 + u2b), 0.5 * (sum24 + u1b)])
        low, high = self.low, self.high
        outside = ((squares < low) | (squares > high)).any(axis=0)
        if outside.any():
            index = np.flatnonzero(outside)
            squares[:, index] = self._desaturate(index, thrust[index], u1[index],
                                                 u2[index], u3[index])
        speeds = np.sqrt(np.minimum(np.maximum(squares, low), high))
        voltages = self._emf * speeds + self._rd * speeds * speeds / self._den
        voltages = np.minimum(np.maximum(voltages, self.voltage_min), self.voltage_max)
        return BatchedMixerOutput(speeds, voltages, outside)

    def _desaturate(self, index: np.ndarray, thrust: np.ndarray, u1: np.ndarray,
                    u2: np.ndarray, u3: np.ndarray) -> np.ndarray:
        """Mixer._desaturate on the vehicles ``index``: (4, len(index)) squared speeds."""
        b, d = self.b[index], self.d[index]
        low, high = self.low[index], self.high[index]
        span = high - low
        half = np.maximum(np.abs(u1), np.abs(u2)) / (2.0 * b)
        scale = 2.0 * half > span
        if scale.any():
            factor = span[scale] / (2.0 * half[scale])
            u1 = u1.copy()
            u2 = u2.copy()
            half = half.copy()
            u1[scale] = u1[scale] * factor
            u2[scale] = u2[scale] * factor
            half[scale] = 0.5 * span[scale]
        b2 = 2.0 * b
        rp = (-u2 / b2, -u1 / b2, u2 / b2, u1 / b2)
        base = np.minimum(np.maximum(thrust / (4.0 * b), low + half), high - half)
        y = u3 / (4.0 * d)
        top = [high - base - rp[i] for i in range(4)]
        bottom = [base + rp[i] - low for i in range(4)]
        room_up = np.minimum(np.minimum(top[0], top[2]), np.minimum(bottom[1], bottom[3]))
        room_down = np.minimum(np.minimum(bottom[0], bottom[2]), np.minimum(top[1], top[3]))
        up = y >= 0.0
        y = np.where(up, np.minimum(y, np.maximum(room_up, 0.0)),
                     np.maximum(y, -np.maximum(room_down, 0.0)))
        squares = np.stack([base + rp[0] + y, base + rp[1] - y,
                            base + rp[2] + y, base + rp[3] - y])
        snap = 1e-12 * high
        return np.where(squares < low + snap, low,
                        np.where(squares > high - snap, high, squares))

    def axis_saturation(self, thrust: np.ndarray, u1: np.ndarray, u2: np.ndarray,
                        u3: np.ndarray, output: BatchedMixerOutput) -> np.ndarray:
        """Per axis (U1, U2, U3) sign of the cut, (3, N) ints, as MixerOutput.axis_saturation."""
        s = output.rotor_speeds * output.rotor_speeds
        b, d = self.b, self.d
        achieved = (b * (s[3] - s[1]), b * (s[2] - s[0]), d * (s[0] - s[1] + s[2] - s[3]))
        sizes = (b * self.high, b * self.high, d * self.high)
        signs = np.zeros((3, self.count), dtype=np.int8)
        for k, (want, got, size) in enumerate(zip((u1, u2, u3), achieved, sizes)):
            cut = np.abs(want - got) > SATURATION_TOLERANCE * size
            signs[k] = np.where(cut, np.where(want > got, 1, -1), 0)
        signs[:, ~output.saturated] = 0
        return signs
