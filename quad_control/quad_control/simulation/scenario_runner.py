"""
Run a scenario with the real nodes as separate processes over DDS, and record it.

The runner starts the recorder, the controller and the plant the way a user would
(installed executables, ROS parameters on the command line), sends the setpoint
or trajectory over its topic, shows progress from ``/clock``, stops everything
with SIGINT and returns the bag. It never interprets the physics itself.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import time
from typing import Callable, Optional, Sequence

from quad_control.simulation.scenario import Scenario
from quad_msgs_util.cli.managed_process import ManagedProcess
from quad_msgs_util.interface import ATTITUDE_MODE_TOPICS, TOPICS
from quad_plant.realism.parameters import realism_parameters

#: Topics every scenario bag holds: all of an attitude-mode run (the interface table's).
RECORDED_TOPICS = ATTITUDE_MODE_TOPICS
#: Of those, the controller's: the plant waits for imu subscribers only, so the runner starts it
#: once the recorder records these (a quiet machine flew a lockstep run in 0.45 s, before the
#: recorder had discovered motor_command: a bag without commands).
CONTROLLER_TOPICS = tuple(spec.name for spec in TOPICS
                          if spec.publisher == 'controller' and spec.name in RECORDED_TOPICS)

#: The plant logs "sim time T s of D s" at every tenth of a bounded run.
PROGRESS = re.compile(r'sim time ([0-9.]+) s of')


class RunnerError(RuntimeError):
    """A process of the run failed or did not come up; the message says which and why."""


def executable(package: str, name: str) -> str:
    """Path of an installed executable: <prefix>/lib/<package>/<name>, as ros2 run finds it."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = get_package_prefix(package)
    except (PackageNotFoundError, OSError) as error:
        raise RunnerError(f'package {package} not found on AMENT_PREFIX_PATH ({error}); '
                          'source install/setup.bash (or tools/env.sh)') from None
    path = os.path.join(prefix, 'lib', package, name)
    if not os.access(path, os.X_OK):
        raise RunnerError(f'{path}: not an executable; build the workspace with colcon')
    return path


def ros_environment() -> dict[str, str]:
    """Return the environment for the children: loopback-only discovery, a fixed domain."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _parameter_args(parameters: dict[str, object], prefix: str = '') -> list[str]:
    """
    ``--ros-args -p name:=value ...`` with values written so their type is unambiguous.

    ``prefix`` (``plant:``) gives each to one node of a composed process.
    """
    args = ['--ros-args']
    for name, value in parameters.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(value)
        elif isinstance(value, (list, tuple)):
            text = '[' + ', '.join(repr(float(v)) for v in value) + ']'
        elif isinstance(value, str) and value[:1] in '[{':
            text = json.dumps(value)  # YAML flow text (realism.faults): a string, not a list
        else:
            text = str(value)
        args += ['-p', f'{prefix}{name}:={text}']
    return args


def plant_parameters(scenario: Scenario, lockstep: bool) -> dict[str, object]:
    """ROS parameters of the plant for a scenario."""
    parameters: dict[str, object] = {
        'vehicle_file': scenario.vehicle_file, 'mode': scenario.mode,
        'time_mode': 'lockstep' if lockstep else 'realtime',
        'physics_step': scenario.physics_step, 'publish_rate': scenario.control_rate,
        'initial_attitude': list(scenario.initial_attitude),
        'max_sim_time': scenario.duration, 'exit_when_done': True,
        'min_subscribers': 2,
    }
    if scenario.realism.active:  # realism.* (quad_plant.realism.parameters)
        parameters.update(realism_parameters(scenario.realism))
    if scenario.disturbance is not None:
        parameters.update({'disturbance_start': scenario.disturbance.start,
                           'disturbance_duration': scenario.disturbance.duration,
                           'disturbance_torque': list(scenario.disturbance.torque)})
    return parameters


def controller_parameters(scenario: Scenario, lockstep: bool) -> dict[str, object]:
    """ROS parameters of the controller for a scenario."""
    parameters: dict[str, object] = {
        'controller': scenario.controller, 'vehicle_file': scenario.controller_vehicle_file,
        'k1': scenario.gains[0], 'k2': scenario.gains[1], 'k3': scenario.gains[2],
        'use_sim_time': lockstep,
    }
    if scenario.fuzzy_file:
        parameters['fuzzy_file'] = scenario.fuzzy_file
    # Law table parameters (pid.*, lqr.*, geometric.*), by the names the node declares.
    parameters.update(scenario.law_parameters)
    return parameters


class ScenarioRun:
    """
    One run of a scenario over DDS into ``outdir`` (bag/ and logs/).

    The recorder, the controller and the plant are three processes; with ``composed`` the
    controller and the plant are one ``attitude_sim`` process (the recorder still records
    them over DDS). Its plant then waits for a third imu subscriber, a gate the runner opens
    once the controller has taken the reference.
    """

    def __init__(self, scenario: Scenario, outdir: str, lockstep: Optional[bool] = None,
                 progress: Optional[Callable[[float, float], None]] = None,
                 composed: bool = False) -> None:
        self.scenario = scenario
        self.composed = composed
        self.outdir = outdir
        self.lockstep = scenario.time_mode == 'lockstep' if lockstep is None else lockstep
        self.progress = progress
        self.bag_path = os.path.join(outdir, 'bag')
        self.log_dir = os.path.join(outdir, 'logs')
        self.env = ros_environment()
        self.processes: list[ManagedProcess] = []

    def _start(self, name: str, command: Sequence[str]) -> ManagedProcess:
        """Start a child (in our session: see ManagedProcess) with output in logs/<name>.log."""
        managed = ManagedProcess(name, command, self.env, own_session=False,
                                 log_path=os.path.join(self.log_dir, f'{name}.log'))
        self.processes.append(managed)
        return managed

    def _wait_for_text(self, managed: ManagedProcess, text: str, timeout: float) -> None:
        """Wait until the child printed ``text``; fail if it exits or times out."""
        if managed.first_line(re.escape(text), timeout) is not None:
            return
        if not managed.running():
            raise RunnerError(f'{managed.name} exited with code {managed.returncode} before it '
                              f'was ready: {managed.last_line()}')
        raise RunnerError(f'{managed.name} not ready within {timeout:g} s (waited for '
                          f'"{text}"): {managed.last_line()}')

    def run(self) -> str:
        """Run the scenario; return the bag path. Children are always stopped."""
        os.makedirs(self.log_dir, exist_ok=True)
        try:
            self._run()
        finally:
            self.stop_all()
        return self.bag_path

    def _run(self) -> None:
        scenario = self.scenario
        recorder = self._start('recorder', [executable('quad_msgs_util', 'record'), '-o',
                                            self.bag_path, *RECORDED_TOPICS]
                               + (['--use-sim-time'] if self.lockstep else []))
        self._wait_for_text(recorder, 'recording to', 30.0)
        controller_args = controller_parameters(scenario, self.lockstep)
        plant_args = plant_parameters(scenario, self.lockstep)
        if self.composed:
            plant_args['min_subscribers'] = 3  # controller, recorder, the runner's gate
            sim = self._start('attitude_sim', [executable('quad_control', 'attitude_sim')]
                              + _parameter_args(controller_args, 'controller:')
                              + _parameter_args(plant_args, 'plant:')[1:])
            self._wait_for_text(sim, 'controller ', 30.0)
            self._wait_for_recording(recorder)
            self._send_reference(sim, gate=sim)
            self._watch(sim)
        else:
            controller = self._start('controller',
                                     [executable('quad_control', 'controller_node')]
                                     + _parameter_args(controller_args))
            self._wait_for_text(controller, 'controller ', 30.0)
            self._wait_for_recording(recorder)
            self._send_reference(controller)
            plant = self._start('plant', [executable('quad_plant', 'plant_node')]
                                + _parameter_args(plant_args))
            self._watch(plant)
        time.sleep(0.5)  # let the last messages reach the recorder

    def _wait_for_recording(self, recorder: ManagedProcess) -> None:
        """Wait until the recorder has subscribed to every topic the controller publishes."""
        for name in CONTROLLER_TOPICS:
            self._wait_for_text(recorder, f'recording /{name} [', 30.0)

    def _send_reference(self, controller: ManagedProcess,
                        gate: Optional[ManagedProcess] = None) -> None:
        """
        Publish the setpoint and/or trajectory and wait until the controller took it.

        With ``gate`` (the composed process), then subscribe to imu until its plant has
        started stepping: that subscriber is the last one the plant waits for.
        """
        from geometry_msgs.msg import Vector3Stamped
        import rclpy
        from sensor_msgs.msg import Imu
        from trajectory_msgs.msg import JointTrajectory

        from quad_msgs_util.cli.one_shot_publisher import publish_when_matched
        from quad_msgs_util.ros import qos_profiles as topics
        from quad_msgs_util.ros.conversions import joint_trajectory, vector3_stamped

        scenario = self.scenario
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node('scenario_runner', context=context)
            if scenario.setpoint is not None:
                publisher = node.create_publisher(Vector3Stamped, topics.ATTITUDE_SETPOINT,
                                                  topics.state_qos())
                message = vector3_stamped(Vector3Stamped().header.stamp, '', scenario.setpoint)
                if not publish_when_matched(node, publisher, message, 30.0, subscribers=2):
                    raise RunnerError('no controller and recorder on attitude_setpoint')
                self._wait_for_text(controller, 'setpoint accepted', 10.0)
            trajectory = scenario.build_trajectory()
            if trajectory is not None:
                publisher = node.create_publisher(JointTrajectory, topics.ATTITUDE_TRAJECTORY,
                                                  topics.state_qos())
                message = joint_trajectory(trajectory.axes, trajectory.times,
                                           trajectory.positions, trajectory.velocities)
                if not publish_when_matched(node, publisher, message, 30.0, subscribers=2):
                    raise RunnerError('no controller and recorder on attitude_trajectory')
                self._wait_for_text(controller, 'trajectory accepted', 10.0)
            if gate is not None:
                node.create_subscription(Imu, topics.IMU, lambda data: None,
                                         topics.input_qos(), raw=True)
                self._wait_for_text(gate, 'first motor command', 30.0)
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)

    def _watch(self, plant: ManagedProcess) -> None:
        """Wait for the plant to finish the scenario, showing progress from its log."""
        scenario = self.scenario
        wall_limit = 120.0 + 20.0 * scenario.duration
        start = time.monotonic()
        while plant.running():
            for managed in self.processes:
                if managed is not plant and not managed.running():
                    raise RunnerError(f'{managed.name} died during the run (code '
                                      f'{managed.returncode}): {managed.last_line()}')
            elapsed = time.monotonic() - start
            if elapsed > wall_limit:
                raise RunnerError(f'plant did not finish {scenario.duration:g} s of simulated '
                                  f'time within {wall_limit:g} s: {plant.last_line()}')
            if self.progress is not None:
                found = PROGRESS.findall(plant.text()[-2000:])
                fraction = float(found[-1]) / scenario.duration if found else 0.0
                self.progress(min(fraction, 1.0), elapsed)
            time.sleep(0.2)
        if plant.returncode != 0:
            raise RunnerError(f'plant exited with code {plant.returncode}: {plant.last_line()}')

    def stop_all(self) -> None:
        """Stop every child (recorder last): SIGINT, 15 s, SIGTERM, 15 s, then SIGKILL."""
        order = sorted(self.processes, key=lambda m: m.name == 'recorder')
        for managed in order:
            managed.stop(timeout=30.0)
        failures = [m for m in self.processes if m.returncode not in (0, -signal.SIGINT)]
        if failures and sys.exc_info()[0] is None:
            names = ', '.join(f'{m.name} ({m.returncode})' for m in failures)
            raise RunnerError(f'children exited with errors: {names}; see {self.log_dir}')


def progress_bar(fraction: float, elapsed: float) -> None:
    """Progress on stderr: a redrawn bar on a terminal, a line per quarter in a log."""
    if sys.stderr.isatty():
        filled = int(30 * fraction)
        sys.stderr.write(f'\r  [{"#" * filled}{"." * (30 - filled)}] {100 * fraction:5.1f} % '
                         f'{elapsed:6.1f} s wall')
        sys.stderr.flush()
        return
    quarter = int(4 * fraction + 1e-9)
    if quarter > getattr(progress_bar, 'last_quarter', -1):
        progress_bar.last_quarter = quarter  # type: ignore[attr-defined]
        sys.stderr.write(f'  {100 * fraction:5.1f} % after {elapsed:.1f} s wall\n')
