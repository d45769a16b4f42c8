"""
The plant node's parameters as one table (no ROS in it).

The node declares every parameter from :data:`PLANT_PARAMETERS` (name, default, range or
allowed values, read-only, meaning) and checks every value with
:func:`quad_msgs_util.parameter_table.check_value` twice: the overrides given at start-up
before anything is declared (so a bad value is a one-line error naming the parameter, never
rclpy's exception text), and each run-time change in the on-set callback (a rejected value
keeps the old one). tests/repository/test_parameter_tables.py checks the README table and
config/plant.yaml against it.
"""

from __future__ import annotations

from quad_msgs_util.parameter_table import (by_name, check_value,  # noqa: F401 - re-exported
                                            ParameterSpec)
from quad_plant.realism.parameters import REALISM_PARAMETERS
from quad_plant.simulation import MODES
from quad_plant.supervisor import FAILSAFES, SOURCE_POLICIES, TIME_MODES
from quad_plant.visualization_parameters import VISUALIZATION_PARAMETERS

PLANT_PARAMETERS = (
    ParameterSpec('vehicle_file', '', 'vehicle YAML; empty = share/quad_msgs_util/config/os4.yaml',
                  read_only=True),
    ParameterSpec('mode', 'attitude', 'attitude (test stand, translation locked) or '
                  'free_flight', read_only=True, choices=MODES),
    ParameterSpec('time_mode', 'realtime', 'realtime (wall-clock timer) or lockstep (waits for '
                  'each command)', read_only=True, choices=TIME_MODES),
    ParameterSpec('physics_step', 0.001, 'RK4 step [s]', True, 1e-4, 1e-2),
    ParameterSpec('publish_rate', 500.0, 'state publish (= control) rate [Hz]; 1/rate must be '
                  'a multiple of physics_step', True, 1.0, 2000.0),
    ParameterSpec('initial_attitude', [0.0, 0.0, 0.0], 'initial roll, pitch, yaw [rad]',
                  read_only=True, length=3),
    ParameterSpec('max_sim_time', 0.0, 'stop stepping at this simulated time [s]; 0 = run '
                  'forever', True, 0.0, 1e6),
    ParameterSpec('exit_when_done', False, 'exit the process when max_sim_time is reached',
                  read_only=True),
    ParameterSpec('min_subscribers', 1, 'lockstep: wait for this many imu subscribers before '
                  'the first step', True, 0, 100),
    ParameterSpec('clock_rate', 100.0, 'lockstep: /clock publish rate in simulated time [Hz] '
                  '(every state at most); each /clock message wakes every use_sim_time node',
                  True, 1.0, 10000.0),
    ParameterSpec('lockstep_timeout', 0.5, 'lockstep: re-publish the state after this wall '
                  'time without an answer, and report the lockstep stalled (WARN) while no '
                  'command has come for longer [s]', False, 0.01, 60.0),
    ParameterSpec('command_timeout', 0.1, 'realtime: no command for longer than this (wall '
                  'time) applies the failsafe; a command whose stamp is further than this from '
                  'the plant clock answers no current state and is ignored [s]',
                  False, 0.001, 60.0),
    ParameterSpec('failsafe', 'hover', 'realtime, stale command: hover (hover voltage on all '
                  'motors, no torque) or off (all motors at voltage_min)', choices=FAILSAFES),
    ParameterSpec('multiple_command_sources', 'warn', 'more than one node sending '
                  'motor_command (ERROR in /diagnostics): warn (apply them all) or refuse '
                  '(refuse every command until one source is left)',
                  choices=SOURCE_POLICIES),
    ParameterSpec('frame_id', 'base_link', 'body frame (FLU)', read_only=True),
    ParameterSpec('world_frame_id', 'odom', 'world frame (ENU)', read_only=True),
    ParameterSpec('disturbance_start', 0.0, 'torque pulse start [s]', True, 0.0, 1e6),
    ParameterSpec('disturbance_duration', 0.0, 'torque pulse duration [s]; 0 = no pulse', True,
                  0.0, 1e6),
    ParameterSpec('disturbance_torque', [0.0, 0.0, 0.0], 'torque pulse, body FLU [N m]',
                  read_only=True, length=3),
    # realism.* (quad_plant.realism.parameters): sensor, power, fault and wind models, all off
    *REALISM_PARAMETERS,
    *VISUALIZATION_PARAMETERS,
)
#: Parameters rclpy declares itself on every node; their overrides are checked all the same.
RCLPY_PARAMETERS = (
    ParameterSpec('use_sim_time', False, 'ROS time from /clock', read_only=False),
    ParameterSpec('start_type_description_service', True, 'type description service',
                  read_only=True),
)
SPECS = by_name(PLANT_PARAMETERS)
CHECKED = by_name(PLANT_PARAMETERS + RCLPY_PARAMETERS)
