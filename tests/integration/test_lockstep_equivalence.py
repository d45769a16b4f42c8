"""
Lockstep over DDS reproduces the in-process simulation exactly.

The controller (use_sim_time) and the plant (time_mode lockstep) run as separate processes
from the install space, in the test's own DDS domain; a probe node in the test records every
``imu`` message (reliable, deep history). The same scenario is then run in-process with
quad_plant.simulation.Simulation, quad_control.attitude_controller.AttitudeController,
quad_control.reference.ReferenceGenerator and quad_control.simulation.closed_loop.run_closed_loop
(control period 0.002 s, physics 0.001 s, the same os4 vehicle file). Every sample is compared
at the same stamp: orientation and angular velocity agree to 1e-9, and no stamp is missing or
duplicated.

Two scenarios: a held setpoint (roll 0.35 rad), bit-identical (max difference 0), also with
both nodes composed in one ``attitude_sim`` process; and the paper
trajectory sent by the ``trajectory`` executable (``--preset paper --duration 5``): 3e-15 against
the trajectory as quad_control.cli.trajectory.build_trajectory builds it (time_from_start
travels as integer nanoseconds, which moves some sample times by one ulp), and bit-identical
against the trajectory as the controller decodes it from the message.
"""

from __future__ import annotations

from collections import Counter
import os
from typing import Any

from conftest import INSTALL_DIR
from executor_variants import both_executors, ros_env  # noqa: F401 (fixture override)
import pytest
import ros_processes
from ros_processes import Launcher, Probe, reliable_qos, topic_pub_qos

launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
MAX_SIM_TIME = 5.0
CONTROL_PERIOD = 0.002
PHYSICS_STEP = 0.001
SAMPLES = round(MAX_SIM_TIME / CONTROL_PERIOD)  # states at 0, 2 ms, ..., 4.998 s
TOLERANCE = 1e-9
ROLL_SETPOINT = 0.35
VEHICLE_FILE = os.path.join(INSTALL_DIR, 'quad_msgs_util', 'share', 'quad_msgs_util', 'config',
                            'os4.yaml')
CLI_LOST = ('the trajectory CLI exited 0 and printed "sent", but the controller never got the '
            'message: one-shot publish to a best-effort reader before it matched the writer '
            '(quad_msgs_util.cli.one_shot_publisher.publish_when_matched)')
SEND_ATTEMPTS = 3  # copies of the setpoint sent until the controller logs it
RUN_TIMEOUT = 120.0  # wall seconds for a 5 s lockstep run (takes ~10 s on a loaded 2-core box)


def imu_sample(message: Any) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, (qx, qy, qz, qw, p, q, r)) of an Imu message."""
    o, w = message.orientation, message.angular_velocity
    stamp = message.header.stamp
    return stamp.sec * NS + stamp.nanosec, (o.x, o.y, o.z, o.w, w.x, w.y, w.z)


def _plant_parameters(prefix: str, min_subscribers: int) -> list[str]:
    """Return the plant's --ros-args for a lockstep run (``prefix`` 'plant:' when composed)."""
    values = {'time_mode': 'lockstep', 'max_sim_time': MAX_SIM_TIME, 'exit_when_done': 'true',
              'min_subscribers': min_subscribers, 'physics_step': PHYSICS_STEP,
              'publish_rate': 1.0 / CONTROL_PERIOD,
              # A state is re-published (same stamp) when no answer comes within
              # lockstep_timeout. On a loaded machine a 0.5 s stall is possible; 10 s keeps
              # the record free of such repeats so that a duplicate stamp always means a
              # real fault.
              'lockstep_timeout': 10.0}
    return [arg for name, value in values.items() for arg in ('-p', f'{prefix}{name}:={value}')]


def run_lockstep(launcher: Launcher, probe: Probe, install_exe: Any,
                 send_reference: Any, composed: bool = False
                 ) -> list[tuple[int, tuple[float, ...]]]:
    """
    Start the controller, send the reference, run the plant; return the recorded imu samples.

    ``send_reference(controller)`` sends the setpoint or trajectory and returns once the
    controller has logged that it accepted it, so the reference is in place before the plant
    publishes its first state. ``composed``: both nodes in one ``attitude_sim`` process; the
    plant then waits for a third imu subscriber, which the test adds once the reference is in.
    """
    from sensor_msgs.msg import Imu

    samples = probe.record(Imu, '/imu', reliable_qos(4 * SAMPLES), convert=imu_sample)
    if composed:
        controller = plant = launcher.start('attitude_sim', [
            install_exe('quad_control', 'attitude_sim'), '--ros-args',
            '-p', 'controller:use_sim_time:=true', '-p', f'vehicle_file:={VEHICLE_FILE}',
            *_plant_parameters('plant:', 3)])
        send_reference(controller)
        probe.node.create_subscription(Imu, '/imu', lambda message: None, reliable_qos(10))
    else:
        controller = launcher.start('controller', [
            install_exe('quad_control', 'controller_node'), '--ros-args',
            '-p', 'use_sim_time:=true', '-p', f'vehicle_file:={VEHICLE_FILE}'])
        send_reference(controller)
        plant = launcher.start('plant', [
            install_exe('quad_plant', 'plant_node'), '--ros-args',
            '-p', f'vehicle_file:={VEHICLE_FILE}', *_plant_parameters('', 2)])
    probe.spin_until(lambda: not plant.running(), RUN_TIMEOUT, 'the lockstep plant to finish',
                     launcher.describe)
    assert plant.wait(10.0) == 0, plant.describe()
    # Everything the plant published before exiting has been sent reliably; let it arrive.
    probe.spin_until(lambda: len(samples) >= SAMPLES, 10.0, f'{SAMPLES} imu samples',
                     lambda: f'{len(samples)} received\n{launcher.describe()}')
    probe.spin_for(0.2)
    assert f'reached max_sim_time {MAX_SIM_TIME:g} s' in plant.stderr, plant.describe()
    assert 'Traceback' not in plant.text() + controller.text(), launcher.describe()
    return samples


def run_in_process(reference_setup: Any) -> list[tuple[int, tuple[float, ...]]]:
    """Run the same scenario in one process; return samples like :func:`imu_sample`."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.simulation.closed_loop import run_closed_loop
    from quad_control.reference import ReferenceGenerator
    from quad_plant.simulation import Simulation
    from quad_msgs_util.vehicle_parameters import load_vehicle

    vehicle = load_vehicle(VEHICLE_FILE)
    simulation = Simulation(vehicle, 'attitude', PHYSICS_STEP)
    controller = AttitudeController(vehicle)  # the node's defaults: lyapunov, blend 0.2 s
    references = ReferenceGenerator()
    reference_setup(references)
    log = run_closed_loop(simulation, controller, references, MAX_SIM_TIME, CONTROL_PERIOD)
    return [(s.time_ns, tuple(s.orientation) + tuple(s.angular_velocity)) for s in log.plant]


def compare(dds: list[tuple[int, tuple[float, ...]]],
            local: list[tuple[int, tuple[float, ...]]]) -> float:
    """Check stamps (none missing or duplicated) and return the max |difference|."""
    stamps = [t for t, _ in dds]
    duplicated = sorted(t for t, n in Counter(stamps).items() if n > 1)
    assert not duplicated, f'duplicated stamps: {duplicated[:10]}'
    expected = [t for t, _ in local]
    assert expected == [round(k * CONTROL_PERIOD * NS) for k in range(SAMPLES)]
    missing = sorted(set(expected) - set(stamps))
    extra = sorted(set(stamps) - set(expected))
    assert not missing, f'{len(missing)} stamps missing, first {missing[:10]}'
    assert not extra, f'{len(extra)} unexpected stamps, first {extra[:10]}'
    assert stamps == sorted(stamps), 'imu samples out of order'
    by_stamp = dict(dds)
    worst, where = 0.0, None
    for t, values in local:
        for a, b in zip(by_stamp[t], values):
            if abs(a - b) > worst:
                worst, where = abs(a - b), t
    assert worst <= TOLERANCE, f'max |DDS - in-process| = {worst:.3e} at t = {where} ns'
    return worst


@both_executors
@pytest.mark.parametrize('composed', [False, True], ids=['two_processes', 'attitude_sim'])
def test_lockstep_setpoint_matches_in_process(launcher: Launcher, probe: Probe,
                                              install_exe: Any, composed: bool) -> None:
    from geometry_msgs.msg import Vector3Stamped

    publisher = probe.node.create_publisher(Vector3Stamped, '/attitude_setpoint',
                                            topic_pub_qos())
    message = Vector3Stamped()
    message.vector.x = ROLL_SETPOINT

    accepted = r'setpoint accepted: roll 0\.350000 pitch 0\.000000'

    def send(controller: Any) -> None:
        # The controller's setpoint reader is best effort, and a message sent just after the
        # writer matched can be dropped before the reader has matched the writer (seen once in
        # a full run at load 3). The plant does not step before the reference is in, so a
        # second copy of the same setpoint changes nothing: resend until it is taken.
        mark = controller.mark()
        for _ in range(SEND_ATTEMPTS - 1):
            probe.publish_when_matched(publisher, message, 30.0, details=controller.describe)
            if controller.first_line(accepted, 5.0, mark, probe.spin_once) is not None:
                return
        probe.publish_when_matched(publisher, message, 30.0, details=controller.describe)
        controller.wait_for_line(accepted, 10.0, start=mark, spin=probe.spin_once)

    dds = run_lockstep(launcher, probe, install_exe, send, composed)
    local = run_in_process(lambda references: references.set_setpoint(ROLL_SETPOINT, 0.0, 0.0))
    worst = compare(dds, local)
    print(f'setpoint ({"attitude_sim" if composed else "two processes"}): {len(dds)} imu '
          f'samples, max |DDS - in-process| = {worst:.3e}; roll at '
          f'{MAX_SIM_TIME - CONTROL_PERIOD:g} s: {local[-1][1]}')


@both_executors
def test_lockstep_trajectory_matches_in_process(launcher: Launcher, probe: Probe,
                                                install_exe: Any) -> None:
    from quad_control.controller_node import trajectory_from_message
    from quad_control.cli.trajectory import build_trajectory, parse_arguments, trajectory_message

    argv = ['--preset', 'paper', '--duration', '5']

    def send(controller: Any) -> None:
        mark = controller.mark()
        cli = launcher.run('trajectory', [install_exe('quad_control', 'trajectory'), *argv],
                           timeout=30.0, spin=probe.spin_once)
        assert cli.proc.returncode == 0, cli.describe()
        controller.wait_for_line(
            r'trajectory accepted: 101 points over 5 s on roll, pitch, yaw', 10.0, start=mark,
            spin=probe.spin_once, hint=f'{CLI_LOST}\n{cli.describe()}')

    dds = run_lockstep(launcher, probe, install_exe, send)
    # The trajectory the CLI sent, built as cli.trajectory.build_trajectory builds it; stamp 0
    # means "start on receipt", i.e. at the first state the controller answers: t = 0.
    trajectory = build_trajectory(parse_arguments(argv))
    local = run_in_process(lambda references: references.set_trajectory(trajectory, 0.0))
    worst = compare(dds, local)
    # time_from_start travels as integer (sec, nanosec): k * 0.05 and sec + nanosec * 1e-9
    # can differ by one ulp (1.1500000000000001 vs 1.15), which moves the spline by ~1e-15.
    # With the sample times as the controller decodes them the runs are bit-identical.
    received = trajectory_from_message(trajectory_message(trajectory))
    assert received.positions == trajectory.positions
    local_exact = run_in_process(lambda references: references.set_trajectory(received, 0.0))
    exact = compare(dds, local_exact)
    assert exact == 0.0, f'max |DDS - in-process (decoded times)| = {exact:.3e}'
    print(f'trajectory: {len(dds)} imu samples, max |DDS - in-process| = {worst:.3e} '
          f'(sample times as built), {exact:.3e} (as decoded from the message)')
