"""
The attitude controller: a law (Lyapunov or fuzzy), thrust feed-forward and the mixer.

Switching the law cross-fades the body torques of the old and new law over
``blend_time`` seconds, so the motor commands do not jump.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence, Union

from quad_control.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.lyapunov import DEFAULT_GAINS, LyapunovLaw
from quad_control.mixer import Mixer
from quad_control.reference import AttitudeReference
from quad_control.state import AttitudeState
from quad_plant.vehicle import VehicleParameters

LAWS = ('lyapunov', 'fuzzy')
Law = Union[LyapunovLaw, FuzzyLyapunovLaw]


@dataclass(frozen=True)
class ControlOutput:
    """Everything one controller update decides and can be monitored by."""

    time: float
    law: str
    thrust: float
    torque: tuple[float, float, float]
    inputs: tuple[float, float, float]
    rotor_speeds: tuple[float, float, float, float]
    voltages: tuple[float, float, float, float]
    saturated: bool
    lyapunov: tuple[float, float, float]
    lyapunov_rate: tuple[float, float, float]


class AttitudeController:
    """Computes motor voltages from the attitude state and the reference."""

    def __init__(self, vehicle: VehicleParameters, law: str = 'lyapunov',
                 gains: Sequence[float] = DEFAULT_GAINS,
                 fuzzy_file: Optional[str] = None, blend_time: float = 0.2,
                 tilt_compensation: bool = True, max_tilt_compensation: float = 1.2) -> None:
        if law not in LAWS:
            raise ValueError(f'controller = {law!r}: must be one of {", ".join(LAWS)}')
        if not (math.isfinite(blend_time) and blend_time >= 0.0):
            raise ValueError(f'blend_time = {blend_time}: must be >= 0')
        self.vehicle = vehicle
        self.mixer = Mixer(vehicle)
        self.laws: dict[str, Law] = {
            'lyapunov': LyapunovLaw(vehicle, gains),
            'fuzzy': FuzzyLyapunovLaw(vehicle, fuzzy_file=fuzzy_file),
        }
        self.law_name = law
        self.blend_time = blend_time
        self.tilt_compensation = tilt_compensation
        self.min_tilt_cosine = math.cos(max_tilt_compensation)
        self._previous_law: Optional[str] = None
        self._switch_time = 0.0
        self._last_lyapunov: Optional[tuple[float, tuple[float, float, float]]] = None

    @property
    def law(self) -> Law:
        """Return the active law."""
        return self.laws[self.law_name]

    def set_gains(self, gains: Sequence[float]) -> None:
        """Change the Lyapunov gains k1, k2, k3."""
        self.laws['lyapunov'].set_gains(gains)  # type: ignore[union-attr]

    def set_fuzzy_file(self, path: str) -> None:
        """Load another fuzzy data file (raises and keeps the old one on error)."""
        self.laws['fuzzy'] = FuzzyLyapunovLaw(self.vehicle, fuzzy_file=path)

    def switch(self, law: str, now: float) -> None:
        """Make ``law`` active, cross-fading from the current one from ``now``."""
        if law not in LAWS:
            raise ValueError(f'controller = {law!r}: must be one of {", ".join(LAWS)}')
        if law == self.law_name:
            return
        elapsed = now - self._switch_time
        if self._previous_law == law and 0.0 <= elapsed < self.blend_time:
            # Switching back mid-blend: continue from the torque actually applied.
            self._switch_time = now - (1.0 - elapsed / self.blend_time) * self.blend_time
            self._previous_law = self.law_name
        else:
            self._previous_law = self.law_name if self.blend_time > 0.0 else None
            self._switch_time = now
        self.law_name = law
        self._last_lyapunov = None

    def thrust(self, state: AttitudeState) -> float:
        """Return the collective thrust [N] that holds altitude when tilted."""
        weight = self.vehicle.mass * self.vehicle.gravity
        if not self.tilt_compensation:
            return weight
        tilt = math.cos(state.roll) * math.cos(state.pitch)
        return weight / max(tilt, self.min_tilt_cosine)

    def update(self, state: AttitudeState, reference: AttitudeReference) -> ControlOutput:
        """One control update at ``state.time``."""
        law = self.law
        torque = law.torques(state, reference)
        if self._previous_law is not None:
            fraction = (state.time - self._switch_time) / self.blend_time
            if fraction >= 1.0:
                self._previous_law = None
            else:
                fraction = max(fraction, 0.0)
                old = self.laws[self._previous_law].torques(state, reference)
                torque = tuple(o + fraction * (n - o) for o, n in zip(old, torque))
        arm = self.vehicle.arm_length
        inputs = (torque[0] / arm, torque[1] / arm, -torque[2])
        thrust = self.thrust(state)
        mixed = self.mixer.mix(thrust, *inputs)
        values = law.lyapunov(state, reference)
        rates = (0.0, 0.0, 0.0)
        if self._last_lyapunov is not None:
            last_time, last_values = self._last_lyapunov
            elapsed = state.time - last_time
            if elapsed > 0.0:
                rates = tuple((v - w) / elapsed for v, w in zip(values, last_values))
        self._last_lyapunov = (state.time, values)
        return ControlOutput(
            time=state.time, law=self.law_name, thrust=thrust,
            torque=tuple(torque), inputs=inputs,  # type: ignore[arg-type]
            rotor_speeds=mixed.rotor_speeds, voltages=mixed.voltages,
            saturated=mixed.saturated, lyapunov=values,
            lyapunov_rate=rates)  # type: ignore[arg-type]
