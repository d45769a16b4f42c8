"""
The attitude controller: a law, thrust feed-forward and the mixer.

Laws, selected by the ``controller`` name the nodes and scenario files use:
``lyapunov`` and ``fuzzy`` (the paper's), ``pid`` (cascaded angle -> rate PID),
``lqr`` (LQR at hover) and ``geometric`` (Lee et al. 2010 on SO(3)); see
docs/CONTROLLERS.md. Switching the law cross-fades the body torques of the old and
new law over ``blend_time`` seconds, so the motor commands do not jump.

The collective thrust is the hover feed-forward (weight, over the tilt cosine with
``tilt_compensation``) unless the reference carries a thrust setpoint
(``AttitudeReference.thrust``, from ``thrust_setpoint``), which is applied as given: an
outer loop's thrust already holds what it wants. Body-rate references
(``AttitudeReference.body_rates``) are tracked by the laws of :data:`BODY_RATE_LAWS`; the
others take none (the node refuses them, and ends rate tracking when it switches to one).

The gains of pid, lqr and geometric are named by their parameter tables
(``quad_control.laws.*.PARAMETERS``, e.g. ``pid.roll_rate_p``); :func:`parameter_specs`
lists them all for a node to declare, :meth:`AttitudeController.set_law_parameters`
applies them (validated first, all or nothing).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Optional, Sequence, Union

from quad_control.laws.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.laws.geometric import GeometricLaw
from quad_control.laws.lqr import LqrLaw
from quad_control.laws.lyapunov import DEFAULT_GAINS, LyapunovLaw
from quad_control.laws.parameters import ParameterSpec, validated
from quad_control.laws.pid import PidLaw
from quad_control.measured_state import AttitudeState
from quad_control.mixer import Mixer
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import VehicleParameters

LAWS = ('lyapunov', 'fuzzy', 'pid', 'lqr', 'geometric')
Law = Union[LyapunovLaw, FuzzyLyapunovLaw, PidLaw, LqrLaw, GeometricLaw]
#: Laws that track body-rate setpoints (their ``supports_body_rates``): pid's rate loop alone,
#: geometric's angular velocity loop alone. The paper's two and LQR are built on the attitude
#: error and take none.
BODY_RATE_LAWS = ('pid', 'geometric')
#: Laws whose gains come from a parameter table (name prefix = law name).
TABLE_LAWS = {'pid': PidLaw, 'lqr': LqrLaw, 'geometric': GeometricLaw}
#: What ``ControlOutput.lyapunov`` holds, per ``lyapunov_layout``.
LYAPUNOV_LAYOUTS = {
    'per_axis': 'x, y, z = the roll, pitch, yaw terms of V; their sum is V',
    'total': 'x = V (not split by axis), y = z = 0',
    'none': 'the law has no Lyapunov function; x = y = z = 0',
}


def parameter_specs() -> tuple[ParameterSpec, ...]:
    """Every table parameter of every law (full ROS names), in law order."""
    return tuple(spec for law in TABLE_LAWS.values() for spec in law.PARAMETERS)


def split_law_parameters(values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Group ``{'pid.roll_rate_p': ..}`` by law; a name of no law's table is a ValueError."""
    grouped: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        prefix = name.split('.', 1)[0]
        if prefix not in TABLE_LAWS or '.' not in name:
            raise ValueError(f'{name}: not a law parameter; names start with '
                             f'{", ".join(p + "." for p in TABLE_LAWS)}')
        grouped.setdefault(prefix, {})[name] = value
    return grouped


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
    #: how to read ``lyapunov``: a key of LYAPUNOV_LAYOUTS ('none' for pid)
    lyapunov_layout: str = 'per_axis'
    #: per body axis: +1 the mixer gave less torque than asked, -1 more, 0 all of it
    axis_saturation: tuple[int, int, int] = (0, 0, 0)


class AttitudeController:
    """Computes motor voltages from the attitude state and the reference."""

    def __init__(self, vehicle: VehicleParameters, law: str = 'lyapunov',
                 gains: Sequence[float] = DEFAULT_GAINS,
                 fuzzy_file: Optional[str] = None, blend_time: float = 0.2,
                 tilt_compensation: bool = True, max_tilt_compensation: float = 1.2,
                 law_parameters: Optional[Mapping[str, Any]] = None) -> None:
        if law not in LAWS:
            raise ValueError(f'controller = {law!r}: must be one of {", ".join(LAWS)}')
        if not (math.isfinite(blend_time) and blend_time >= 0.0):
            raise ValueError(f'blend_time = {blend_time}: must be >= 0')
        grouped = split_law_parameters(law_parameters or {})
        self.vehicle = vehicle
        self.mixer = Mixer(vehicle)
        self.laws: dict[str, Law] = {
            'lyapunov': LyapunovLaw(vehicle, gains),
            'fuzzy': FuzzyLyapunovLaw(vehicle, fuzzy_file=fuzzy_file),
        }
        for name, kind in TABLE_LAWS.items():
            self.laws[name] = kind(vehicle, grouped.get(name))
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

    def set_law_parameters(self, values: Mapping[str, Any]) -> None:
        """
        Apply table parameters by full name (``pid.roll_rate_p``), for any law.

        Every value is validated before any is applied: on a ValueError nothing changed.
        LQR recomputes its gains; PID clamps its integrators to new limits.
        """
        grouped = split_law_parameters(values)
        for name, updates in grouped.items():
            validated(TABLE_LAWS[name].PARAMETERS, self.laws[name].parameters,  # type: ignore
                      updates)
        for name, updates in grouped.items():
            self.laws[name].set_parameters(updates)  # type: ignore[union-attr]

    def law_parameters(self) -> dict[str, Any]:
        """Return the current table parameters of every law, by full name."""
        return {key: value for name in TABLE_LAWS
                for key, value in self.laws[name].parameters.items()}  # type: ignore

    def set_fuzzy_file(self, path: str) -> None:
        """Load another fuzzy data file (raises and keeps the old one on error)."""
        self.laws['fuzzy'] = FuzzyLyapunovLaw(self.vehicle, fuzzy_file=path)

    def reset_transients(self) -> None:
        """
        End a cross-fade in progress and forget the last V (the next dV/dt reads 0).

        For a node: a blend time set to 0 mid-fade (``update`` divides by it while fading),
        and an update whose output was not finite (one bad V must not poison the next dV/dt).
        """
        self._previous_law = None
        self._last_lyapunov = None

    def switch(self, law: str, now: float) -> None:
        """Make ``law`` active, cross-fading from the current one from ``now``."""
        if law not in LAWS:
            raise ValueError(f'controller = {law!r}: must be one of {", ".join(LAWS)}')
        if law == self.law_name:
            return
        elapsed = now - self._switch_time
        if self._previous_law == law and 0.0 <= elapsed < self.blend_time:
            # Switching back mid-blend: continue from the torque actually applied. The law
            # was evaluated all along while fading out, so a stateful one keeps its state.
            self._switch_time = now - (1.0 - elapsed / self.blend_time) * self.blend_time
            self._previous_law = self.law_name
        else:
            self.laws[law].reset()  # a stateful law (PID) starts afresh
            self._previous_law = self.law_name if self.blend_time > 0.0 else None
            self._switch_time = now
        self.law_name = law
        self._last_lyapunov = None

    @property
    def max_thrust(self) -> float:
        """Return the collective thrust [N] of the four rotors at full speed."""
        return 4.0 * self.mixer.b * self.mixer.max_speed ** 2

    def supports_body_rates(self, law: Optional[str] = None) -> bool:
        """Return whether ``law`` (default: the active one) tracks body-rate references."""
        return bool(getattr(self.laws[law or self.law_name], 'supports_body_rates', False))

    def thrust(self, state: AttitudeState) -> float:
        """Return the collective thrust [N] that holds altitude when tilted (feed-forward)."""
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
        thrust = self.thrust(state) if reference.thrust is None else reference.thrust
        mixed = self.mixer.mix(thrust, *inputs)
        u1, u2, u3 = mixed.axis_saturation
        axis_saturation = (u1, u2, -u3)  # tau_z = -U3
        if isinstance(law, PidLaw):
            law.observe_saturation(axis_saturation)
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
            lyapunov_rate=rates,  # type: ignore[arg-type]
            lyapunov_layout=law.lyapunov_layout,
            axis_saturation=axis_saturation)  # type: ignore[arg-type]
