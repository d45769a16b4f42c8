"""
The plant node's parameters as one table, and their checks, with no ROS in it.

The node declares every parameter from :data:`PLANT_PARAMETERS` (name, default, range or
allowed values, read-only, meaning) and checks every value with :func:`check_value` twice:
the overrides given at start-up before anything is declared (so a bad value is a one-line
error naming the parameter, never rclpy's exception text), and each run-time change in the
on-set callback (a rejected value keeps the old one). Reasons quote the value capped, never
a file's contents.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Optional

from quad_plant.simulation import MODES
from quad_plant.supervisor import FAILSAFES, MAX_QUOTED, SOURCE_POLICIES, TIME_MODES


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
    length: Optional[int] = None  # arrays: exact number of entries

    @property
    def type_name(self) -> str:
        """ROS parameter type name of the default (BOOL, INTEGER, DOUBLE, STRING, ...)."""
        return _type_name(self.default)


PLANT_PARAMETERS = (
    ParameterSpec('vehicle_file', '', 'vehicle YAML; empty = share/quad_plant/config/os4.yaml',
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
)
#: Parameters rclpy declares itself on every node; their overrides are checked all the same.
RCLPY_PARAMETERS = (
    ParameterSpec('use_sim_time', False, 'ROS time from /clock', read_only=False),
    ParameterSpec('start_type_description_service', True, 'type description service',
                  read_only=True),
)
SPECS = {spec.name: spec for spec in PLANT_PARAMETERS}
CHECKED = {spec.name: spec for spec in PLANT_PARAMETERS + RCLPY_PARAMETERS}


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return 'BOOL'
    if isinstance(value, int):
        return 'INTEGER'
    if isinstance(value, float):
        return 'DOUBLE'
    if isinstance(value, str):
        return 'STRING'
    if isinstance(value, bytes):
        return 'BYTE_ARRAY'
    if isinstance(value, (list, tuple)) or hasattr(value, 'typecode'):
        items = list(value)
        if not items:
            return 'ARRAY'
        kinds = {_type_name(v) for v in items}
        return f'{kinds.pop()}_ARRAY' if len(kinds) == 1 else 'MIXED_ARRAY'
    return 'NOT_SET' if value is None else type(value).__name__


def _shown(value: Any) -> str:
    if hasattr(value, 'typecode'):  # array.array from rclpy
        value = list(value)
    text = repr(value)
    return text if len(text) <= MAX_QUOTED else f'{text[:MAX_QUOTED]}...'


def check_value(spec: ParameterSpec, value: Any) -> Optional[str]:
    """Return why ``value`` is not allowed for ``spec`` (one line naming it), or None."""
    head = f'parameter {spec.name} = {_shown(value)}'
    given, wanted = _type_name(value), spec.type_name
    if given != wanted:
        hint = f' (write {value}.0)' if (given, wanted) == ('INTEGER', 'DOUBLE') else ''
        return f'{head}: is {given}, must be {wanted}{hint}'
    if wanted in ('DOUBLE', 'INTEGER'):
        if not math.isfinite(value):
            return f'{head}: must be a finite number'
        if spec.low is not None and not spec.low <= value <= spec.high:
            return f'{head}: out of range [{spec.low}, {spec.high}]'
    if spec.choices and value not in spec.choices:
        return f'{head}: must be one of {", ".join(spec.choices)}'
    if spec.length is not None:
        items = list(value)
        if len(items) != spec.length or not all(math.isfinite(v) for v in items):
            return f'{head}: must be {spec.length} finite numbers'
    return None
