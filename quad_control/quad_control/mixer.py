"""
From collective thrust and the paper's U1-U3 to rotor speeds and motor voltages.

T = b sum(w_i^2), U1 = b (w4^2 - w2^2), U2 = b (w3^2 - w1^2),
U3 = d (w1^2 - w2^2 + w3^2 - w4^2); inverted exactly, and voltages come from the
motor model at steady state (the inverse of seed Eq. 2 with dw/dt = 0).

When the exact inverse asks a rotor for more (or less) than the motors can reach,
the mixer gives up what matters least for attitude, in the order flight stacks use
(PX4's mixer does the same): first the collective thrust is moved so that the roll
and pitch differential fits, roll and pitch are scaled down together only if they
alone exceed the motors' range, and the yaw differential is cut last to what is
left. Within the limits the result is bit-for-bit the plain inverse.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quad_msgs_util.vehicle_parameters import VehicleParameters

#: Relative tolerance below which a requested and an achieved input count as equal.
SATURATION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class MixerOutput:
    """Rotor speeds aimed at, the voltages that hold them, and whether any was clamped."""

    rotor_speeds: tuple[float, float, float, float]
    voltages: tuple[float, float, float, float]
    saturated: bool
    #: (T, U1, U2, U3) the rotor speeds actually give (the request itself unless saturated)
    achieved: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    #: per axis (U1, U2, U3): +1 if less than requested was given, -1 if more (i.e. the
    #: request was cut in the negative direction), 0 if given in full: what an integrator
    #: needs for anti-windup
    axis_saturation: tuple[int, int, int] = (0, 0, 0)


class Mixer:
    """Exact inverse of the rotor allocation, with attitude-first desaturation."""

    def __init__(self, vehicle: VehicleParameters) -> None:
        self.vehicle = vehicle
        self.b = vehicle.thrust_coefficient
        self.d = vehicle.drag_coefficient
        motor = vehicle.motor
        self.max_speed = motor.steady_speed(motor.voltage_max, self.d)
        self.min_speed = motor.steady_speed(motor.voltage_min, self.d)
        self._low, self._high = self.min_speed ** 2, self.max_speed ** 2
        self._steady_voltage = motor.steady_voltage
        self._voltage_min, self._voltage_max = motor.voltage_min, motor.voltage_max

    def mix(self, thrust: float, u1: float, u2: float, u3: float) -> MixerOutput:
        """Rotor speeds and voltages for thrust [N], U1, U2 [N] and U3 [N m]."""
        b, d = self.b, self.d
        sum13 = 0.5 * (thrust / b + u3 / d)
        sum24 = 0.5 * (thrust / b - u3 / d)
        squares = [0.5 * (sum13 - u2 / b), 0.5 * (sum24 - u1 / b),
                   0.5 * (sum13 + u2 / b), 0.5 * (sum24 + u1 / b)]
        low, high = self._low, self._high
        s1, s2, s3, s4 = squares
        saturated = not (low <= s1 <= high and low <= s2 <= high and low <= s3 <= high
                         and low <= s4 <= high)
        if saturated:
            squares = self._desaturate(thrust, u1, u2, u3, low, high)
        sqrt = math.sqrt
        speeds = tuple(sqrt(low if q < low else high if q > high else q) for q in squares)
        voltage, v_min, v_max = self._steady_voltage, self._voltage_min, self._voltage_max
        voltages = tuple(min(max(voltage(w, d), v_min), v_max) for w in speeds)
        if not saturated:
            # The exact inverse: the request is what the rotors give (up to rounding).
            return MixerOutput(speeds, voltages, False,  # type: ignore[arg-type]
                               (thrust, u1, u2, u3))
        s1, s2, s3, s4 = (w * w for w in speeds)
        achieved = (b * (s1 + s2 + s3 + s4), b * (s4 - s2), b * (s3 - s1),
                    d * (s1 - s2 + s3 - s4))
        scale = (b * high, b * high, d * high)
        signs = tuple(0 if abs(want - got) <= SATURATION_TOLERANCE * size
                      else (1 if want > got else -1)
                      for want, got, size in zip((u1, u2, u3), achieved[1:], scale))
        return MixerOutput(speeds, voltages, True,  # type: ignore[arg-type]
                           achieved, signs)  # type: ignore[arg-type]

    def _desaturate(self, thrust: float, u1: float, u2: float, u3: float, low: float,
                    high: float) -> list[float]:
        """Squared speeds within [low, high]: roll/pitch first, then thrust, yaw last."""
        b, d = self.b, self.d
        span = high - low
        # Roll/pitch differential per rotor: -U2/2b, -U1/2b, +U2/2b, +U1/2b.
        half = max(abs(u1), abs(u2)) / (2.0 * b)
        if 2.0 * half > span:
            factor = span / (2.0 * half)
            u1, u2, half = u1 * factor, u2 * factor, 0.5 * span
        roll_pitch = (-u2 / (2.0 * b), -u1 / (2.0 * b), u2 / (2.0 * b), u1 / (2.0 * b))
        # Collective (per rotor) moved as little as possible so that roll and pitch fit.
        base = min(max(thrust / (4.0 * b), low + half), high - half)
        # Yaw differential +y on rotors 1, 3 and -y on 2, 4, cut to the room left.
        y = u3 / (4.0 * d)
        if y >= 0.0:
            room = min(min(high - base - roll_pitch[i] for i in (0, 2)),
                       min(base + roll_pitch[i] - low for i in (1, 3)))
            y = min(y, max(room, 0.0))
        else:
            room = min(min(base + roll_pitch[i] - low for i in (0, 2)),
                       min(high - base - roll_pitch[i] for i in (1, 3)))
            y = max(y, -max(room, 0.0))
        squares = [base + roll_pitch[0] + y, base + roll_pitch[1] - y,
                   base + roll_pitch[2] + y, base + roll_pitch[3] - y]
        # A rotor put on a limit above lands there up to rounding: put it exactly there.
        snap = 1e-12 * high
        return [low if s < low + snap else high if s > high - snap else s for s in squares]
