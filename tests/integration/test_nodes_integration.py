"""
The nodes as a user runs them: installed executables, separate processes, real DDS.

Every process is started from the colcon install space (install/<pkg>/lib/<pkg>/<exe>) with the
test's own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (the ``ros_env`` fixture);
the test talks to them through a probe node in its own rclpy Context on that domain. Waits are
event-driven (spin until a condition holds, with generous timeouts) and every process is ended
when its test ends (tests/ros_processes.py).

What is shown:
- a setpoint published like ``ros2 topic pub`` (reliable) and like a sensor-data publisher
  (best effort) both reach the controller, and roll converges to it within 2 %; the
  ``setpoint`` CLI exits 0 and the controller follows it;
- two vehicles in /uav1 and /uav2 converge to their own setpoints without interfering;
- switching ``controller`` to fuzzy mid-flight (SetParameters, as ``ros2 param set`` does) is
  accepted, shows in /diagnostics, keeps tracking, and the motor voltages do not jump at the
  switch; invalid values are rejected with a reason and the old ones kept;
- a bad start-up parameter is a one-line error and a non-zero exit, no traceback;
- SIGINT and SIGTERM stop both nodes with exit code 0 and no traceback.
"""

from __future__ import annotations

import math
import re
import signal
from typing import Any, Optional, Sequence

from executor_variants import both_executors, ros_env  # noqa: F401 (fixture override)
import ros_processes
from ros_processes import Probe, RosProcess, sensor_data_qos, topic_pub_qos

launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
ROLL_SETPOINT = 0.35
TOLERANCE = 0.02  # relative: "within 2 %"
SETTLE_LIMIT = 8.0  # s; the in-process closed loop (os4, Lyapunov) settles to 2 % in 5.2 s
# The CLIs publish once, right after their writer has matched the controller's best-effort
# reader; if the controller has not matched the writer yet, the message is dropped and never
# resent, yet the CLI prints "sent" and exits 0 (quad_msgs_util/cli/one_shot_publisher.py).
CLI_LOST = ('the CLI exited 0 and printed "sent", but the controller never got the message: '
            'one-shot publish to a best-effort reader before it matched the writer '
            '(quad_msgs_util.cli.one_shot_publisher.publish_when_matched publishes right '
            'after the writer-side match)')
HOLD = 1.0  # s the attitude must stay in the band to count as converged


def _exe(install_exe: Any, name: str) -> str:
    pkg = 'quad_plant' if name == 'plant_node' else 'quad_control'
    return install_exe(pkg, name)


def _ros_args(namespace: Optional[str], params: Sequence[str]) -> list[str]:
    args = ['--ros-args']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    for param in params:
        args += ['-p', param]
    return args


def start_vehicle(launcher: Any, install_exe: Any, namespace: Optional[str] = None,
                  plant_params: Sequence[str] = (),
                  controller_params: Sequence[str] = ()) -> tuple[RosProcess, RosProcess]:
    """Start controller_node and plant_node (realtime unless told otherwise)."""
    tag = namespace.strip('/') + ' ' if namespace else ''
    controller = launcher.start(f'{tag}controller', [
        _exe(install_exe, 'controller_node'), *_ros_args(namespace, controller_params)])
    plant = launcher.start(f'{tag}plant', [
        _exe(install_exe, 'plant_node'), *_ros_args(namespace, plant_params)])
    return plant, controller


def stamp_ns(message: Any) -> int:
    return message.header.stamp.sec * NS + message.header.stamp.nanosec


def vector_sample(message: Any) -> tuple[int, float, float, float]:
    """(stamp ns, x, y, z) of a Vector3Stamped."""
    v = message.vector
    return stamp_ns(message), v.x, v.y, v.z


class Convergence:
    """
    Watches an attitude stream for one axis settling at a target after a start time.

    Samples are (stamp ns, roll, pitch, yaw); they are examined incrementally, so checking
    after every batch of messages stays cheap.
    """

    def __init__(self, samples: list[tuple[int, float, float, float]], axis: int,
                 target: float, start_ns: int, tolerance: float = TOLERANCE,
                 hold: float = HOLD) -> None:
        self.samples = samples
        self.axis = axis + 1
        self.target = target
        self.start_ns = start_ns
        self.band = tolerance * abs(target)
        self.hold_ns = round(hold * NS)
        self.index = 0
        self.last_outside = start_ns
        self.last_time = start_ns
        self.count = 0

    def _update(self) -> None:
        samples = self.samples
        while self.index < len(samples):
            sample = samples[self.index]
            self.index += 1
            if sample[0] < self.start_ns:
                continue
            self.count += 1
            self.last_time = sample[0]
            if abs(sample[self.axis] - self.target) > self.band:
                self.last_outside = sample[0]

    def converged(self) -> bool:
        """Return True when the axis has been in the band for ``hold`` seconds."""
        self._update()
        return self.count > 0 and self.last_time - self.last_outside >= self.hold_ns

    def settle_time(self) -> float:
        """Seconds from the start to the last sample outside the band."""
        self._update()
        return (self.last_outside - self.start_ns) / NS

    def report(self) -> str:
        self._update()
        tail = ', '.join(f'{(s[0] - self.start_ns) / NS:.3f}s:{s[self.axis]:.4f}'
                         for s in self.samples[-4:])
        return (f'axis {self.axis - 1} target {self.target:.4f} +- {self.band:.4f}: '
                f'{self.count} samples after the start, last outside the band at '
                f'{(self.last_outside - self.start_ns) / NS:.3f} s; last {tail}')


def tail(samples: list[tuple[int, float, float, float]],
         seconds: float) -> list[tuple[int, float, float, float]]:
    """Return the samples of the last ``seconds`` of a stream."""
    first = samples[-1][0] - round(seconds * NS)
    return [s for s in samples if s[0] >= first]


def wait_flying(probe: Probe, attitude: list[Any], diagnostics: dict[str, Any],
                processes: Sequence[RosProcess], controller: str = '/controller',
                count: int = 100) -> None:
    """Wait until the plant publishes and the controller reports updates (loop closed)."""
    def flying() -> bool:
        status = diagnostics.get(controller)
        return (len(attitude) >= count and status is not None
                and int(status.get('updates', '0')) > 0)
    probe.spin_until(flying, 30.0, f'attitude messages and {controller} updates',
                     lambda: '\n'.join(p.describe() for p in processes))


def record_diagnostics(probe: Probe) -> dict[str, Any]:
    """Latest /diagnostics values per node (name before ': '), plus the message."""
    from diagnostic_msgs.msg import DiagnosticArray
    latest: dict[str, Any] = {}

    def on_array(array: Any) -> None:
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            values['message'] = status.message
            latest[status.name.split(':')[0]] = values
    probe.record(DiagnosticArray, '/diagnostics', convert=on_array)
    return latest


def setpoint_message(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> Any:
    from geometry_msgs.msg import Vector3Stamped
    message = Vector3Stamped()
    message.vector.x, message.vector.y, message.vector.z = roll, pitch, yaw
    return message


def _no_traceback(*processes: RosProcess) -> None:
    for process in processes:
        assert 'Traceback' not in process.text(), process.describe()


def converge(probe: Probe, attitude: list[Any], controller: RosProcess, send: Any,
             accepted: str, axis: int, target: float, label: str,
             hint: Any = lambda: '') -> float:
    """Send a setpoint (``send()``), check the controller took it, wait for convergence."""
    mark = controller.mark()
    send()
    line = controller.wait_for_line(accepted, 10.0, start=mark, spin=probe.spin_once,
                                    hint=hint())
    start = log_time_ns(line)  # when the controller took the setpoint (its ROS time)
    watch = Convergence(attitude, axis, target, start)
    probe.spin_until(watch.converged, SETTLE_LIMIT + 10.0, f'{label}: convergence',
                     watch.report)
    settle = watch.settle_time()
    print(f'{label}: axis {axis} settled to {target:.4f} +- 2 % in {settle:.2f} s')
    assert settle <= SETTLE_LIMIT, watch.report()
    return settle


def log_time_ns(line: str) -> int:
    """Return the time stamp of a ROS log line, ``[INFO] [1797063307.749687560] [node]: ...``."""
    match = re.search(r'\[(\d+)\.(\d{9})\]', line)
    assert match, line
    return int(match.group(1)) * NS + int(match.group(2))


def publish_setpoint(probe: Probe, publisher: Any, values: Sequence[float],
                     details: Any = None) -> Any:
    """Return a function that publishes one setpoint with ``publisher`` once matched."""
    return lambda: probe.publish_when_matched(publisher, setpoint_message(*values), 20.0,
                                              details=details)


# -- 1. real time: setpoint with both QoS, and the setpoint CLI --------------------------------
def test_realtime_setpoint_converges(launcher: Any, probe: Probe, install_exe: Any) -> None:
    """
    Realtime plant and controller with their defaults; three setpoints in one flight.

    1. roll 0.35 published like ``ros2 topic pub`` (reliable, volatile, depth 10);
    2. ``setpoint --roll 10 --deg`` (the CLI): exit code 0, roll follows to 10 deg;
    3. roll 0.35 from a sensor-data (best effort) publisher: it reaches the controller too.
    Each converges within 2 % in at most 8 s (in-process: 5.2 s) and pitch, yaw stay ~0.
    """
    from geometry_msgs.msg import Vector3Stamped

    attitude = probe.record(Vector3Stamped, '/attitude', convert=vector_sample)
    diagnostics = record_diagnostics(probe)
    # Publishers exist before the nodes start, so discovery is complete on both sides by the
    # time they publish (a best-effort reader drops data of a writer it has not matched yet).
    reliable = probe.node.create_publisher(Vector3Stamped, '/attitude_setpoint',
                                           topic_pub_qos())
    best_effort = probe.node.create_publisher(Vector3Stamped, '/attitude_setpoint',
                                              sensor_data_qos())
    plant, controller = start_vehicle(launcher, install_exe)
    wait_flying(probe, attitude, diagnostics, (plant, controller))
    accepted_035 = r'setpoint accepted: roll 0\.350000 pitch 0\.000000 yaw 0\.000000'

    converge(probe, attitude, controller,
             publish_setpoint(probe, reliable, (ROLL_SETPOINT, 0.0, 0.0), launcher.describe),
             accepted_035, 0, ROLL_SETPOINT, 'reliable (ros2 topic pub QoS)')

    cli: list[RosProcess] = []

    def run_cli() -> None:
        cli.append(launcher.run('setpoint', [_exe(install_exe, 'setpoint'), '--roll', '10',
                                             '--deg'], timeout=30.0, spin=probe.spin_once))
    converge(probe, attitude, controller, run_cli, r'setpoint accepted: roll 0\.174533', 0,
             math.radians(10.0), 'setpoint CLI --roll 10 --deg',
             hint=lambda: f'{CLI_LOST}\n{cli[0].describe()}')
    assert cli[0].proc.returncode == 0, cli[0].describe()
    assert 'sent roll 0.174533 pitch 0.000000 yaw 0.000000 rad to /attitude_setpoint' \
        in cli[0].stdout, cli[0].describe()

    converge(probe, attitude, controller,
             publish_setpoint(probe, best_effort, (ROLL_SETPOINT, 0.0, 0.0),
                              launcher.describe),
             accepted_035, 0, ROLL_SETPOINT, 'best effort (sensor-data QoS)')

    flight = list(attitude)
    assert max(abs(s[2]) for s in flight) < 0.01, 'pitch moved'
    assert max(abs(s[3]) for s in flight) < 0.01, 'yaw moved'
    _no_traceback(plant, controller, cli[0])
    print(f'{len(attitude)} attitude samples; plant: {len(plant.find("failsafe hover"))} '
          'failsafe entries (stale commands on the loaded machine)')


# -- 2. two vehicles in two namespaces ---------------------------------------------------------
def test_two_vehicles_do_not_interfere(launcher: Any, probe: Probe, install_exe: Any) -> None:
    """/uav1 gets roll 0.3, /uav2 pitch -0.2, at the same time: each follows its own only."""
    from geometry_msgs.msg import Vector3Stamped

    targets = {'/uav1': (0, 0.3), '/uav2': (1, -0.2)}  # namespace: (axis, value)
    attitude = {ns: probe.record(Vector3Stamped, f'{ns}/attitude', convert=vector_sample)
                for ns in targets}
    diagnostics = record_diagnostics(probe)
    vehicles = {ns: start_vehicle(launcher, install_exe, ns) for ns in targets}
    for ns, (plant, controller) in vehicles.items():
        wait_flying(probe, attitude[ns], diagnostics, (plant, controller), f'{ns}/controller')

    # Each vehicle's loop is closed within its namespace: one publisher and one subscriber.
    node = probe.node
    for ns in targets:
        for topic in ('imu', 'motor_command'):
            name = f'{ns}/{topic}'
            assert node.count_publishers(name) == 1 and node.count_subscribers(name) >= 1, name
    for topic in ('/imu', '/motor_command', '/attitude_setpoint', '/attitude'):
        assert node.count_publishers(topic) == 0 and node.count_subscribers(topic) == 0, topic

    publishers = {}
    for ns, (axis, value) in targets.items():
        publishers[ns] = node.create_publisher(Vector3Stamped, f'{ns}/attitude_setpoint',
                                               topic_pub_qos())
    probe.spin_until(lambda: all(p.get_subscription_count() == 1
                                 for p in publishers.values()), 20.0,
                     'both controllers to subscribe their setpoint', launcher.describe)
    probe.spin_for(0.2)
    marks = {ns: vehicles[ns][1].mark() for ns in targets}
    start = probe.now_ns()
    for ns, (axis, value) in targets.items():
        values = [0.0, 0.0, 0.0]
        values[axis] = value
        publishers[ns].publish(setpoint_message(*values))
    for ns, (axis, value) in targets.items():
        vehicles[ns][1].wait_for_line('setpoint accepted', 10.0, start=marks[ns],
                                      spin=probe.spin_once)
    watches = {ns: Convergence(attitude[ns], axis, value, start)
               for ns, (axis, value) in targets.items()}
    probe.spin_until(lambda: all(w.converged() for w in watches.values()),
                     SETTLE_LIMIT + 10.0, 'both vehicles to converge',
                     lambda: '\n'.join(w.report() for w in watches.values()))
    for ns, (axis, value) in targets.items():
        settle = watches[ns].settle_time()
        flight = attitude[ns]
        others = [max(abs(s[1 + a]) for s in flight) for a in range(3) if a != axis]
        print(f'{ns}: axis {axis} settled to {value} +- 2 % in {settle:.2f} s; other axes '
              f'max |angle| {max(others):.2e} rad over {len(flight)} samples')
        assert settle <= SETTLE_LIMIT, watches[ns].report()
        assert max(others) < 0.01, f'{ns}: the other axes moved: {others}'
    for plant, controller in vehicles.values():
        assert len(controller.find('setpoint accepted')) == 1, controller.describe()
        _no_traceback(plant, controller)


# -- 3. switching the law mid-flight -----------------------------------------------------------
def _call(probe: Probe, client: Any, request: Any, timeout: float = 10.0) -> Any:
    probe.spin_until(client.service_is_ready, 20.0, f'service {client.srv_name}')
    future = client.call_async(request)
    probe.spin_until(future.done, timeout, f'a response from {client.srv_name}')
    return future.result()


def set_parameters(probe: Probe, client: Any, **values: Any) -> list[Any]:
    """Send SetParameters as ``ros2 param set`` does; return the results."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    request = SetParameters.Request()
    request.parameters = [Parameter(name, value=value).to_parameter_msg()
                          for name, value in values.items()]
    return list(_call(probe, client, request).results)


def get_parameters(probe: Probe, client: Any, *names: str) -> dict[str, Any]:
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    request = GetParameters.Request()
    request.names = list(names)
    values = _call(probe, client, request).values
    return {name: parameter_value_to_python(v) for name, v in zip(names, values)}


JUMP_BOUND_20MS = 0.2  # V, deviation over the first 20 ms after the switch (see the test)
FUZZY_SWING = 2.0  # V: the fuzzy law alone changes the voltages by <= 1.6 V per command


def hard_switch_jump(at: float = 4.0) -> float:
    """In-process: the voltage step of a switch to fuzzy without cross-fade, ``at`` s in."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.reference import ReferenceGenerator
    from quad_control.measured_state import state_from_imu
    from quad_control.cli.trajectory import build_trajectory, parse_arguments
    from quad_plant.simulation import Simulation
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle

    vehicle = load_vehicle(default_vehicle_file())
    simulation = Simulation(vehicle, 'attitude', 0.001)
    controller = AttitudeController(vehicle, 'lyapunov', blend_time=0.0)
    references = ReferenceGenerator()
    references.set_trajectory(build_trajectory(parse_arguments(
        ['--preset', 'paper', '--duration', '20'])), 0.0)
    previous = None
    for index in range(round(at / 0.002) + 1):
        snapshot = simulation.snapshot()
        state = state_from_imu(snapshot.time_ns, snapshot.orientation,
                               snapshot.angular_velocity)
        if index == round(at / 0.002):
            controller.switch('fuzzy', state.time)
        output = controller.update(state, references.sample(state.time))
        simulation.advance_steps(output.voltages, 2)
        last, previous = previous, output.voltages
    return max(abs(a - b) for a, b in zip(previous, last))


@both_executors
def test_switch_controller_mid_flight(launcher: Any, probe: Probe, install_exe: Any) -> None:
    """
    Follow the paper trajectory with Lyapunov, switch to fuzzy with SetParameters.

    The switch is accepted and shows in /diagnostics; the attitude stays bounded and the
    tracking error shrinks (fuzzy tracks better); the motor voltages do not jump at the switch
    (the controller cross-fades the torques over blend_time = 0.2 s). Invalid values are
    rejected with a reason and the old values are kept.
    """
    from geometry_msgs.msg import Vector3Stamped
    from quad_control.laws.lyapunov import DEFAULT_GAINS
    from quad_control.cli.trajectory import build_trajectory, parse_arguments, trajectory_message
    from rcl_interfaces.srv import GetParameters, SetParameters
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    def command_sample(message: Any) -> tuple[int, tuple[float, ...]]:
        return stamp_ns(message), tuple(message.effort)

    attitude = probe.record(Vector3Stamped, '/attitude', convert=vector_sample)
    reference = probe.record(Vector3Stamped, '/attitude_reference', convert=vector_sample)
    rates = probe.record(Vector3Stamped, '/lyapunov_rate', convert=vector_sample)
    commands = probe.record(JointState, '/motor_command', convert=command_sample)
    diagnostics = record_diagnostics(probe)
    # The message `trajectory --preset paper --duration 20` sends, from a publisher that exists
    # before the controller starts (so no discovery race, see CLI_LOST).
    paper = trajectory_message(build_trajectory(parse_arguments(
        ['--preset', 'paper', '--duration', '20'])))
    trajectory_pub = probe.node.create_publisher(JointTrajectory, '/attitude_trajectory',
                                                 topic_pub_qos())
    plant, controller = start_vehicle(launcher, install_exe)
    setter = probe.node.create_client(SetParameters, '/controller/set_parameters')
    getter = probe.node.create_client(GetParameters, '/controller/get_parameters')
    wait_flying(probe, attitude, diagnostics, (plant, controller))

    mark = controller.mark()
    probe.publish_when_matched(trajectory_pub, paper, 20.0, details=launcher.describe)
    controller.wait_for_line('trajectory accepted: 401 points over 20 s', 10.0, start=mark,
                             spin=probe.spin_once)
    start = probe.now_ns()
    probe.spin_until(lambda: attitude[-1][0] - start >= 4 * NS, 20.0, '4 s of tracking')

    switch_request = probe.now_ns()
    results = set_parameters(probe, setter, controller='fuzzy')
    assert results[0].successful, results[0].reason
    probe.spin_until(lambda: diagnostics['/controller'].get('controller') == 'fuzzy', 5.0,
                     'diagnostics to report the fuzzy law', lambda: str(diagnostics))
    assert diagnostics['/controller']['message'] == 'fuzzy: running'

    rejected = set_parameters(probe, setter, controller='bang_bang')
    assert not rejected[0].successful
    assert all(w in rejected[0].reason for w in ('bang_bang', 'lyapunov', 'fuzzy', 'pid')), \
        rejected[0].reason
    rejected_gain = set_parameters(probe, setter, k1=-1.0)
    assert not rejected_gain[0].successful and rejected_gain[0].reason, rejected_gain[0]
    kept = get_parameters(probe, getter, 'controller', 'k1')
    assert kept == {'controller': 'fuzzy', 'k1': DEFAULT_GAINS[0]}, kept
    print(f'rejected: {rejected[0].reason!r}; {rejected_gain[0].reason!r}; kept {kept}')

    probe.spin_until(lambda: attitude[-1][0] - switch_request >= 4 * NS, 20.0,
                     '4 s of tracking after the switch')
    probe.spin_for(0.1)

    # The switch happens at the first state the controller answers after accepting it; there
    # its dV/dt restarts from (0, 0, 0) (no previous V of the new law). That state may be
    # stamped a little before the request when the controller lags behind the plant, so look
    # from the start of the trajectory on (the only other restart is the first update).
    restarts = [t for t, *v in rates if t > start and v == [0.0, 0.0, 0.0]]
    assert len(restarts) == 1, (
        f'lyapunov_rate restarts at {[(t - switch_request) / NS for t in restarts]} s from '
        'the switch request; expected one')
    switch = restarts[0]
    steps = [(t, max(abs(a - b) for a, b in zip(v, w)))
             for (t, v), (_, w) in zip(commands[1:], commands)]
    near = [t for t, _ in commands if abs(t - switch) < 0.02 * NS]
    assert switch in near, (f'no motor_command at the switch stamp {switch}; commands near: '
                            f'{[(t - switch) / 1e6 for t in near]} ms, {len(commands)} in all')

    def worst(lo: float, hi: float) -> float:
        window = [d for t, d in steps if switch + round(lo * NS) <= t < switch + round(hi * NS)]
        assert window, (f'no motor_command in [{lo}, {hi}) s around the switch; commands from '
                        f'{(commands[0][0] - switch) / NS:.3f} to '
                        f'{(commands[-1][0] - switch) / NS:.3f} s')
        return max(window)
    before = worst(-2.0, 0.0)      # Lyapunov alone: per-command step
    at_switch = worst(0.0, 0.001)  # the first command of the new law vs the last old one
    blend = worst(0.0, 0.2)        # per-command step during the cross-fade
    after = worst(0.2, 3.0)        # fuzzy alone
    # Deviation from the last Lyapunov command over the first 20 ms of state time after the
    # switch (cross-fade fraction <= 0.1 however many commands a stall may have skipped).
    last_old = next(v for t, v in reversed(commands) if t < switch)
    deviation = max(max(abs(a - b) for a, b in zip(v, last_old)) for t, v in commands
                    if switch <= t < switch + round(0.02 * NS))
    hard = hard_switch_jump()
    print(f'motor voltages: step before {before:.4f} V, at the switch {at_switch:.4f} V, '
          f'during the blend {blend:.4f} V, fuzzy alone {after:.4f} V; deviation over the '
          f'first 20 ms {deviation:.4f} V; in-process switch without cross-fade {hard:.3f} V')
    # The cross-fade starts from the old law's torque, so the first command of the new law
    # moves no more than the old law's commands do (measured <= 0.0007 V per command).
    assert at_switch <= max(before, 0.01) + 0.01, (at_switch, before)
    # Over the first 20 ms the fraction is <= 0.1, so the voltages move by <= 0.1 x the law
    # difference (a switch without cross-fade: 1.0-1.7 V in-process, 3-12 s into the
    # trajectory) plus the Lyapunov drift: in-process 0.047-0.081 V. The bound is
    # 0.1 x 1.7 V + 0.03 V, and a switch without cross-fade would exceed it 5-8 times over.
    assert deviation <= JUMP_BOUND_20MS, (deviation, JUMP_BOUND_20MS)
    assert hard > 4 * JUMP_BOUND_20MS, hard
    # Whole cross-fade: no step beyond the full swing of the fuzzy law itself (its bang-bang
    # output moves the voltages by up to 1.6 V per command in-process); measured ~0.7 V.
    assert blend <= FUZZY_SWING, blend

    errors = {}
    by_stamp = {s[0]: s for s in reference}
    for label, lo, hi in (('lyapunov', -3.0, 0.0), ('fuzzy', 1.0, 3.5)):
        window = [(s, by_stamp[s[0]]) for s in attitude
                  if switch + round(lo * NS) <= s[0] < switch + round(hi * NS)
                  and s[0] in by_stamp]
        errors[label] = max(abs(s[1] - r[1]) for s, r in window)
    print(f'max roll tracking error: lyapunov {errors["lyapunov"]:.4f} rad, '
          f'fuzzy {errors["fuzzy"]:.4f} rad')
    flight = [s for s in attitude if s[0] >= start]
    assert max(abs(s[1]) for s in flight) < 0.7, 'roll unbounded'
    assert max(abs(s[2]) for s in flight) < 0.2, 'pitch unbounded'
    assert errors['fuzzy'] < 0.1 and errors['fuzzy'] < errors['lyapunov'], errors
    _no_traceback(plant, controller)


# -- 4. bad start-up parameters ----------------------------------------------------------------
def test_bad_startup_parameter_is_one_line_error(launcher: Any, install_exe: Any) -> None:
    """An invalid value: exit code != 0, one line on stderr naming it and the allowed values."""
    cases = {  # executable: (parameter, words the line must hold)
        'plant_node': ('mode:=flying', ('mode', 'flying', 'attitude', 'free_flight')),
        'controller_node': ('controller:=bang_bang', ('controller', 'bang_bang', 'lyapunov',
                                                      'fuzzy', 'geometric')),
    }
    processes = {name: launcher.start(name, [_exe(install_exe, name), '--ros-args', '-p',
                                             param])
                 for name, (param, _) in cases.items()}
    for name, (param, words) in cases.items():
        process = processes[name]
        code = process.wait(60.0)
        lines = [line for line in process.stderr.splitlines() if line.strip()]
        print(f'{name} -p {param}: exit {code}, stderr {lines}')
        assert code != 0, process.describe()
        assert len(lines) == 1, process.describe()
        assert lines[0].startswith('error: ') and all(w in lines[0] for w in words), \
            process.describe()
        assert 'Traceback' not in process.text(), process.describe()


# -- 5. SIGINT and SIGTERM ---------------------------------------------------------------------
@both_executors
def test_sigint_and_sigterm_stop_cleanly(launcher: Any, probe: Probe, install_exe: Any) -> None:
    """Both nodes, flying (closed loop), stop with exit code 0 and no traceback on either."""
    from geometry_msgs.msg import Vector3Stamped

    signals = {'/int': signal.SIGINT, '/term': signal.SIGTERM}
    attitude = {ns: probe.record(Vector3Stamped, f'{ns}/attitude', convert=vector_sample)
                for ns in signals}
    diagnostics = record_diagnostics(probe)
    vehicles = {ns: start_vehicle(launcher, install_exe, ns) for ns in signals}
    for ns, (plant, controller) in vehicles.items():
        wait_flying(probe, attitude[ns], diagnostics, (plant, controller), f'{ns}/controller',
                    count=20)
    for ns, sig in signals.items():
        for process in vehicles[ns]:
            process.send_signal(sig)
    for ns, sig in signals.items():
        for process in vehicles[ns]:
            code = process.wait(20.0)
            print(f'{process.name}: {signal.Signals(sig).name} -> exit {code}')
            assert code == 0, process.describe()
            assert 'Traceback' not in process.text(), process.describe()
        assert vehicles[ns][0].find(r'plant stopped at t='), vehicles[ns][0].describe()
