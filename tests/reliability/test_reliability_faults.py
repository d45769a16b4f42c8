"""
Reliability, part 2: process faults and clean shutdown, injected into running processes.

Every process is an installed executable started by the ``launcher`` fixture (its own process
group, the test's own ROS_DOMAIN_ID, LOCALHOST discovery; all of them are ended when the test
ends); the test watches through a ``probe`` node in its own rclpy Context.

- SIGKILL of the controller mid-flight: the plant's /diagnostics go WARN (failsafe hover, the
  rotors get exactly the hover voltage) within command_timeout plus a tick; a new controller
  process takes over and the plant (never restarted) reports OK again.
- SIGKILL of the plant: the controller reports the state stale (WARN) within state_timeout; a
  new plant process starts publishing and the controller (never restarted) commands again.
- SIGINT / SIGTERM to plant, controller and recorder while flying and recording: each exits 0
  with no traceback; the bag is closed (metadata.yaml) and reads back.
- SIGKILL of the recorder: after ``record --recover`` everything recorded more than 1 s
  before the kill is in the bag (every IMU message the probe saw up to then).
- a second controller: the plant's /diagnostics is ERROR (``command_sources: 2``) with one
  ERROR log line, and OK again once it is gone;
- commands answering states 0.47-0.49 s old (what a controller resumed after SIGSTOP sends):
  ignored (``stale_commands``), the failsafe stays until a fresh one;
- lockstep, controller SIGKILLed: WARN (``lockstep_stalled``) while simulated time stands
  still, despite the re-publishing, OK with a new controller; every plant /diagnostics is
  stamped in simulated time, and so is the controller's (use_sim_time).

Measured numbers (latencies, recovery times) are printed; run with ``-s`` to see them.
"""

from __future__ import annotations

from pathlib import Path
import re
import signal
import time
from typing import Any, Callable, Optional

import numpy as np
import pytest
import ros_processes
from ros_processes import Probe, RosProcess

launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
RATE = 100.0  # Hz: plant publish rate in these tests (half the default CPU, same behaviour)
COMMAND_TIMEOUT = 0.1  # s, the plant's default
STATE_TIMEOUT = 0.2  # s, the controller's default
PLANT_PARAMS = [f'publish_rate:={RATE}']
ROLL = 0.1  # rad, setpoint flown while the faults are injected
START_TIMEOUT = 60.0  # s: generous, the machine is shared


def plant_args(install_exe: Any, *params: str) -> list[str]:
    args = [install_exe('quad_plant', 'plant_node'), '--ros-args']
    for param in (*PLANT_PARAMS, *params):
        args += ['-p', param]
    return args


def controller_args(install_exe: Any) -> list[str]:
    return [install_exe('quad_control', 'controller_node')]


def record_args(install_exe: Any, bag: Path, *topics: str) -> list[str]:
    return [install_exe('quad_msgs_util', 'record'), '-o', str(bag), *topics]


class Watch:
    """What the probe sees: diagnostics per node, commands, rotor voltages, IMU stamps."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Vector3Stamped
        from sensor_msgs.msg import Imu, JointState
        self.probe = probe
        self.diagnostics: list[tuple[float, str, int, str, dict[str, str]]] = []
        probe.record(DiagnosticArray, '/diagnostics', convert=self._on_diagnostics)
        self.commands = probe.record(JointState, 'motor_command',
                                     convert=lambda m: (time.monotonic(), tuple(m.effort)))
        self.rotors = probe.record(JointState, 'rotor_speeds',
                                   convert=lambda m: (time.monotonic(), tuple(m.effort)))
        self.imu = probe.record(Imu, 'imu', convert=lambda m: (
            time.monotonic(), m.header.stamp.sec * NS + m.header.stamp.nanosec))
        self.references = probe.record(Vector3Stamped, 'attitude_reference',
                                       convert=lambda m: (time.monotonic(), m.vector.x))

    def _on_diagnostics(self, array: Any) -> None:
        now = time.monotonic()
        for status in array.status:
            level = status.level if isinstance(status.level, int) else ord(status.level)
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics.append((now, status.name.split(':')[0], level, status.message,
                                     values))

    def latest(self, node: str) -> Optional[tuple[float, str, int, str, dict[str, str]]]:
        for entry in reversed(self.diagnostics):
            if entry[1] == node:
                return entry
        return None

    def wait_status(self, node: str, level: int, since: float, timeout: float,
                    details: Callable[[], str], extra: Callable[[dict[str, str]], bool]
                    = lambda values: True) -> tuple[float, str, int, str, dict[str, str]]:
        """Wait for a status of ``node`` at ``level`` received after ``since``; return it."""
        found: list[Any] = []

        def seen() -> bool:
            for entry in self.diagnostics:
                if entry[0] >= since and entry[1] == node and entry[2] == level \
                        and extra(entry[4]):
                    found.append(entry)
                    return True
            return False
        self.probe.spin_until(seen, timeout, f'{node} diagnostics level {level}', details)
        return found[0]


def publish_setpoint(probe: Probe, roll: float, watch: Watch, controller: RosProcess) -> None:
    """Send the roll setpoint until the controller's reference shows it."""
    from geometry_msgs.msg import Vector3Stamped
    publisher = probe.node.create_publisher(Vector3Stamped, 'attitude_setpoint', 10)
    message = Vector3Stamped()
    message.vector.x = roll

    def tracking() -> bool:
        if watch.references and watch.references[-1][1] == roll:
            return True
        if publisher.get_subscription_count():
            publisher.publish(message)
        return False
    probe.spin_until(tracking, START_TIMEOUT, f'the controller to track roll {roll}',
                     controller.describe)
    probe.node.destroy_publisher(publisher)


def fly(launcher: Any, probe: Probe, install_exe: Any, watch: Watch
        ) -> tuple[RosProcess, RosProcess]:
    """Start plant and controller, close the loop on the roll setpoint."""
    plant = launcher.start('plant', plant_args(install_exe))
    controller = launcher.start('controller', controller_args(install_exe))
    watch.wait_status('/plant', 0, 0.0, START_TIMEOUT, launcher.describe,
                      lambda v: v.get('failsafe') == 'false' and v['commands_received'] != '0')
    publish_setpoint(probe, ROLL, watch, controller)
    probe.spin_for(1.0)  # a second of closed-loop flight
    return plant, controller


def log_time(line: str) -> float:
    """Wall time [s] of a ROS log line ``[INFO] [1797063307.749687560] [node]: ...``."""
    match = re.search(r'\[(\d+\.\d+)\]', line)
    assert match, line
    return float(match.group(1))


def hover_voltage() -> float:
    from quad_plant.simulation import Simulation
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    return Simulation(load_vehicle(default_vehicle_file())).hover_voltage


# -- SIGKILL and restart -------------------------------------------------------------------------
def test_controller_sigkill_failsafe_then_new_controller(launcher: Any, probe: Probe,
                                                         install_exe: Any) -> None:
    watch = Watch(probe)
    plant, controller = fly(launcher, probe, install_exe, watch)
    hover = hover_voltage()
    flying = [e for _, e in watch.rotors[-20:]]
    assert all(max(abs(v - hover) for v in e) > 1e-3 for e in flying), \
        'the controller commands the hover voltage itself: the failsafe would not show'
    sim_time_before = float(watch.latest('/plant')[4]['sim_time'])
    entries_before = int(watch.latest('/plant')[4]['failsafe_entries'])
    mark = plant.mark()

    controller.proc.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    controller.wait(10.0)
    probe.spin_for(0.05)
    last_command = watch.commands[-1][0]
    warn = watch.wait_status('/plant', 1, killed, 10.0, launcher.describe,
                             lambda v: v.get('failsafe') == 'true')
    assert warn[3] == 'failsafe hover: motor commands stale', warn
    assert int(warn[4]['failsafe_entries']) == entries_before + 1
    plant.wait_for_line(r'no motor command for \d+\.\d+ s \(> command_timeout 0\.1 s\): '
                        r'failsafe hover', 10.0, start=mark, spin=probe.spin_once)
    latency = warn[0] - last_command
    probe.spin_for(0.2)
    applied = [e for t, e in watch.rotors if t > warn[0] + 0.05]
    assert applied and all(e == (hover,) * 4 for e in applied), applied[-3:]

    restarted, restarted_wall = time.monotonic(), time.time()
    commands_before = len(watch.commands)
    replacement = launcher.start('controller 2', controller_args(install_exe))
    ok = watch.wait_status('/plant', 0, restarted, START_TIMEOUT, launcher.describe,
                           lambda v: v.get('failsafe') == 'false')
    probe.spin_until(lambda: len(watch.commands) > commands_before, 10.0,
                     "the new controller's commands at the probe", launcher.describe)
    released = plant.wait_for_line('motor commands are back: failsafe released', 10.0,
                                   start=mark, spin=probe.spin_once)
    started = replacement.wait_for_line(r'controller lyapunov, vehicle', 10.0,
                                        spin=probe.spin_once)
    probe.spin_for(1.0)
    assert plant.running() and replacement.running(), launcher.describe()
    now = watch.latest('/plant')[4]
    assert float(now['sim_time']) > sim_time_before + 1.0, 'the plant was restarted'
    # (more than one entry would be a command stall > command_timeout after the restart)
    assert now['failsafe'] == 'false' and int(now['failsafe_entries']) >= entries_before + 1
    resumed = [e for t, e in watch.rotors if t > ok[0] + 0.1]
    assert resumed and all(e != (hover,) * 4 for e in resumed[-10:]), 'commands not applied'
    print(f'controller SIGKILL: plant failsafe {latency * 1e3:.0f} ms after the last command '
          f'(command_timeout {COMMAND_TIMEOUT * 1e3:.0f} ms); new controller: node up '
          f'{log_time(started) - restarted_wall:.2f} s after exec, plant released the failsafe '
          f'{log_time(released) - log_time(started):.2f} s after that (discovery, first '
          f'command), plant OK at the probe {ok[0] - restarted:.2f} s after exec')
    assert latency < COMMAND_TIMEOUT + 0.5, latency
    assert 'Traceback' not in plant.text(), plant.describe()


def test_plant_sigkill_stale_then_new_plant(launcher: Any, probe: Probe,
                                            install_exe: Any) -> None:
    watch = Watch(probe)
    plant, controller = fly(launcher, probe, install_exe, watch)
    watch.wait_status('/controller', 0, 0.0, 10.0, launcher.describe,
                      lambda v: v.get('stale') == 'false' and v['updates'] != '0')
    mark = controller.mark()

    plant.proc.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    plant.wait(10.0)
    probe.spin_for(0.05)
    last_imu = watch.imu[-1][0]
    warn = watch.wait_status('/controller', 1, killed, 10.0, launcher.describe,
                             lambda v: v.get('stale') == 'true')
    assert warn[3] == 'state stale: not commanding', warn
    controller.wait_for_line(r'no IMU for more than state_timeout 0\.2 s: not commanding', 10.0,
                             start=mark, spin=probe.spin_once)
    latency = warn[0] - last_imu
    commands_at_warn = len(watch.commands)
    probe.spin_for(0.5)
    assert len(watch.commands) == commands_at_warn, 'commands without state'
    updates = int(warn[4]['updates'])

    restarted, restarted_wall = time.monotonic(), time.time()
    replacement = launcher.start('plant 2', plant_args(install_exe))
    ok = watch.wait_status('/controller', 0, restarted, START_TIMEOUT, launcher.describe,
                           lambda v: v.get('stale') == 'false')
    back = controller.wait_for_line('state is back: commanding again', 10.0, start=mark,
                                    spin=probe.spin_once)
    started = replacement.wait_for_line(r'vehicle os4 .* hover', 10.0, spin=probe.spin_once)
    commanded = replacement.wait_for_line('first motor command at', 10.0, spin=probe.spin_once)
    new_plant_ok = watch.wait_status('/plant', 0, restarted, START_TIMEOUT, launcher.describe,
                                     lambda v: v.get('failsafe') == 'false'
                                     and v['commands_received'] != '0')
    watch.wait_status('/controller', 0, restarted, 10.0, launcher.describe,
                      lambda v: int(v['updates']) > updates + 50)
    assert controller.running() and replacement.running(), launcher.describe()
    now = watch.latest('/controller')[4]
    assert now['stale'] == 'false', now
    assert int(now['stale_entries']) >= 1
    print(f'plant SIGKILL: controller stale {latency * 1e3:.0f} ms after the last IMU '
          f'(state_timeout {STATE_TIMEOUT * 1e3:.0f} ms); new plant: node up '
          f'{log_time(started) - restarted_wall:.2f} s after exec, controller commanding again '
          f'{log_time(back) - log_time(started):.2f} s after that, new plant commanded '
          f'{log_time(commanded) - log_time(started):.2f} s after that; OK at the probe '
          f'{ok[0] - restarted:.2f} s (controller), {new_plant_ok[0] - restarted:.2f} s (plant)'
          ' after exec')
    assert latency < STATE_TIMEOUT + 0.5, latency
    assert 'Traceback' not in controller.text(), controller.describe()


# -- the plant's supervision over DDS (issue #12 items 7 and 8) ---------------------------------
def test_second_controller_is_an_error_until_it_is_gone(launcher: Any, probe: Probe,
                                                        install_exe: Any) -> None:
    watch = Watch(probe)
    plant, controller = fly(launcher, probe, install_exe, watch)
    assert watch.latest('/plant')[2] == 0 and watch.latest('/plant')[4]['command_sources'] == '1'
    mark = plant.mark()
    second = launcher.start('controller 2', controller_args(install_exe)
                            + ['--ros-args', '-r', '__node:=controller_2'])
    started = time.monotonic()
    error = watch.wait_status('/plant', 2, started, START_TIMEOUT, launcher.describe,
                              lambda v: v.get('command_sources') == '2')
    assert error[3] == '2 motor command sources: applying all', error
    line = plant.wait_for_line(r'\[ERROR\].*2 motor command sources \[', 10.0, start=mark,
                               spin=probe.spin_once)
    probe.spin_until(lambda: '/controller_2' in watch.latest('/plant')[4]['command_source_nodes'],
                     10.0, 'the second source named in /diagnostics', launcher.describe)
    print(f'second controller: plant ERROR {error[0] - started:.2f} s after its exec: {line}')
    second.send_signal(signal.SIGINT)
    assert second.wait(30.0) == 0, second.describe()
    gone = time.monotonic()
    ok = watch.wait_status('/plant', 0, gone, 30.0, launcher.describe,
                           lambda v: v.get('command_sources') == '1')
    plant.wait_for_line('one motor command source again', 10.0, start=mark,
                        spin=probe.spin_once)
    print(f'second controller gone: plant OK {ok[0] - gone:.2f} s after its exit')
    assert plant.running() and controller.running(), launcher.describe()


def test_commands_answering_old_states_release_no_failsafe(
        launcher: Any, probe: Probe, install_exe: Any) -> None:
    """
    What a controller resumed after SIGSTOP sends: answers to states 0.47-0.49 s old.

    Injected by the probe (the only command source) while the plant holds the failsafe:
    they answer states older than command_timeout, are counted as stale_commands, and
    neither move the motors nor release the failsafe; a fresh answer releases it.
    """
    from sensor_msgs.msg import JointState
    watch = Watch(probe)
    launcher.start('plant', plant_args(install_exe))
    watch.wait_status('/plant', 1, 0.0, START_TIMEOUT, launcher.describe,
                      lambda v: v.get('failsafe') == 'true')
    publisher = probe.node.create_publisher(JointState, 'motor_command', 10)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, START_TIMEOUT,
                     "the plant to match the probe's motor_command", launcher.describe)
    probe.spin_for(0.3)

    def send(stamp_ns: int, volts: float) -> None:
        message = JointState(name=['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'],
                             effort=[volts] * 4)
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
        publisher.publish(message)
    latest_state = watch.imu[-1][1]
    for index in range(10):  # answers to states 0.49 .. 0.47 s old, as the queue was
        send(latest_state - round((0.49 - 0.002 * index) * NS), 9.0)
    sent = time.monotonic()
    report = watch.wait_status('/plant', 1, sent + 0.05, 10.0, launcher.describe,
                               lambda v: v.get('stale_commands') == '10')
    assert report[4]['failsafe'] == 'true' and report[4]['commands_received'] == '10', report
    hover = hover_voltage()
    held = [e for t, e in watch.rotors if t > sent + 0.05]
    assert held and all(e == (hover,) * 4 for e in held), 'old commands moved the motors'
    fresh = time.monotonic()
    send(watch.imu[-1][1], 6.5)  # answers the latest state
    ok = watch.wait_status('/plant', 0, fresh, 10.0, launcher.describe,
                           lambda v: v.get('failsafe') == 'false')
    print(f'old answers: 10 ignored as stale, failsafe held; a fresh one released it '
          f'{ok[0] - fresh:.3f} s after it was sent')


def test_lockstep_controller_sigkill_stall_is_warn_in_simulated_time(launcher: Any,
                                                                     probe: Probe,
                                                                     install_exe: Any
                                                                     ) -> None:
    """
    Lockstep, controller SIGKILLed: WARN while simulated time stands still, then OK again.

    The watchdog re-publishes the unanswered state every lockstep_timeout; that must not
    clear the warning. Every plant /diagnostics is stamped in simulated time (one time base
    per bag), equal to its own ``sim_time``.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    stamps = probe.record(DiagnosticArray, '/diagnostics', convert=lambda a: (
        a.status[0].name, a.header.stamp.sec * NS + a.header.stamp.nanosec,
        {kv.key: kv.value for kv in a.status[0].values}.get('sim_time')))
    watch = Watch(probe)
    plant = launcher.start('plant', plant_args(install_exe, 'time_mode:=lockstep',
                                               'min_subscribers:=2'))
    sim_args = ['--ros-args', '-p', 'use_sim_time:=true']
    controller = launcher.start('controller', controller_args(install_exe) + sim_args)
    watch.wait_status('/plant', 0, 0.0, START_TIMEOUT, launcher.describe,
                      lambda v: float(v['sim_time']) > 1.0)
    controller.proc.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    controller.wait(10.0)
    warn = watch.wait_status('/plant', 1, killed, 10.0, launcher.describe,
                             lambda v: v.get('lockstep_stalled') == 'true')
    probe.spin_for(2.5)  # about five re-publishes at lockstep_timeout 0.5 s
    after = [e for e in watch.diagnostics if e[0] > warn[0] and e[1] == '/plant']
    assert len(after) >= 2 and all(e[2] == 1 for e in after), \
        [(e[2:4], e[4]['command_source_nodes']) for e in after]
    assert {e[4]['sim_time'] for e in after} == {warn[4]['sim_time']}, 'time moved'
    assert int(after[-1][4]['lockstep_timeouts']) >= int(warn[4]['lockstep_timeouts']) + 3
    assert warn[3].startswith('lockstep stalled at t=')
    restarted = time.monotonic()
    launcher.start('controller 2', controller_args(install_exe) + sim_args)
    ok = watch.wait_status('/plant', 0, restarted, START_TIMEOUT, launcher.describe,
                           lambda v: v.get('lockstep_stalled') == 'false')
    probe.spin_until(lambda: float(watch.latest('/plant')[4]['sim_time'])
                     > float(warn[4]['sim_time']), 10.0, 'simulated time to move again',
                     launcher.describe)
    plant_stamps = [(stamp, sim_time) for name, stamp, sim_time in stamps
                    if name.startswith('/plant')]
    assert plant_stamps and all(abs(stamp / NS - float(sim_time)) < 1e-6
                                for stamp, sim_time in plant_stamps), plant_stamps[:5]
    # The controller (use_sim_time) stamps its own with its /clock time: simulated too.
    probe.spin_until(lambda: any(name.startswith('/controller') for name, _, _ in stamps),
                     10.0, "the controller's /diagnostics", launcher.describe)
    controller_stamps = [stamp for name, stamp, _ in stamps if name.startswith('/controller')]
    # The plant reports its sim_time once a wall second while lockstep runs on at several
    # simulated seconds per wall second: compare with a plant report taken after the
    # controller's stamps (a report older than them ran behind, seen once at 40 s vs < 39 s).
    latest_stamp = max(controller_stamps) / NS
    probe.spin_until(lambda: float(watch.latest('/plant')[4]['sim_time']) >= latest_stamp - 1.0,
                     10.0, "a plant report past the controller's stamps", launcher.describe)
    final_sim_time = float(watch.latest('/plant')[4]['sim_time'])
    assert controller_stamps and all(0 <= stamp / NS <= final_sim_time + 1.0
                                     for stamp in controller_stamps), \
        (controller_stamps, {name for name, _, _ in stamps})
    print(f'lockstep controller SIGKILL: WARN {warn[0] - killed:.2f} s after, stalled at '
          f't={warn[4]["sim_time"]} s through {len(after)} reports; new controller: OK '
          f'{ok[0] - restarted:.2f} s after exec; {len(plant_stamps)} plant /diagnostics, '
          'all stamped in simulated time')
    assert 'Traceback' not in plant.text(), plant.describe()


# -- SIGINT / SIGTERM ---------------------------------------------------------------------------
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_stops_every_process_cleanly(launcher: Any, probe: Probe, install_exe: Any,
                                            tmp_path: Path, sig: int) -> None:
    from quad_msgs_util.analysis.bag_series import read_bag_series
    bag = tmp_path / 'bag'
    watch = Watch(probe)
    recorder = launcher.start('recorder', record_args(install_exe, bag, 'imu', 'motor_command',
                                                      '/diagnostics'))
    plant, controller = fly(launcher, probe, install_exe, watch)
    for topic in ('/imu', '/motor_command', '/diagnostics'):
        recorder.wait_for_line(f'recording {topic} ', START_TIMEOUT, spin=probe.spin_once)
    probe.spin_for(1.0)
    name = signal.Signals(sig).name
    for process in (controller, plant, recorder):  # each one while the others still run
        sent = time.monotonic()
        process.send_signal(sig)
        code = process.wait(30.0)
        print(f'{process.name}: {name} -> exit {code} after {time.monotonic() - sent:.2f} s')
        assert code == 0, process.describe()
        assert 'Traceback' not in process.text(), process.describe()
    assert plant.find('plant stopped at t='), plant.describe()
    assert recorder.find(f'closed {bag}:'), recorder.describe()
    assert (bag / 'metadata.yaml').is_file()
    series = read_bag_series(bag)
    assert len(series.get('imu')) > RATE and len(series.get('motor_command')) > RATE
    assert series.diagnostics
    print(f'bag after {name}: {series.message_count} messages, imu {len(series.get("imu"))}, '
          f'motor_command {len(series.get("motor_command"))}')


# -- SIGKILL of the recorder --------------------------------------------------------------------
def test_recorder_sigkill_keeps_all_but_the_last_second(launcher: Any, probe: Probe,
                                                        install_exe: Any, tmp_path: Path
                                                        ) -> None:
    from quad_msgs_util.analysis.bag_series import read_bag_series
    bag = tmp_path / 'killed'
    watch = Watch(probe)
    plant, controller = fly(launcher, probe, install_exe, watch)
    recorder = launcher.start('recorder', record_args(install_exe, bag, 'imu', 'motor_command',
                                                      '/diagnostics'))
    for topic in ('/imu', '/motor_command'):
        recorder.wait_for_line(f'recording {topic} ', START_TIMEOUT, spin=probe.spin_once)
    probe.spin_for(4.0)
    killed_ns = probe.now_ns()
    recorder.proc.send_signal(signal.SIGKILL)
    recorder.wait(10.0)
    assert not (bag / 'metadata.yaml').exists()
    recover = launcher.run('recover', [install_exe('quad_msgs_util', 'record'), '--recover',
                                       str(bag)], 60.0)
    assert recover.proc.returncode == 0, recover.describe()
    series = read_bag_series(bag)
    recorded = np.sort(series.get('imu').t)  # s (float64: ~0.3 us resolution)
    cutoff = (killed_ns - NS) / NS
    seen = np.array([s / NS for _, s in watch.imu])
    seen = seen[(seen >= recorded[0]) & (seen <= cutoff)]
    index = np.clip(np.searchsorted(recorded, seen), 1, len(recorded) - 1)
    nearest = np.minimum(abs(recorded[index] - seen), abs(recorded[index - 1] - seen))
    missing = seen[nearest > 2e-6]
    kept_after = recorded[-1] - cutoff
    print(f'recorder SIGKILL: recovered {series.message_count} messages; {len(seen)} IMU '
          f'messages published up to 1 s before the kill, all there: {len(missing) == 0}; the '
          f'bag ends {kept_after:+.2f} s after kill - 1 s; {recover.stdout.splitlines()[0]}')
    assert len(seen) > 2 * RATE
    assert not len(missing), f'{len(missing)} IMU messages older than 1 s lost: {missing[:5]}'
    assert len(series.get('motor_command')) > 2 * RATE
