"""
The controller node's parameters as one table (no ROS in it).

``controller_node`` declares every parameter from :data:`CONTROLLER_PARAMETERS` (name,
default, range or allowed values, read-only, meaning) and checks values with
:func:`quad_msgs_util.parameter_table.check_value` twice: the overrides given at start-up
*before* they are declared with their descriptors (so a bad value is a one-line error naming
the parameter, never rclpy's exception text parsed back), and every run-time change in the
on-set callback. The table laws' gains (``pid.*``, ...) have their own tables in
quad_control.laws. tests/repository/test_parameter_tables.py checks the README table and
config/controller.yaml against it.
"""

from __future__ import annotations

from quad_control.attitude_controller import LAWS
from quad_control.input_guard import GuardSettings
from quad_control.laws.lyapunov import DEFAULT_GAINS
from quad_msgs_util.interface import AUTO_PREFIX
from quad_msgs_util.parameter_table import (by_name, check_value,  # noqa: F401 - re-exported
                                            ParameterSpec)

_GUARD = GuardSettings()


CONTROLLER_PARAMETERS = (
    ParameterSpec('controller', 'lyapunov', 'control law: ' + ', '.join(LAWS)
                  + '; switchable at run time', choices=LAWS),
    ParameterSpec('k1', DEFAULT_GAINS[0], 'Lyapunov roll damping gain k1', minimum=1e-6,
                  maximum=100.0),
    ParameterSpec('k2', DEFAULT_GAINS[1], 'Lyapunov pitch damping gain k2', minimum=1e-6,
                  maximum=100.0),
    ParameterSpec('k3', DEFAULT_GAINS[2], 'Lyapunov yaw damping gain k3', minimum=1e-6,
                  maximum=100.0),
    ParameterSpec('fuzzy_file', '', 'fuzzy system YAML; empty = '
                  'share/quad_control/config/fuzzy_lyapunov.yaml'),
    ParameterSpec('vehicle_file', '', 'vehicle YAML the controller assumes; empty = '
                  'share/quad_msgs_util/config/os4.yaml', read_only=True),
    ParameterSpec('blend_time', 0.2, 'law switch cross-fade [s]', minimum=0.0, maximum=10.0),
    ParameterSpec('tilt_compensation', True, 'scale collective thrust by 1/(cos roll cos '
                  'pitch) to hold altitude'),
    ParameterSpec('max_tilt', _GUARD.max_tilt, 'setpoints with |roll| or |pitch| above this '
                  'are clamped to it, trajectories with such a point are rejected [rad]',
                  minimum=0.0, maximum=1.5),
    ParameterSpec('state_timeout', _GUARD.state_timeout, 'no IMU for this long (wall time) = '
                  'stale state: stop commanding [s]', minimum=0.001, maximum=60.0),
    ParameterSpec('max_stamp_jump', _GUARD.max_stamp_jump, 'an IMU stamped further than this '
                  'ahead of the controller clock (/clock with use_sim_time) is rejected '
                  '(stamp) [s]', minimum=0.01, maximum=86400.0),
    ParameterSpec('max_trajectory_points', _GUARD.max_trajectory_points, 'a trajectory with '
                  'more points is rejected (size) from its length, before it is decoded',
                  minimum=1, maximum=1_000_000),
    ParameterSpec('thrust_timeout', 0.5, 'a thrust_setpoint is applied for this long after it '
                  "came (states' time: /clock with use_sim_time), then the hover feed-forward "
                  'is back [s]', minimum=0.01, maximum=60.0),
    ParameterSpec('rate_timeout', 0.5, 'a rate_setpoint is tracked for this long after it came '
                  "(states' time), then the vehicle is levelled at its heading [s]",
                  minimum=0.01, maximum=60.0),
    ParameterSpec('max_rate_setpoint', _GUARD.max_rate_setpoint, 'a rate_setpoint with an axis '
                  'beyond this is rejected (limit) [rad/s]', minimum=0.01, maximum=100.0),
    ParameterSpec('frame_id', 'base_link', 'body frame of published effort', read_only=True),
    ParameterSpec('frame_prefix', AUTO_PREFIX, 'TF prefix of the body frame of the reference '
                  'marker (<prefix><frame_id>), the rule of the plant: auto = the node namespace '
                  '+ / (none in the root namespace), empty = none, else this text (+ / if it has '
                  'none)',
                  read_only=True),
)
SPECS = by_name(CONTROLLER_PARAMETERS)
#: The parameters the input guard applies (GuardSettings fields of the same names).
GUARD_PARAMETERS = ('max_tilt', 'state_timeout', 'max_stamp_jump', 'max_trajectory_points',
                    'max_rate_setpoint')
#: The timeouts of the streamed setpoints (quad_control.reference.ReferenceGenerator).
STREAM_TIMEOUTS = {'thrust_timeout': 'thrust', 'rate_timeout': 'rates'}
