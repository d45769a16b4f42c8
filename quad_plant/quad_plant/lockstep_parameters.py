"""
The lockstep coordinator's parameters as one table (no ROS in it).

``ros2 run quad_plant lockstep_coordinator`` declares every parameter of
:data:`COORDINATOR_PARAMETERS` with its descriptor; each start-up override is checked before
anything is declared (a bad value is a one-line error naming it, exit code 2), each run-time
change in the on-set callback. ``vehicles`` is checked further by
:func:`quad_plant.lockstep_barrier.vehicle_names`.
"""

from __future__ import annotations

from quad_msgs_util.parameter_table import (by_name, check_value,  # noqa: F401 - re-exported
                                            ParameterSpec)

#: Where each vehicle's controller publishes its commands (its motor_command, remapped).
PENDING_TOPIC = 'pending_motor_command'
#: Where each vehicle's plant publishes its own /clock (remapped away, nobody reads it).
PLANT_CLOCK_TOPIC = 'plant_clock'

COORDINATOR_PARAMETERS = (
    ParameterSpec('vehicles', ['v0'], "the vehicles' namespaces (relative to the "
                  "coordinator's, or absolute); each runs a lockstep plant and a controller "
                  f'whose motor_command is remapped to {PENDING_TOPIC}', read_only=True),
    ParameterSpec('pending_topic', PENDING_TOPIC, 'topic, in each vehicle namespace, where its '
                  "controller's commands come in", read_only=True),
    ParameterSpec('clock_rate', 100.0, '/clock publish rate in simulated time [Hz] (every '
                  'common step at most); each /clock message wakes every use_sim_time node',
                  True, 1.0, 10000.0),
    ParameterSpec('max_sim_time', 0.0, 'the simulated time the plants stop at (their '
                  'max_sim_time) [s]: from there on no stall is reported; 0 = they run on',
                  True, 0.0, 1e6),
    ParameterSpec('stall_timeout', 0.5, 'report the lockstep stalled (WARN, naming the '
                  'vehicles that have not answered) after this wall time without a step [s]',
                  False, 0.01, 60.0),
)
SPECS = by_name(COORDINATOR_PARAMETERS)
