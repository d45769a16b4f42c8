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
import signal
from typing import Any, Optional, Sequence

import pytest
import ros_processes
from ros_processes import Probe, RosProcess, sensor_data_qos, topic_pub_qos

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
ROLL_SETPOINT = 0.35
TOLERANCE = 0.02  # relative: "within 2 %"
SETTLE_LIMIT = 8.0  # s; the in-process closed loop (os4, Lyapunov) settles to 2 % in 5.2 s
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


def vector(message: Any) -> tuple[float, float, float]:
    v = message.vector
    return v.x, v.y, v.z


class Convergence:
    """Watches an attitude stream for one axis settling at a target after a start time."""

    def __init__(self, samples: list[Any], axis: int, target: float, start_ns: int,
                 tolerance: float = TOLERANCE, hold: float = HOLD) -> None:
        self.samples = samples
        self.axis = axis
        self.target = target
        self.start_ns = start_ns
        self.band = tolerance * abs(target)
        self.hold_ns = round(hold * NS)

    def after(self) -> list[tuple[int, float]]:
        return [(stamp_ns(m), vector(m)[self.axis]) for m in self.samples
                if stamp_ns(m) >= self.start_ns]

    def converged(self) -> bool:
        data = self.after()
        if not data or data[-1][0] - self.start_ns < self.hold_ns:
            return False
        last = data[-1][0]
        return all(abs(v - self.target) <= self.band for t, v in data
                   if t >= last - self.hold_ns)

    def settle_time(self) -> float:
        """Seconds from the start to the last sample outside the band."""
        outside = [t for t, v in self.after() if abs(v - self.target) > self.band]
        return ((outside[-1] if outside else self.start_ns) - self.start_ns) / NS

    def report(self) -> str:
        data = self.after()
        tail = ', '.join(f'{(t - self.start_ns) / NS:.2f}s:{v:.4f}' for t, v in data[-5:])
        return (f'axis {self.axis} target {self.target:.4f} +- {self.band:.4f}: '
                f'{len(data)} samples, last {tail}')


def wait_flying(probe: Probe, attitude: list[Any], commands: list[Any],
                processes: Sequence[RosProcess], count: int = 100) -> None:
    """Wait until the plant publishes and the controller answers (closed loop running)."""
    probe.spin_until(lambda: len(attitude) >= count and len(commands) >= count, 30.0,
                     'attitude and motor_command messages',
                     lambda: '\n'.join(p.describe() for p in processes))


def setpoint_message(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> Any:
    from geometry_msgs.msg import Vector3Stamped
    message = Vector3Stamped()
    message.vector.x, message.vector.y, message.vector.z = roll, pitch, yaw
    return message


def _no_traceback(*processes: RosProcess) -> None:
    for process in processes:
        assert 'Traceback' not in process.text(), process.describe()


# -- 1. real time: setpoint with both QoS, and the setpoint CLI --------------------------------
@pytest.mark.parametrize('qos_name', ['reliable', 'best_effort'])
def test_realtime_setpoint_converges(qos_name: str, launcher: Any, probe: Probe,
                                     install_exe: Any) -> None:
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import JointState

    attitude = probe.record(Vector3Stamped, '/attitude')
    commands = probe.record(JointState, '/motor_command')
    plant, controller = start_vehicle(launcher, install_exe)
    wait_flying(probe, attitude, commands, (plant, controller))

    qos = topic_pub_qos() if qos_name == 'reliable' else sensor_data_qos()
    publisher = probe.node.create_publisher(Vector3Stamped, '/attitude_setpoint', qos)
    mark = controller.mark()
    probe.publish_when_matched(publisher, setpoint_message(roll=ROLL_SETPOINT), 20.0,
                               details=launcher.describe)
    start = probe.now_ns()
    controller.wait_for_line(r'setpoint accepted: roll 0\.350000 pitch 0\.000000', 10.0,
                             start=mark, spin=probe.spin_once)
    roll = Convergence(attitude, 0, ROLL_SETPOINT, start)
    probe.spin_until(roll.converged, SETTLE_LIMIT + 10.0, 'roll to converge', roll.report)
    settle = roll.settle_time()
    print(f'{qos_name}: roll settled to {ROLL_SETPOINT} +- 2 % in {settle:.2f} s; '
          f'{len(attitude)} attitude samples')
    assert settle <= SETTLE_LIMIT, roll.report()
    tail = [vector(m) for m in attitude if stamp_ns(m) >= stamp_ns(attitude[-1]) - HOLD * NS]
    assert max(abs(p) for _, p, _ in tail) < 0.01 and max(abs(y) for _, _, y in tail) < 0.01

    if qos_name == 'reliable':
        # The setpoint CLI, as `ros2 run quad_control setpoint --roll 10 --deg`.
        mark = controller.mark()
        cli = launcher.run('setpoint', [_exe(install_exe, 'setpoint'), '--roll', '10',
                                        '--deg'], timeout=30.0, spin=probe.spin_once)
        assert cli.proc.returncode == 0, cli.describe()
        assert 'sent roll 0.174533 pitch 0.000000 yaw 0.000000 rad to /attitude_setpoint' \
            in cli.stdout, cli.describe()
        start = probe.now_ns()
        controller.wait_for_line(r'setpoint accepted: roll 0\.174533', 10.0, start=mark,
                                 spin=probe.spin_once)
        target = math.radians(10.0)
        roll = Convergence(attitude, 0, target, start)
        probe.spin_until(roll.converged, SETTLE_LIMIT + 10.0, 'roll to follow the CLI',
                         roll.report)
        print(f'setpoint CLI: roll settled to {target:.4f} +- 2 % in '
              f'{roll.settle_time():.2f} s')
        assert roll.settle_time() <= SETTLE_LIMIT, roll.report()
        _no_traceback(cli)
    _no_traceback(plant, controller)
    assert not plant.find('failsafe'), plant.describe()
