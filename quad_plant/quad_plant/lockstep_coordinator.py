r"""
Many lockstep vehicles on one ``/clock``: the coordinator node around quad_plant.lockstep_barrier.

Each vehicle is a lockstep plant and a controller in a namespace of its own, started with two
remappings and nothing else changed::

    plant_node      --ros-args -r __ns:=/v0 -r /clock:=plant_clock -p time_mode:=lockstep \\
                    -p min_subscribers:=2
    controller_node --ros-args -r __ns:=/v0 -r motor_command:=pending_motor_command \\
                    -p use_sim_time:=true
    lockstep_coordinator --ros-args -p "vehicles:=[v0, v1, v2, v3]"

The plant's own ``/clock`` goes to ``<ns>/plant_clock`` (nobody needs it); the controller's
commands go to ``<ns>/pending_motor_command``, where this node takes them raw (only the stamp
is read, at a fixed offset of the CDR bytes) and hands them to the barrier; what the barrier
releases is published unchanged on ``<ns>/motor_command``, after the one ``/clock`` (the
common simulated time, which only moves forward). Each vehicle steps exactly as it would alone:
its plant and controller see the same messages in the same order, only later.

* Start: the coordinator subscribes to every vehicle's ``imu`` once every plant and every
  controller is in the graph, so plants started with ``min_subscribers:=2`` (the controller
  and the coordinator) take their first step together, and none re-publishes its first state
  while the others start. That subscription is dropped at the vehicle's first answer.
* The graph is watched four times a second: a vehicle whose plant (no publisher of ``imu`` or
  no subscriber of ``motor_command``) or controller (no publisher on ``pending_motor_command``)
  is gone leaves the barrier and the others go on (a plant that exits at ``max_sim_time``
  leaves so); one that comes back joins again. Until every vehicle is there, the log says
  which one is missing and why, every 5 s.
* /diagnostics once a second: the barrier's status (stalled WARN naming the vehicles awaited,
  counters per answer outcome), stamped with the common simulated time.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from quad_msgs_util.cdr_bytes import read_stamped_header
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.conversions import stamp_nanoseconds, time_from_nanoseconds
from quad_msgs_util.ros.node_runtime import run_node, stops_quietly, ThrottledWarnings
from quad_msgs_util.ros.parameter_declaration import as_given, declare_checked
from quad_msgs_util.ros.serialized_input import MalformedMessage, read_raw
from quad_plant.lockstep_barrier import LockstepBarrier, Release, vehicle_names
from quad_plant.lockstep_parameters import (check_value, COORDINATOR_PARAMETERS, SPECS)
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import Imu, JointState

GRAPH_PERIOD = 0.25  # s (wall) between two looks at the graph
WATCHDOG_PERIOD = 0.05  # s (wall) between two stall checks
WAITING_PERIOD = 5.0  # s (wall) between two 'waiting for vehicles' lines
LOG_THROTTLE = 2.0  # s between two log lines of one kind of bad input
NS = 1_000_000_000

USAGE = """usage: lockstep_coordinator [--ros-args -p "vehicles:=[v0, v1, ...]" ...]

Runs the lockstep plants of several vehicles on one /clock (quad_plant.lockstep_coordinator).
Start each vehicle's plant with -r /clock:=plant_clock -p time_mode:=lockstep
-p min_subscribers:=2 and its controller with -r motor_command:=pending_motor_command
-p use_sim_time:=true, each in its namespace (-r __ns:=/v0).

parameters:
"""


def command_stamp(data: bytes) -> int:
    """Return the header stamp [ns] of a serialized JointState (classic CDR); CdrError else."""
    _, sec, nanosec, _ = read_stamped_header(data)
    return sec * NS + nanosec


def checked_vehicles(value: Any) -> list[str]:
    """Check the ``vehicles`` override: a string array of valid namespaces, each once."""
    if hasattr(value, '__len__') and not isinstance(value, str) and not len(value):
        value = []  # an empty array has no element type: say what is missing instead
    else:
        value = as_given(SPECS['vehicles'])(value)
    return list(vehicle_names(value))


class LockstepCoordinator(Node):
    """The barrier between N vehicles' controllers and plants, and the one /clock."""

    def __init__(self, **node_options: Any) -> None:
        """Check and declare the parameters, make the per-vehicle topics; options go to Node."""
        super().__init__('lockstep_coordinator',
                         automatically_declare_parameters_from_overrides=True, **node_options)
        checks = {name: as_given(spec) for name, spec in SPECS.items()}
        checks['vehicles'] = checked_vehicles
        declare_checked(self, COORDINATOR_PARAMETERS, checks)
        get = self.get_parameter
        self.names = vehicle_names(get('vehicles').value)
        pending = get('pending_topic').value
        self.barrier = LockstepBarrier(self.names, get('stall_timeout').value, time.monotonic(),
                                       round(NS / get('clock_rate').value),
                                       round(get('max_sim_time').value * NS))
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        qos = topics.state_qos()
        self.clock_pub = self.create_publisher(ClockMessage, topics.CLOCK, qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        self.command_pubs = {}
        self.answer_subs = {}
        for name in self.names:
            self.command_pubs[name] = self.create_publisher(
                JointState, f'{name}/{topics.MOTOR_COMMAND}', qos)
            self.answer_subs[name] = self.create_subscription(
                JointState, f'{name}/{pending}', self._answer_callback(name),
                topics.command_qos(), raw=True)
        self.gate_subs: dict[str, Any] = {}
        self.present = dict.fromkeys(self.names, False)  # plant and controller in the graph
        self.gate_opened = False
        self.malformed = 0
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.started_wall = time.monotonic()
        self.last_waiting_line = self.started_wall
        self.create_timer(WATCHDOG_PERIOD, self._watchdog, clock=self.steady)
        self.create_timer(GRAPH_PERIOD, self._watch_graph, clock=self.steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.get_logger().info(
            f'lockstep of {len(self.names)} vehicles: {", ".join(self.names[:8])}'
            f'{" ..." if len(self.names) > 8 else ""}; commands from <ns>/{pending}, '
            f'/clock at most {get("clock_rate").value:g} Hz of simulated time')

    # -- parameters -------------------------------------------------------------------
    def _check_parameters(self, parameters: list) -> SetParametersResult:
        """Check run-time changes (rclpy has checked type, range, read-only before)."""
        for parameter in parameters:
            spec = SPECS.get(parameter.name)
            reason = check_value(spec, parameter.value) if spec else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list) -> None:
        """Apply accepted run-time changes."""
        for parameter in parameters:
            if parameter.name == 'stall_timeout':
                self.barrier.stall_timeout = parameter.value
            elif parameter.name == 'clock_rate':
                self.barrier.clock_period_ns = round(NS / parameter.value)

    # -- answers ----------------------------------------------------------------------
    def _answer_callback(self, vehicle: str) -> Callable[[bytes], None]:
        """Return the raw subscription callback of ``vehicle``'s pending commands."""
        def on_answer(data: bytes) -> None:
            self._on_answer(vehicle, data)
        return on_answer

    @stops_quietly
    def _on_answer(self, vehicle: str, data: bytes) -> None:
        """Read the stamp of a command, give it to the barrier, do what it releases."""
        try:
            reading = read_raw(data, command_stamp, JointState)
        except MalformedMessage as error:
            self.malformed += 1
            self.warnings.warn('malformed', f'{vehicle}: dropped a command: {error}')
            return
        # Not classic CDR (rclpy read it): the plant reads it the same way, so it goes on as is.
        stamp = reading if isinstance(reading, int) else stamp_nanoseconds(reading.header.stamp)
        self._apply(self.barrier.answer(vehicle, stamp, data, time.monotonic()))
        gate = self.gate_subs.pop(vehicle, None)
        if gate is not None:  # the plant has started: the start gate has done its job
            self.destroy_subscription(gate)

    def _apply(self, release: Release) -> None:
        """Publish the common time, then send the released commands on to their plants."""
        if release.clock_ns is not None:
            self.clock_pub.publish(ClockMessage(clock=time_from_nanoseconds(release.clock_ns)))
        for forward in release.forwards:
            self.command_pubs[forward.vehicle].publish(forward.payload)
        if self.barrier.has_news:
            self._report()

    def _report(self) -> None:
        """Log what the barrier queued; publish /diagnostics at once on a warning."""
        warned = False
        for event in self.barrier.take_events():
            if event.level == 'warning':
                self.get_logger().warning(event.text)
                warned = True
            else:
                self.get_logger().info(event.text)
        if warned:
            self._publish_diagnostics()

    # -- watchdog and graph -----------------------------------------------------------
    @stops_quietly
    def _watchdog(self) -> None:
        """Update the stall warning."""
        self.barrier.watchdog(time.monotonic())
        if self.barrier.has_news:
            self._report()

    def _presence(self, name: str) -> tuple[bool, bool]:
        """
        Return (plant there, controller there) of vehicle ``name``, from the graph.

        The plant is there when it publishes ``imu`` and its command subscription has matched
        ours (a recorder of motor_command is no plant, and a command sent before the match
        would be lost); the controller, when its publisher has matched our subscription.
        """
        return (self.command_pubs[name].get_subscription_count() > 0
                and self.count_publishers(f'{name}/{topics.IMU}') > 0,
                self.answer_subs[name].get_publisher_count() > 0)

    @stops_quietly
    def _watch_graph(self) -> None:
        """Open the start gate when everyone is there; let vehicles leave and join."""
        now = time.monotonic()
        missing = []
        for name in self.names:
            plant, controller = self._presence(name)
            there = plant and controller
            if there and not self.present[name]:
                self.present[name] = True
                self.barrier.join(name, now)  # nothing to do unless it had left
            elif not there and self.present[name] and self.gate_opened:
                self.present[name] = False
                what = ' and '.join(w for w, ok in (('its plant', plant),
                                                    ('its controller', controller)) if not ok)
                self._apply(self.barrier.leave(name, f'{what} gone', now))
            if not there and not self.gate_opened:
                why = [w for w, ok in ((f'no plant on {name}/{topics.IMU} and '
                                        f'{name}/{topics.MOTOR_COMMAND}', plant),
                                       (f'no controller on {self.answer_subs[name].topic_name}',
                                        controller)) if not ok]
                missing.append(f'{name} ({", ".join(why)})')
        if not self.gate_opened:
            if not missing:
                self._open_gate()
            elif now - self.last_waiting_line >= WAITING_PERIOD:
                self.last_waiting_line = now
                self.get_logger().info(f'waiting for {len(missing)} of {len(self.names)} '
                                       f'vehicles: {"; ".join(missing[:8])}')
        if self.barrier.has_news:
            self._report()

    def _open_gate(self) -> None:
        """Subscribe to every imu: plants waiting for a second subscriber start now."""
        self.gate_opened = True
        for name in self.names:
            self.gate_subs[name] = self.create_subscription(
                Imu, f'{name}/{topics.IMU}', lambda _data: None, topics.input_qos(), raw=True)
        self.get_logger().info(f'every vehicle is there ({len(self.names)}): lockstep starts')

    # -- diagnostics ------------------------------------------------------------------
    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish the barrier's status on /diagnostics, stamped with the common time."""
        level, message, values = self.barrier.status()
        values['malformed_commands'] = str(self.malformed)
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: lockstep',
                                  hardware_id='lockstep', message=message,
                                  level=bytes([level]))
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = time_from_nanoseconds(self.barrier.clock_ns or 0)
        self.diagnostics_pub.publish(array)

    def summary(self) -> str:
        """One line for the log at shutdown."""
        counters = self.barrier.counters
        clock = self.barrier.clock_ns
        outcomes = ', '.join(f'{n} {k}' for k, n in counters.outcomes.items()
                             if n and k not in ('held', 'released'))
        return (f'lockstep coordinator stopped at t='
                f'{clock * 1e-9 if clock is not None else 0.0:.3f} s: {counters.releases} '
                f'steps, {counters.commands_forwarded} commands forwarded, '
                f'{counters.stall_entries} stalls, {counters.vehicles_left} vehicles left'
                + (f'; answers {outcomes}' if outcomes else ''))


def usage() -> str:
    """Return the --help text: how to start the vehicles, and the parameters."""
    lines = [f'  {spec.name} (default {spec.default!r}): {spec.description}'
             for spec in COORDINATOR_PARAMETERS]
    return USAGE + '\n'.join(lines)


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_plant lockstep_coordinator``."""
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if '--help' in own or '-h' in own:
        print(usage())
        return 0
    return run_node(LockstepCoordinator, args, farewell=LockstepCoordinator.summary)


if __name__ == '__main__':
    raise SystemExit(main())
