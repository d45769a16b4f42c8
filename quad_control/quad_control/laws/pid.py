"""
Cascaded angle -> rate PID per axis, the structure of the PX4 and ArduPilot rate loops.

Per axis (roll, pitch, yaw), at every update with dt the time since the last one::

    angle loop:  w_sp  = clamp(angle_p * (angle_ref - angle) + rate_ref, +-max_rate)
    rate loop:   e_w   = w_sp - w
                 I    += rate_i * e_w * dt      (frozen while the mixer cuts this axis in the
                                                 direction e_w would push; |I| <= integrator_limit)
                 D     = low-pass(d w / dt)     (derivative on the measurement, first order,
                                                 cut-off derivative_cutoff Hz)
                 tau   = clamp(rate_p * e_w + I - rate_d * D, +-torque_limit)

The yaw angle error is wrapped to [-pi, pi). The reference rates (Euler angle rates)
are used as body-rate feed-forward, exact at small angles. Derivative on the
measurement rather than on the error: a setpoint step gives no derivative kick.
A body-rate reference (``AttitudeReference.body_rates``, from ``rate_setpoint``) skips
the angle loop: it is w_sp itself, clamped to +-max_rate per axis (the rate loop alone,
as in PX4's acro mode).
The anti-windup follows the mixer (``observe_saturation`` with the mixer's per-axis
signs, as PX4 does with its allocator's saturation flags), not the law's own clamp
alone: an integrator keeps integrating toward a torque the motors can give.

The law keeps state (integrators, filtered derivative, last rates and time), reset
when the controller switches to it. The first update after a reset, or one with
dt <= 0 or dt > 0.1 s, neither integrates nor differentiates.

V: PID has no Lyapunov function; ``lyapunov`` returns zeros and ``lyapunov_layout`` is
'none' so that a node says so in its diagnostics instead of publishing a V.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Optional

from quad_control.laws.parameters import (AXES, defaults, gain, ParameterSpec, per_axis,
                                          validated)
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.attitude_math import wrap_angle
from quad_msgs_util.vehicle_parameters import VehicleParameters

#: A gap longer than this between updates restarts the derivative and the integrator.
MAX_STEP = 0.1

_DEFAULTS = {  # angle_p, rate_p, rate_i, rate_d, max_rate, integrator_limit, torque_limit
    'roll': (2.5, 0.06, 0.06, 0.0005, 3.0, 0.05, 0.5),
    'pitch': (2.5, 0.06, 0.06, 0.0005, 3.0, 0.05, 0.5),
    'yaw': (2.0, 0.08, 0.04, 0.0, 2.0, 0.03, 0.15),
}


def _axis_specs(axis: str) -> tuple[ParameterSpec, ...]:
    kp, rp, ri, rd, max_rate, i_limit, t_limit = _DEFAULTS[axis]
    return (
        gain(f'pid.{axis}_angle_p', kp, 0.0, 100.0, '1/s',
             f'{axis} angle loop: rate setpoint per rad of angle error'),
        gain(f'pid.{axis}_rate_p', rp, 0.0, 10.0, 'N m s/rad',
             f'{axis} rate loop proportional gain'),
        gain(f'pid.{axis}_rate_i', ri, 0.0, 100.0, 'N m/rad',
             f'{axis} rate loop integral gain'),
        gain(f'pid.{axis}_rate_d', rd, 0.0, 1.0, 'N m s^2/rad',
             f'{axis} rate loop derivative gain (on the measured rate)'),
        gain(f'pid.{axis}_max_rate', max_rate, 0.01, 50.0, 'rad/s',
             f'{axis} rate setpoint limit'),
        gain(f'pid.{axis}_integrator_limit', i_limit, 0.0, 10.0, 'N m',
             f'{axis} integrator clamp'),
        gain(f'pid.{axis}_torque_limit', t_limit, 1e-6, 10.0, 'N m',
             f'{axis} output torque limit'),
    )


PARAMETERS = tuple(spec for axis in AXES for spec in _axis_specs(axis)) + (
    gain('pid.derivative_cutoff', 20.0, 0.1, 1000.0, 'Hz',
         'cut-off of the first-order low-pass on the rate derivative'),
)


class PidLaw:
    """Cascaded angle P -> rate PID per axis, with mixer-tied anti-windup."""

    name = 'pid'
    lyapunov_layout = 'none'
    #: body-rate setpoints (rate_setpoint) go straight to the rate loop
    supports_body_rates = True
    PARAMETERS = PARAMETERS

    def __init__(self, vehicle: VehicleParameters,
                 parameters: Optional[Mapping[str, Any]] = None) -> None:
        self.vehicle = vehicle
        self.parameters = validated(PARAMETERS, defaults(PARAMETERS), parameters or {})
        self._apply()
        self.reset()

    def set_parameters(self, updates: Mapping[str, Any]) -> None:
        """Change gains (all validated first); the integrators are clamped to new limits."""
        self.parameters = validated(PARAMETERS, self.parameters, updates)
        self._apply()
        self.integrators = [max(-limit, min(limit, i))
                            for i, limit in zip(self.integrators, self.integrator_limit)]

    def _apply(self) -> None:
        values = self.parameters
        self.angle_p = per_axis(values, 'pid', 'angle_p')
        self.rate_p = per_axis(values, 'pid', 'rate_p')
        self.rate_i = per_axis(values, 'pid', 'rate_i')
        self.rate_d = per_axis(values, 'pid', 'rate_d')
        self.max_rate = per_axis(values, 'pid', 'max_rate')
        self.integrator_limit = per_axis(values, 'pid', 'integrator_limit')
        self.torque_limit = per_axis(values, 'pid', 'torque_limit')
        self.filter_time_constant = 1.0 / (2.0 * math.pi * values['pid.derivative_cutoff'])

    def reset(self) -> None:
        """Forget integrators, derivative filter and the last sample."""
        self.integrators = [0.0, 0.0, 0.0]
        self.derivatives = [0.0, 0.0, 0.0]
        self.saturation = (0, 0, 0)
        self._last_time: Optional[float] = None
        self._last_rates = (0.0, 0.0, 0.0)
        self._last_torques = (0.0, 0.0, 0.0)

    def observe_saturation(self, signs: tuple[int, int, int]) -> None:
        """Per-axis mixer saturation of the last command: +1 cut short, -1 cut from below."""
        self.saturation = signs

    def rate_setpoints(self, state: AttitudeState,
                       reference: AttitudeReference) -> tuple[float, float, float]:
        """Angle loop: the body-rate setpoints [rad/s] (a body-rate reference's, clamped)."""
        if reference.body_rates is not None:
            return tuple(max(-limit, min(limit, w))  # type: ignore[return-value]
                         for w, limit in zip(reference.body_rates, self.max_rate))
        errors = (reference.roll - state.roll, reference.pitch - state.pitch,
                  wrap_angle(reference.yaw - state.yaw))
        return tuple(max(-limit, min(limit, kp * e + ff))  # type: ignore[return-value]
                     for kp, e, ff, limit in zip(self.angle_p, errors, reference.rates,
                                                 self.max_rate))

    def torques(self, state: AttitudeState,
                reference: AttitudeReference) -> tuple[float, float, float]:
        """Body torques [N m]; advances the integrators and the derivative filter."""
        if self._last_time is not None and state.time == self._last_time:
            return self._last_torques  # a second call for the same sample changes nothing
        rates = state.rates
        dt = None if self._last_time is None else state.time - self._last_time
        fresh = dt is not None and 0.0 < dt <= MAX_STEP
        setpoints = self.rate_setpoints(state, reference)
        out = []
        for axis in range(3):
            error = setpoints[axis] - rates[axis]
            if fresh:
                push = 1 if error > 0.0 else -1 if error < 0.0 else 0
                if push == 0 or push != self.saturation[axis]:
                    limit = self.integrator_limit[axis]
                    value = self.integrators[axis] + self.rate_i[axis] * error * dt
                    self.integrators[axis] = max(-limit, min(limit, value))
                raw = (rates[axis] - self._last_rates[axis]) / dt
                alpha = dt / (dt + self.filter_time_constant)
                self.derivatives[axis] += alpha * (raw - self.derivatives[axis])
            else:
                self.derivatives[axis] = 0.0
            torque = (self.rate_p[axis] * error + self.integrators[axis]
                      - self.rate_d[axis] * self.derivatives[axis])
            limit = self.torque_limit[axis]
            out.append(max(-limit, min(limit, torque)))
        self._last_time = state.time
        self._last_rates = rates
        self._last_torques = tuple(out)  # type: ignore[assignment]
        return self._last_torques

    def lyapunov(self, state: AttitudeState,
                 reference: AttitudeReference) -> tuple[float, float, float]:
        """PID has no Lyapunov function: zeros, with ``lyapunov_layout`` = 'none'."""
        return 0.0, 0.0, 0.0
