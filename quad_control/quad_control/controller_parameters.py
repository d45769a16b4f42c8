"""
The controller node's parameters as one table, and their checks, with no ROS in it.

``controller_node`` declares every parameter from :data:`CONTROLLER_PARAMETERS` (name,
default, range or allowed values, read-only, meaning) and checks values with
:func:`check_value` twice: the overrides given at start-up *before* they are declared with
their descriptors (so a bad value is a one-line error naming the parameter, never rclpy's
exception text parsed back), and every run-time change in the on-set callback. Reasons quote
the value cut to :data:`quad_control.input_guard.MAX_ECHO` characters.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Optional

from quad_control.attitude_controller import LAWS
from quad_control.input_guard import echo, GuardSettings
from quad_control.lyapunov import DEFAULT_GAINS

_GUARD = GuardSettings()


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its default fixes the type; range or choices bound the value."""

    name: str
    default: Any
    description: str
    read_only: bool = False
    low: Optional[float] = None
    high: Optional[float] = None
    choices: tuple[str, ...] = ()

    @property
    def type_name(self) -> str:
        """ROS parameter type name of the default (BOOL, INTEGER, DOUBLE, STRING)."""
        return type_name(self.default)


CONTROLLER_PARAMETERS = (
    ParameterSpec('controller', 'lyapunov', 'control law: ' + ', '.join(LAWS)
                  + '; switchable at run time', choices=LAWS),
    ParameterSpec('k1', DEFAULT_GAINS[0], 'Lyapunov roll damping gain k1', low=1e-6,
                  high=100.0),
    ParameterSpec('k2', DEFAULT_GAINS[1], 'Lyapunov pitch damping gain k2', low=1e-6,
                  high=100.0),
    ParameterSpec('k3', DEFAULT_GAINS[2], 'Lyapunov yaw damping gain k3', low=1e-6,
                  high=100.0),
    ParameterSpec('fuzzy_file', '', 'fuzzy system YAML; empty = '
                  'share/quad_control/config/fuzzy_lyapunov.yaml'),
    ParameterSpec('vehicle_file', '', 'vehicle YAML the controller assumes; empty = '
                  'share/quad_plant/config/os4.yaml', read_only=True),
    ParameterSpec('blend_time', 0.2, 'law switch cross-fade [s]', low=0.0, high=10.0),
    ParameterSpec('tilt_compensation', True, 'scale collective thrust by 1/(cos roll cos '
                  'pitch) to hold altitude'),
    ParameterSpec('max_tilt', _GUARD.max_tilt, 'setpoints with |roll| or |pitch| above this '
                  'are clamped to it, trajectories with such a point are rejected [rad]',
                  low=0.0, high=1.5),
    ParameterSpec('state_timeout', _GUARD.state_timeout, 'no IMU for this long (wall time) = '
                  'stale state: stop commanding [s]', low=0.001, high=60.0),
    ParameterSpec('max_stamp_jump', _GUARD.max_stamp_jump, 'an IMU stamped further than this '
                  'ahead of the controller clock (/clock with use_sim_time) is rejected '
                  '(stamp) [s]', low=0.01, high=86400.0),
    ParameterSpec('max_trajectory_points', _GUARD.max_trajectory_points, 'a trajectory with '
                  'more points is rejected (size) from its length, before it is decoded',
                  low=1, high=1_000_000),
    ParameterSpec('frame_id', 'base_link', 'body frame of published effort', read_only=True),
)
SPECS = {spec.name: spec for spec in CONTROLLER_PARAMETERS}
#: The parameters the input guard applies (GuardSettings fields of the same names).
GUARD_PARAMETERS = ('max_tilt', 'state_timeout', 'max_stamp_jump', 'max_trajectory_points')


def type_name(value: Any) -> str:
    """Return the ROS parameter type name of a Python value."""
    if isinstance(value, bool):
        return 'BOOL'
    if isinstance(value, int):
        return 'INTEGER'
    if isinstance(value, float):
        return 'DOUBLE'
    if isinstance(value, str):
        return 'STRING'
    return 'NOT_SET' if value is None else type(value).__name__.upper()


def check_value(spec: ParameterSpec, value: Any) -> Optional[str]:
    """Return why ``value`` is not allowed for ``spec`` (one line naming it), or None."""
    head = f'parameter {spec.name} = {echo(value)}'
    given, wanted = type_name(value), spec.type_name
    if given != wanted:
        hint = f' (write {value}.0)' if (given, wanted) == ('INTEGER', 'DOUBLE') else ''
        return f'{head}: is {given}, must be {wanted}{hint}'
    if wanted in ('DOUBLE', 'INTEGER'):
        if not math.isfinite(value):
            return f'{head}: must be a finite number'
        if spec.low is not None and spec.high is not None and \
                not spec.low <= value <= spec.high:
            return f'{head}: out of range [{spec.low!r}, {spec.high!r}]'
    if spec.choices and value not in spec.choices:
        return f'{head}: must be one of {", ".join(spec.choices)}'
    return None
