"""
A stack built on ours: the position-controller example flies three waypoints (issue 16).

The plant (free flight, lockstep, 250 Hz), our controller (pid law, use_sim_time) and the
example ``example_position_controller`` run as separate processes from the install space, as a
launch would start them (tests cannot use launch: quad_control/launch/position_example.launch.py
is the same three nodes). The example reads ``odom`` and sends only
``attitude_setpoint_quaternion`` and ``thrust_setpoint``; nothing else steers the vehicle.

What is checked, against the plant's own ``odom`` recorded by a probe (not the example's word):

- the three waypoints are reached in order, each reported once on ``waypoint_reached``, in
  the example's log and in its /diagnostics;
- at each arrival the vehicle is within the arrival radius (0.05 m) of the waypoint, and it
  stayed within it for the whole dwell (0.5 s) before, give or take the 2 mm it can move at
  the arrival speed (0.1 m/s) between two outer-loop updates (50 Hz) that the example checks;
- the error the example reports is the one the plant's odom gives at that stamp (the probe,
  outside the lockstep loop, may miss a few samples on a loaded machine: then the nearest one
  within 20 ms, the bound widened by the distance the arrival speed allows);
- the flight ends within SIM_TIME_BOUND simulated seconds: in-process, with the same gains, the
  three legs take 11.1 s (10.8-12.3 s with 0 to 100 ms of extra outer-loop lag: the outer loop
  is not part of the lockstep handshake, so its lag in simulated time depends on the machine's
  speed); over DDS they took 11.0-11.6 s, and up to 14.3 s when the plant's odom writer
  matched the example's reader late (the plant waits only for imu readers, so the vehicle
  then hovers at the origin for a few simulated seconds first). 20 s leaves room for that and
  fails a leg that does not settle.

The run starts once the example reports (/diagnostics) that its setpoint writers have matched
the controller's readers, and the plant waits for the probe (an imu reader) as well as the
controller. Measured here over 15 runs at load average 8-22: arrival errors 7.5-35.5 mm,
13-25 s wall per run.

A bad start-up parameter of the example is one line and exit code 2, as for our nodes.
"""

from __future__ import annotations

import math
import re
from typing import Any

import pytest
import ros_processes
from ros_processes import Launcher, Probe

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
WAYPOINTS = ((1.0, 0.0, 1.0, 0.0), (1.0, 1.0, 1.5, 0.5), (0.0, 0.0, 1.0, 0.0))
ARRIVAL_RADIUS = 0.05  # m
ARRIVAL_SPEED = 0.1  # m/s
DWELL = 0.5  # s
CONTROL_RATE = 50.0  # Hz: the example's outer loop
#: How far the vehicle may go between two outer-loop checks while inside and slow [m].
BETWEEN_CHECKS = ARRIVAL_SPEED / CONTROL_RATE
SIM_TIME_BOUND = 20.0  # s of simulated time for the three legs (see the docstring)
PUBLISH_RATE = 250.0  # Hz: the plant's state rate (lockstep: the controller answers each)
RUN_TIMEOUT = 120.0  # wall s; the run takes 5-10 s here (lockstep runs faster than real time)
ARRIVAL_LINE = re.compile(r'waypoint (\d)/3 \(.*\) reached at t=([\d.]+) s: error ([\d.]+) m')


def odom_sample(message: Any) -> tuple[int, float, float, float]:
    """(stamp ns, x, y, z) of an Odometry."""
    stamp, p = message.header.stamp, message.pose.pose.position
    return stamp.sec * NS + stamp.nanosec, p.x, p.y, p.z


def arrival_sample(message: Any) -> tuple[int, tuple[float, float, float]]:
    """(stamp ns, waypoint position) of a waypoint_reached PoseStamped."""
    stamp, p = message.header.stamp, message.pose.position
    return stamp.sec * NS + stamp.nanosec, (p.x, p.y, p.z)


def example_diagnostics(message: Any) -> dict[str, str]:
    """Return the example's /diagnostics values ({} for another node's report)."""
    for status in message.status:
        if 'position controller' in status.name:
            return {value.key: value.value for value in status.values}
    return {}


def _flat(waypoints: tuple) -> str:
    return '[' + ', '.join(f'{v!r}' for w in waypoints for v in w) + ']'


def test_the_example_flies_three_waypoints_through_our_controller(
        launcher: Launcher, probe: Probe, install_exe: Any) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from sensor_msgs.msg import Imu

    # The odom reader first, then an imu reader: the plant waits for two imu subscribers (the
    # controller and this probe), so it cannot step before the probe is there to record
    # (odom is volatile: a reader matched late misses the start; seen at load 20).
    odom = probe.record(Odometry, '/odom', convert=odom_sample)
    # On a node of its own that is never spun: the plant counts the reader, the probe does not
    # spend its time taking 250 imu messages a second (it has odom to keep up with).
    counted = probe.rclpy.create_node('probe_imu_reader', context=probe.context)
    counted.create_subscription(Imu, '/imu', lambda data: None, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
    arrivals = probe.record(PoseStamped, '/waypoint_reached', QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL), convert=arrival_sample)
    diagnostics = probe.record(DiagnosticArray, '/diagnostics', convert=example_diagnostics)
    controller = launcher.start('controller', [
        install_exe('quad_control', 'controller_node'), '--ros-args',
        '-p', 'use_sim_time:=true', '-p', 'controller:=pid'])
    example = launcher.start('example', [
        install_exe('quad_control', 'example_position_controller'), '--ros-args',
        '-p', f'waypoints:={_flat(WAYPOINTS)}', '-p', f'arrival_radius:={ARRIVAL_RADIUS}',
        '-p', f'arrival_speed:={ARRIVAL_SPEED}', '-p', f'dwell:={DWELL}',
        '-p', f'control_rate:={CONTROL_RATE}'])
    graph = probe.node

    def outer_loop_in_place() -> bool:
        # The example reads odom (the probe is the other reader) and its setpoint writers
        # and the controller's readers are up: the flight starts with the outer loop on.
        return (graph.count_subscribers('/odom') >= 2
                and graph.count_publishers('/thrust_setpoint') >= 1
                and graph.count_subscribers('/thrust_setpoint') >= 1
                and graph.count_publishers('/attitude_setpoint_quaternion') >= 1
                and graph.count_subscribers('/attitude_setpoint_quaternion') >= 1)

    probe.spin_until(outer_loop_in_place, 60.0, 'the example and the controller on the graph',
                     launcher.describe)

    def setpoints_matched() -> bool:
        # The example says when its setpoint writers have matched the controller's readers
        # (/diagnostics, once a second): the flight starts with the outer loop in place.
        return any(values.get('thrust_setpoint_subscribers', '0') != '0'
                   and values.get('attitude_setpoint_quaternion_subscribers', '0') != '0'
                   for values in diagnostics)

    probe.spin_until(setpoints_matched, 60.0, "the example's setpoints matched",
                     launcher.describe)
    plant = launcher.start('plant', [
        install_exe('quad_plant', 'plant_node'), '--ros-args',
        '-p', 'mode:=free_flight', '-p', 'time_mode:=lockstep',
        '-p', f'publish_rate:={PUBLISH_RATE}', '-p', f'max_sim_time:={SIM_TIME_BOUND}',
        '-p', 'exit_when_done:=true', '-p', 'lockstep_timeout:=10.0',
        '-p', 'min_subscribers:=2'])
    probe.spin_until(lambda: len(arrivals) >= len(WAYPOINTS) or not plant.running(),
                     RUN_TIMEOUT, 'three arrivals', launcher.describe)
    probe.spin_for(0.3)  # the diagnostics published with the last arrival
    codes = {process.name: process.stop() for process in (plant, example, controller)}
    counted.destroy_node()
    assert len(arrivals) == len(WAYPOINTS), (
        f'{len(arrivals)} arrivals within {SIM_TIME_BOUND:g} s of simulated time; last odom '
        f'{odom[-1] if odom else None}\n{launcher.describe()}')
    assert codes == {'plant': 0, 'example': 0, 'controller': 0}, launcher.describe()
    assert 'Traceback' not in launcher.describe(), launcher.describe()

    logged = [(int(m.group(1)), float(m.group(2)), float(m.group(3)))
              for m in map(ARRIVAL_LINE.search, example.text().splitlines()) if m]
    assert [index for index, _, _ in logged] == [1, 2, 3], example.describe()
    errors = []
    for (stamp, reached), waypoint, (_, logged_time, logged_error) in zip(
            arrivals, WAYPOINTS, logged):
        assert reached == waypoint[:3]
        assert logged_time == pytest.approx(stamp / NS, abs=1e-3)
        # The probe is not in the lockstep loop: on a loaded machine it can fall more than the
        # plant's writer history (10 states) behind and miss a few samples. The sample at the
        # arrival stamp, else the nearest within one outer-loop period, with the bound widened
        # by what the vehicle can move in between at the arrival speed.
        nearest = min(odom, key=lambda sample: abs(sample[0] - stamp))
        apart = abs(nearest[0] - stamp) / NS
        assert apart <= 1.0 / CONTROL_RATE, (f'no odom within {1e3 / CONTROL_RATE:g} ms of the '
                                             f'arrival at {stamp} ns ({len(odom)} recorded)')
        error = math.dist(nearest[1:], waypoint[:3])
        errors.append(error)
        assert error <= ARRIVAL_RADIUS + ARRIVAL_SPEED * apart, (waypoint, error, apart)
        if apart == 0.0:
            assert logged_error == pytest.approx(error, abs=6e-5)  # printed to 0.1 mm
        dwell = [math.dist(p, waypoint[:3]) for t, *p in odom
                 if stamp - round(DWELL * NS) <= t <= stamp]
        assert len(dwell) >= 0.5 * DWELL * PUBLISH_RATE, f'{len(dwell)} samples in the dwell'
        assert max(dwell) <= ARRIVAL_RADIUS + BETWEEN_CHECKS, (waypoint, max(dwell))
    stamps = [stamp for stamp, _ in arrivals]
    assert stamps == sorted(stamps) and stamps[-1] <= SIM_TIME_BOUND * NS
    last = [values for values in diagnostics if values.get('waypoints_reached') == '3']
    assert last and last[-1]['finished'] == 'true', diagnostics[-3:]
    assert float(last[-1]['last_arrival_error_m']) == pytest.approx(logged[-1][2], abs=1e-4)
    print(f'arrivals at {", ".join(f"{s / NS:.3f}" for s in stamps)} s (simulated); errors '
          f'{", ".join(f"{e * 1000:.1f}" for e in errors)} mm (bound {ARRIVAL_RADIUS * 1e3:g} '
          f'mm); {len(odom)} odom samples')


def test_a_bad_waypoints_value_is_a_one_line_error(launcher: Launcher,
                                                   install_exe: Any) -> None:
    example = launcher.start('example', [
        install_exe('quad_control', 'example_position_controller'), '--ros-args',
        '-p', 'waypoints:=[1.0, 2.0, 3.0]'])
    example.assert_parameter_refused('waypoints', 'waypoints of 3 numbers')
    assert 'multiple of 4' in example.stderr, example.describe()
