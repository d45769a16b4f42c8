"""
ROS 2 node around the simulation (quad_plant.simulation), supervised by quad_plant.supervisor.

Publishes what the vehicle's sensors would measure and applies the motor voltages it
is commanded. Two time modes:

* ``realtime``: a wall-clock timer advances the physics; the last command is held
  (zero-order hold) and a failsafe takes over when commands go stale.
* ``lockstep``: the plant owns simulated time. It publishes the state stamped
  with simulated time (and ``/clock``), then waits for the command that answers
  that stamp before stepping, so a run is deterministic and as fast as the
  controller answers. A watchdog re-publishes the state when no answer comes.

This node is an adapter: it declares the parameters (from
:data:`quad_plant.plant_parameters.PLANT_PARAMETERS`, every start-up value checked before
anything is declared), decodes the motor commands, asks the supervisor what to do, steps the
simulation and publishes. Every decision (failsafe, lockstep handshake and stall, command
validation and clamping, commands that answer no current state, more than one command source,
the counters) is the supervisor's and is unit-tested without ROS
(quad_plant/test/test_plant_supervisor.py);
tests/integration/test_plant_node.py checks this adapter.

* /diagnostics: published every second and at once on a transition (failsafe, lockstep stall,
  command sources); stamped in the time base of the states (simulated time in lockstep, so a
  lockstep bag has one time base); ``states_published`` counts the imu messages sent.
* Command sources: the distinct publishers of ``motor_command`` are counted four times a second
  (graph query, one per publisher gid), and each command's publication sequence number tells
  whether more than one of them sends; then it is ERROR (``multiple_command_sources``: ``warn``
  applies them all, ``refuse`` refuses every command until one is left).
* Run-time parameter changes are checked in the on-set callback (a rejected value keeps the old
  one) and applied in the post-set callback.
* Realism (``realism.*`` parameters, quad_plant.realism, all off by default): the imu carries the
  measured state (noise, bias, estimated orientation, REP-145 covariances) and leaves the plant
  ``realism.imu.delay`` later, stamped with its measurement time; in lockstep the plant awaits
  the answer to that stamp and holds it until the next sample leaves the delay line
  (docs/REALISM.md). ``battery`` (sensor_msgs/BatteryState) at 10 Hz of simulated time; fault
  starts and ends are logged and put in /diagnostics at once (``last_fault_event``; WARN while
  a fault is active).
"""

from __future__ import annotations

import time
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from quad_msgs_util.attitude_math import rotation_matrix
from quad_msgs_util.parameter_table import resolving_file
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.cdr_codec import decode_joint_state, ImuEncoder, JointStateEncoder
from quad_msgs_util.ros.conversions import (stamp_nanoseconds, time_from_nanoseconds,
                                            vector3_stamped)
from quad_msgs_util.ros.node_runtime import run_node, stops_quietly, ThrottledWarnings
from quad_msgs_util.ros.parameter_declaration import as_given, declare_checked
from quad_msgs_util.ros.serialized_input import MalformedMessage, read_raw
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle, VehicleFileError
from quad_plant.disturbance import DisturbanceSchedule, TorquePulse
from quad_plant.plant_parameters import (check_value, CHECKED, PLANT_PARAMETERS,
                                         REALISM_PARAMETERS, SPECS)
from quad_plant.plant_visualization import PlantVisualization, VisualizationOptions
from quad_plant.realism import RealismConfigError
from quad_plant.realism.battery import BatteryStateFields
from quad_plant.realism.parameters import realism_from_parameters
from quad_plant.simulation import PlantState, Simulation
from quad_plant.supervisor import (cap_text, CommandDecision, PlantSupervisor,
                                   SupervisorSettings)
from quad_plant.vehicle_frames import frame_prefix
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import BatteryState, Imu, JointState

LOG_THROTTLE = 2.0  # s between two log lines about the same kind of bad input
SOURCES_PERIOD = 0.25  # s (wall) between two counts of the motor_command publishers
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's node name of an endpoint whose node is unknown
BATTERY_TOPIC = 'battery'
#: Run-time parameters the supervisor reads.
SUPERVISOR_PARAMETERS = ('command_timeout', 'lockstep_timeout', 'failsafe',
                         'multiple_command_sources')


class PlantNode(Node):
    """The simulated quadrotor."""

    def __init__(self, **node_options: Any) -> None:
        """Check and declare the parameters, build the simulation; options go to Node."""
        # Overrides are declared as given (no descriptor, so nothing can fail), read, checked
        # against the table, and only then declared with their descriptors.
        super().__init__('plant', automatically_declare_parameters_from_overrides=True,
                         **node_options)
        self._declare_checked()
        get = self.get_parameter
        self.time_mode = get('time_mode').value
        mode = get('mode').value
        vehicle_file = get('vehicle_file').value or default_vehicle_file()
        self.vehicle = load_vehicle(vehicle_file)
        try:
            realism = realism_from_parameters({spec.name: get(spec.name).value
                                               for spec in REALISM_PARAMETERS})
            self.sim = Simulation(self.vehicle, mode, get('physics_step').value,
                                  initial_attitude=list(get('initial_attitude').value),
                                  realism=realism, imu_rate=get('publish_rate').value)
        except RealismConfigError as error:
            raise ValueError(f'parameter {error}') from None
        self.realism = self.sim.realism
        #: The imu goes through the realism pipeline (noise, estimate, delay): the plant
        #: publishes the measured states as they leave the delay line (take_due_states).
        self.measured = self.sim.sensor_delay_line
        self.awaited_state: Optional[PlantState] = None
        period = 1.0 / get('publish_rate').value
        self.steps_per_period = self.sim.steps_for(round(period / self.sim.physics_step)
                                                   * self.sim.physics_step)
        if abs(self.steps_per_period * self.sim.physics_step - period) > 1e-9:
            raise ValueError(f'parameter publish_rate = {get("publish_rate").value}: 1/rate '
                             f'must be a multiple of physics_step {self.sim.physics_step}')
        if get('disturbance_duration').value > 0.0:
            self.sim.disturbances = DisturbanceSchedule([TorquePulse(
                get('disturbance_start').value, get('disturbance_duration').value,
                tuple(get('disturbance_torque').value))])
        self.lockstep = self.time_mode == 'lockstep'
        self.max_sim_time_ns = round(get('max_sim_time').value * 1e9)
        self.clock_period_ns = round(1e9 / get('clock_rate').value)
        self.next_clock_ns = 0
        self.next_progress_ns = self.max_sim_time_ns // 10
        self.exit_when_done = get('exit_when_done').value
        self.min_subscribers = get('min_subscribers').value
        # TF, robot model, joint states, pose and markers (quad_plant.plant_visualization).
        # Frames carry the vehicle's prefix (namespace /v0 -> v0/base_link), and so do the
        # imu/attitude/odom headers, so that every message names a frame of the TF tree.
        # A bad frame_prefix is a one-line ValueError (exit 2, like any bad parameter).
        self.visualization = PlantVisualization(
            self, self.vehicle, mode, frame_prefix(get('frame_prefix').value,
                                                   self.get_namespace()),
            VisualizationOptions.from_parameters(get))
        self.frame_id = self.visualization.frames.body
        self.world_frame_id = self.visualization.frames.world
        self.hardware_id = cap_text(self.vehicle.name, 64)
        self.supervisor = PlantSupervisor(
            self.time_mode, topics.ROTOR_NAMES, self.vehicle.motor.voltage_min,
            self.vehicle.motor.voltage_max, self.sim.hover_voltage,
            SupervisorSettings(**{name: get(name).value for name in SUPERVISOR_PARAMETERS}),
            time.monotonic())
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        qos = topics.state_qos()
        self.imu_pub = self.create_publisher(Imu, topics.IMU, qos)
        self.attitude_pub = self.create_publisher(Vector3Stamped, topics.ATTITUDE, qos)
        self.rotor_pub = self.create_publisher(JointState, topics.ROTOR_SPEEDS, qos)
        self.odom_pub = (self.create_publisher(Odometry, topics.ODOM, qos)
                         if self.sim.free_flight else None)
        self.clock_pub = (self.create_publisher(ClockMessage, topics.CLOCK, qos)
                          if self.lockstep else None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        self.battery_pub = (self.create_publisher(BatteryState, BATTERY_TOPIC, qos)
                            if self.realism is not None and self.realism.battery is not None
                            else None)
        # Taken raw and read by quad_msgs_util.ros.cdr_codec, like the imu it sends.
        self.command_sub = self.create_subscription(
            JointState, topics.MOTOR_COMMAND, self._on_command_with_info, topics.command_qos(),
            raw=True)
        self.imu_encoder = ImuEncoder(self.frame_id, self.realism.imu_variances
                                      if self.realism is not None else (0.0, 0.0, 0.0))
        self.rotor_encoder = JointStateEncoder(topics.ROTOR_NAMES)

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.states_published = 0
        self.warnings = ThrottledWarnings(self, LOG_THROTTLE)
        self.done = False
        if self.lockstep:
            self.watchdog = self.create_timer(0.01, self._lockstep_watchdog, clock=self.steady)
        else:
            self.realtime_origin: Optional[float] = None
            self.create_timer(period, self._realtime_tick)
        self.create_timer(SOURCES_PERIOD, self._count_command_sources, clock=self.steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.steady)
        self.get_logger().info(
            f'vehicle {self.hardware_id} ({cap_text(vehicle_file, 200)}), mode {mode}, '
            f'{self.time_mode}, physics {self.sim.physics_step * 1e3:g} ms, publish '
            f'{1.0 / period:g} Hz, hover {self.vehicle.hover_rotor_speed:.1f} rad/s at '
            f'{self.sim.hover_voltage:.3f} V'
            + (f'; realism: {self.realism.status(0)["realism"]} (seed {realism.seed})'
               if self.realism is not None else ''))
        if self.realism is not None and realism.wind.enabled and not self.realism.aerodynamic:
            self.get_logger().warning('realism.wind.enabled but every realism.drag coefficient '
                                      'is 0: the wind exerts no force and no torque')

    # -- parameters -------------------------------------------------------------------
    def _declare_checked(self) -> None:
        """
        Check every override against the table, then declare the table's parameters.

        Checked strictly, and rclpy's own parameters (``use_sim_time``,
        ``start_type_description_service``) with them (CHECKED).
        """
        checks = {name: as_given(spec) for name, spec in CHECKED.items()}
        checks['vehicle_file'] = resolving_file('vehicle_file', checks['vehicle_file'],
                                                default_vehicle_file)
        if not self.has_parameter('vehicle_file'):
            self.declare_parameter('vehicle_file', '')  # so that the default is resolved too
        declare_checked(self, PLANT_PARAMETERS, checks)

    def _check_parameters(self, parameters: list) -> SetParametersResult:
        """Check run-time changes (rclpy has checked type, range, read-only before)."""
        for parameter in parameters:
            spec = SPECS.get(parameter.name)
            reason = check_value(spec, parameter.value) if spec else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list) -> None:
        """Apply accepted run-time changes to the supervision."""
        for parameter in parameters:
            if parameter.name in SUPERVISOR_PARAMETERS:
                setattr(self.supervisor.settings, parameter.name, parameter.value)
                self.supervisor.diagnostics_due = True
        self._report()

    # -- publishing -------------------------------------------------------------------
    def _publish_state(self, stamp_ns: int, snapshot: Optional[PlantState] = None) -> None:
        """
        Publish every sensor topic with one stamp; imu first, since the controller answers it.

        attitude, rotor_speeds and odom are built only while someone subscribes to them
        (lazy publishing): at 500 Hz that saves a third of the plant's publishing cost when
        nothing records or plots them. imu and /clock are always published. ``snapshot`` is
        the state to publish (a measured state of the realism pipeline), else the present one.
        """
        if snapshot is None:
            snapshot = self.sim.snapshot()
        self.imu_pub.publish(self.imu_encoder.encode(
            stamp_ns, snapshot.orientation, snapshot.angular_velocity, snapshot.specific_force))
        self.states_published += 1
        stamp = time_from_nanoseconds(stamp_ns)
        if self.clock_pub is not None and self.sim.time_ns >= self.next_clock_ns:
            # Simulated time now: with an imu delay the states are stamped earlier than it.
            self.clock_pub.publish(ClockMessage(clock=time_from_nanoseconds(self.sim.time_ns)))
            self.next_clock_ns = self.sim.time_ns + self.clock_period_ns
        if self.attitude_pub.get_subscription_count():
            self.attitude_pub.publish(vector3_stamped(
                stamp, self.frame_id, (snapshot.roll, snapshot.pitch, snapshot.yaw)))
        if self.rotor_pub.get_subscription_count():
            self.rotor_pub.publish(self.rotor_encoder.encode(stamp_ns, snapshot.rotor_speeds,
                                                             snapshot.voltages))
        if self.odom_pub is not None and self.odom_pub.get_subscription_count():
            self.odom_pub.publish(self._odometry(stamp, snapshot))
        # The true vehicle (with realism, `snapshot` is the measured, delayed state). It runs
        # for every state published: it integrates the rotor angles.
        if self.realism is None:
            self.visualization.publish(stamp_ns, snapshot)
        else:
            self.visualization.publish(self.sim.time_ns if self.lockstep else stamp_ns,
                                       self.sim.snapshot())

    def _odometry(self, stamp, snapshot) -> Odometry:  # noqa: ANN001 - Time, PlantState
        """Pose in the world frame (ENU), twist in the body frame (FLU, REP-105)."""
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.world_frame_id
        odom.child_frame_id = self.frame_id
        pose = odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = snapshot.position
        o = pose.orientation
        o.x, o.y, o.z, o.w = snapshot.orientation
        rot = rotation_matrix(snapshot.roll, snapshot.pitch, snapshot.yaw)
        vx, vy, vz = snapshot.velocity
        body = [rot[0][i] * vx + rot[1][i] * vy + rot[2][i] * vz for i in range(3)]
        twist = odom.twist.twist
        twist.linear.x, twist.linear.y, twist.linear.z = body
        twist.angular.x, twist.angular.y, twist.angular.z = snapshot.angular_velocity
        return odom

    def _publish_measured(self, clock_ns: Optional[int] = None) -> Optional[PlantState]:
        """
        Publish the measured states that left the delay line; return the last one (or None).

        Lockstep stamps them with their measurement time; realtime (``clock_ns`` given) with
        the ROS time less their age in simulated time.
        """
        last = None
        for state in self.sim.take_due_states():
            stamp = state.time_ns if clock_ns is None else clock_ns - (self.sim.time_ns
                                                                       - state.time_ns)
            self._publish_state(stamp, state)
            last = state
        return last

    def _after_advance(self) -> None:
        """Realism reports after each advance: fault starts and ends, the battery topic."""
        realism = self.realism
        if realism is None:
            return
        for event in realism.take_fault_events(self.sim.steps):
            self.get_logger().warning(event.message)
            self.supervisor.diagnostics_due = True
        fields = realism.battery_due(self.sim.time_ns)  # every 0.1 s of simulated time
        if fields is not None and self.battery_pub is not None:
            self.battery_pub.publish(battery_state_message(
                fields, time_from_nanoseconds(self.sim.time_ns) if self.lockstep
                else self.get_clock().now().to_msg(), self.frame_id))
        if self.supervisor.diagnostics_due:
            self._publish_diagnostics()

    def _finished(self) -> bool:
        """Tell whether max_sim_time is reached; stop the plant (and the process if asked)."""
        if self.max_sim_time_ns and self.sim.time_ns >= self.next_progress_ns:
            self.get_logger().info(f'sim time {self.sim.time:.3f} s of '
                                   f'{self.max_sim_time_ns * 1e-9:g} s')
            self.next_progress_ns += self.max_sim_time_ns // 10
        if self.max_sim_time_ns and self.sim.time_ns >= self.max_sim_time_ns:
            if not self.done:
                self.done = True
                self.supervisor.finish()
                self.get_logger().info(f'reached max_sim_time {self.sim.time:g} s after '
                                       f'{self.supervisor.commands_received} commands')
                if self.exit_when_done:
                    raise SystemExit(0)
            return True
        return False

    def _report(self) -> None:
        """Log what the supervisor queued; publish /diagnostics at once on a transition."""
        supervisor = self.supervisor
        for event in supervisor.take_events():
            if event.kind:
                self.warnings.warn(event.kind, event.text)
            elif event.level == 'error':
                self.get_logger().error(event.text)
            elif event.level == 'warning':
                self.get_logger().warning(event.text)
            else:
                self.get_logger().info(event.text)
        if supervisor.diagnostics_due:
            self._publish_diagnostics()

    # -- lockstep ---------------------------------------------------------------------
    def _lockstep_publish(self, again: bool = False) -> None:
        """
        Publish the current state and wait for its answer (``again``: the awaited one again).

        With the realism imu the state is the measured one that leaves the delay line now,
        awaited by its measurement stamp; before the first one is out (the first
        ``realism.imu.delay``) the plant holds the hover voltages without waiting.
        """
        if not self.measured:
            self.supervisor.state_published(time.monotonic(), self.sim.time_ns)
            self._publish_state(self.sim.time_ns)
            return
        if again and self.awaited_state is not None:
            self.supervisor.state_published(time.monotonic(), self.awaited_state.time_ns)
            self._publish_state(self.awaited_state.time_ns, self.awaited_state)
            return
        states = self.sim.take_due_states()
        while not states:
            self.sim.advance_steps((self.sim.hover_voltage,) * 4, self.sim.steps_to_next_state())
            self._after_advance()
            states = self.sim.take_due_states()
        self.awaited_state = states[-1]
        self.supervisor.state_published(time.monotonic(), self.awaited_state.time_ns)
        for state in states:
            self._publish_state(state.time_ns, state)

    @stops_quietly
    def _lockstep_watchdog(self) -> None:
        """Start when subscribers are there; re-publish a state nobody answered."""
        if self.done:
            return
        if not self.supervisor.started:
            if self.imu_pub.get_subscription_count() >= self.min_subscribers:
                self.supervisor.start(time.monotonic())
                self._lockstep_publish()
            return
        republish = self.supervisor.lockstep_watchdog(time.monotonic(), self.sim.time)
        self._report()
        if republish:
            self._lockstep_publish(again=True)

    # -- realtime ---------------------------------------------------------------------
    @stops_quietly
    def _realtime_tick(self) -> None:
        """Catch simulated time up with the wall clock and publish."""
        if self._finished():
            return
        now = time.monotonic()
        if self.realtime_origin is None:
            self.realtime_origin = now
        due = int((now - self.realtime_origin) / self.sim.physics_step) - self.sim.steps
        voltages = self.supervisor.realtime_voltages(now)
        self._report()
        if due > 0:
            self.sim.advance_steps(voltages, min(due, 10 * self.steps_per_period))
            self._after_advance()
        if self.measured:
            self._publish_measured(self.get_clock().now().nanoseconds)
        else:
            self._publish_state(self.get_clock().now().nanoseconds)

    # -- commands ---------------------------------------------------------------------
    @stops_quietly
    def _on_command_with_info(self, data: bytes, info: dict) -> None:
        """Note the writer's sequence number (tells sources apart), then take the command."""
        self.supervisor.note_publication(info.get('publication_sequence_number'))
        self._on_command_raw(data)

    @stops_quietly
    def _on_command_raw(self, data: bytes) -> None:
        """Read a serialized JointState directly (see ros.cdr_codec) and apply it."""
        try:
            reading = read_raw(data, decode_joint_state, JointState)
        except MalformedMessage as error:
            self.supervisor.reject_malformed(str(error))
            self._report()
            return
        if isinstance(reading, JointState):
            self._on_command(reading)
        else:
            self._take_command(reading.stamp_ns, reading.name, reading.effort)

    @stops_quietly
    def _on_command(self, message: JointState) -> None:
        """Take a motor command message (see :meth:`_take_command`)."""
        self._take_command(stamp_nanoseconds(message.header.stamp), message.name,
                           message.effort)

    def _take_command(self, stamp_ns: int, names: Any, efforts: Any) -> CommandDecision:
        """Ask the supervisor about a command; in lockstep, step when it says so."""
        clock_ns = self.sim.time_ns if self.lockstep else self.get_clock().now().nanoseconds
        decision = self.supervisor.on_command(time.monotonic(), clock_ns, stamp_ns, names,
                                              efforts, self.sim.time)
        if self.supervisor.has_news:
            self._report()
        if decision.step:
            self.sim.advance_steps(decision.voltages, self.sim.steps_to_next_state()
                                   if self.measured else self.steps_per_period)
            self._after_advance()
            if not self._finished():
                self._lockstep_publish()
            elif self.measured:
                self._publish_measured()
            else:
                self._publish_state(self.sim.time_ns)
        return decision

    # -- command sources --------------------------------------------------------------
    @stops_quietly
    def _count_command_sources(self) -> None:
        """Count the distinct publishers of motor_command (one per gid) and their nodes."""
        sources = {}
        for info in self.get_publishers_info_by_topic(self.command_sub.topic_name):
            namespace = info.node_namespace.rstrip('/')
            name = f'{namespace}/{info.node_name}'
            if UNKNOWN_NODE in name:  # discovered, its node not yet: rmw's placeholders
                name = '(node not known yet)'
            sources[bytes(info.endpoint_gid)] = name
        self.supervisor.observe_sources(sorted(sources.values()))
        self._report()

    # -- diagnostics ------------------------------------------------------------------
    @stops_quietly
    def _publish_diagnostics(self) -> None:
        """Publish status, counters and faults on /diagnostics, stamped like the states."""
        self.supervisor.diagnostics_due = False
        report = self.supervisor.status(time.monotonic(), self.sim.time)
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: plant'
        status.hardware_id = self.hardware_id
        status.level = bytes([report.level])
        status.message = report.message
        values = dict(report.values)
        values['states_published'] = str(self.states_published)
        if self.realism is not None:
            values.update(self.realism.status(self.sim.steps))
            active = self.realism.active_faults(self.sim.steps)
            if active and report.level == 0:
                status.level = bytes([1])  # WARN while an injected fault is active
                status.message = cap_text(f'{report.message}; motor fault: {"; ".join(active)}')
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        # One time base per bag: lockstep states are stamped in simulated time, so is this.
        array.header.stamp = (time_from_nanoseconds(self.sim.time_ns) if self.lockstep
                              else self.get_clock().now().to_msg())
        array.status = [status]
        self.diagnostics_pub.publish(array)

    def summary(self) -> str:
        """One line for the log at shutdown."""
        return self.supervisor.summary(self.sim.time)


def battery_state_message(fields: BatteryStateFields, stamp: Any,
                          frame_id: str) -> BatteryState:
    """Return the realism battery's state as sensor_msgs/BatteryState (in-process bags too)."""
    message = BatteryState()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    for name in ('voltage', 'temperature', 'current', 'charge', 'capacity', 'design_capacity',
                 'percentage', 'power_supply_status', 'power_supply_health',
                 'power_supply_technology', 'present', 'location', 'serial_number'):
        setattr(message, name, getattr(fields, name))
    message.cell_voltage = list(fields.cell_voltage)
    message.cell_temperature = list(fields.cell_temperature)
    return message


def make_plant(**node_options: Any) -> PlantNode:
    """Build the node; an invalid parameter (value, type, range, file) is a one-line error."""
    try:
        return PlantNode(**node_options)
    except VehicleFileError as error:
        raise ValueError(f'parameter vehicle_file: {error}') from None


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_plant plant_node``."""
    return run_node(make_plant, args, farewell=PlantNode.summary)


if __name__ == '__main__':
    raise SystemExit(main())
