"""
``replay`` against live controllers: identical on our own lockstep recording, a report otherwise.

A 1 s roll step of our stack is recorded in lockstep over DDS
(quad_control.simulation.scenario_runner: recorder, controller and plant as processes, the
setpoint sent before the plant starts). Two fresh controllers are then started with the
scenario's parameters, one of them with k1 changed, each in its own namespace, and the
installed ``replay`` plays the bag against each:

* same parameters: every one of the 500 motor commands identical bit for bit, exit 0;
* k1 0.05 -> 0.07 with tolerance 0: exit 1; the first divergent step is step 1, the first
  after the setpoint is in (k1 damps the roll rate, which is exactly 0 at step 0 from rest),
  and every later step differs, while the reference it tracks is the recorded one at every
  step compared (the inputs were replayed as recorded: the difference is the law's).

And the failures: no controller in the namespace, or no answer to a step the recording has
one for (the controller refuses that imu), is one line and exit 3; SIGINT while it waits is one
line and exit 130; never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path
import signal
from typing import Any

import pytest
import ros_processes

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixture

STEPS = 500  # 1 s at 500 Hz
SCENARIO = {'name': 'replay_roll_step', 'description': 'roll step for the replay test',
            'controller': 'lyapunov', 'gains': [0.05, 0.05, 0.5], 'duration': 1.0,
            'setpoint_deg': [10.0, 0.0, 0.0], 'time_mode': 'lockstep'}
REPLAY_TIMEOUT = 120.0


def record(scenario: Any, tmp_path: Path, ros_env: dict[str, str],
           monkeypatch: pytest.MonkeyPatch) -> str:
    """Record ``scenario`` in lockstep over DDS (the runner's processes); return the bag."""
    from quad_control.simulation.scenario_runner import ScenarioRun

    for name in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(name, ros_env[name])
    return ScenarioRun(scenario, str(tmp_path / 'run')).run()


def controller_args(scenario: Any, namespace: str, **changes: object) -> list[str]:
    """Return the controller's --ros-args: the run's parameters (with ``changes``), a namespace."""
    from quad_control.simulation.scenario_runner import _parameter_args, controller_parameters

    parameters = {**controller_parameters(scenario, lockstep=True), **changes}
    return [*_parameter_args(parameters), '-r', f'__ns:={namespace}']


def assert_clean(process: Any) -> None:
    """No traceback in the output of ``process``."""
    assert 'Traceback' not in process.text(), process.describe()


def test_replay_is_identical_on_our_recording_and_reports_a_changed_gain(
        launcher: Any, install_exe: Any, ros_env: dict[str, str], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from quad_control.simulation.scenario import scenario_from_mapping

    scenario = scenario_from_mapping(dict(SCENARIO), 'replay test')
    # The controllers under test start while the run is recorded (they take seconds). In
    # their own namespaces they see none of its topics but the absolute /clock, which only
    # sets their clock: their answers follow the stamps.
    controller = install_exe('quad_control', 'controller_node')
    same = launcher.start('same', [controller, *controller_args(scenario, '/same')])
    changed = launcher.start('changed', [controller, *controller_args(scenario, '/changed',
                                                                      k1=0.07)])
    bag = record(scenario, tmp_path, ros_env, monkeypatch)
    for process in (same, changed):
        process.wait_for_line('controller lyapunov', 60.0)
    replay = install_exe('quad_control', 'replay')
    reports = {name: tmp_path / f'{name}.json' for name in ('same', 'changed')}
    runs = {name: launcher.start(f'replay {name}', [
        replay, str(bag), '--namespace', f'/{name}', '--json', str(reports[name])])
        for name in reports}
    codes = {name: run.wait(REPLAY_TIMEOUT) for name, run in runs.items()}
    for run in runs.values():
        assert_clean(run)
        print(run.stdout.strip())

    assert codes['same'] == 0, runs['same'].describe()
    assert runs['same'].stdout.strip() == (f'replay: identical: {STEPS} steps, every velocity '
                                           'and effort bit for bit')
    result = json.loads(reports['same'].read_text())
    assert result['identical'] and result['identical_steps'] == STEPS
    assert result['steps'] == STEPS and result['inputs'] == 1  # the setpoint, before step 0
    assert result['controller_parameters']['k1'] == '0.05'
    assert result['reference']['differing_steps'] == 0, result['reference']
    assert result['reference']['compared_steps'] > STEPS // 2, result['reference']

    assert codes['changed'] == 1, runs['changed'].describe()
    result = json.loads(reports['changed'].read_text())
    assert result['controller_parameters']['k1'] == '0.07'
    # the reference the changed controller tracked is the recorded one: the inputs were
    # replayed as recorded, so the differences are the law's
    assert result['reference']['differing_steps'] == 0, result['reference']
    assert result['tolerance_exceeded'] and not result['identical']
    assert result['compared_steps'] == STEPS and result['missing_steps'] == 0
    assert result['first_divergence']['step'] == 1, result['first_divergence']
    assert result['identical_steps'] == 1  # step 0 only: the roll rate is 0 there
    velocity = {rotor: d['max_abs'] for rotor, d in result['difference']['velocity'].items()}
    # a roll step: k1 acts on the roll torque, i.e. on rotors 2 and 4 of the + frame only
    assert velocity['rotor_2'] > 0 and velocity['rotor_4'] > 0, velocity
    assert velocity['rotor_1'] == velocity['rotor_3'] == 0.0, velocity
    assert 'first at step 1 (t=0.002 s' in runs['changed'].stdout
    assert_clean(same)
    assert_clean(changed)


def test_no_controller_a_refused_step_and_sigint_are_one_line(
        launcher: Any, install_exe: Any, tmp_path: Path) -> None:
    from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
    from quad_msgs_util.ros.cdr_codec import ImuEncoder, JointStateEncoder

    # Started first (it takes seconds): the controller that will refuse step 1.
    refusing = launcher.start('refusing', [install_exe('quad_control', 'controller_node'),
                                           '--ros-args', '-r', '__ns:=/refusing'])
    # Three steps, all answered in the "recording"; step 1's quaternion has norm 0.5, which
    # the controller refuses (norm 1 +- 0.1), so no answer comes for it.
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu', [offered_qos()])
    writer.add_topic('/motor_command', 'sensor_msgs/msg/JointState', [offered_qos()])
    imu = ImuEncoder('base_link')
    rotors = JointStateEncoder(('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'))
    for k, quaternion in enumerate([(0, 0, 0, 1), (0, 0, 0, 0.5), (0, 0, 0, 1)]):
        t = k * 2_000_000
        writer.write('/imu', t, imu.encode(t, quaternion, (0, 0, 0), (0, 0, 9.81)))
        writer.write('/motor_command', t, rotors.encode(t, [1.0] * 4, [1.0] * 4))
    writer.close()
    replay = install_exe('quad_control', 'replay')
    # The three runs overlap where they can (each spends seconds importing).
    waiting = launcher.start('interrupted', [replay, str(bag), '--namespace', '/nobody',
                                             '--wait', '60'])
    absent = launcher.run('no controller', [replay, str(bag), '--namespace', '/nobody',
                                            '--wait', '1'], timeout=REPLAY_TIMEOUT)
    lines = absent.stderr.strip().splitlines()
    assert absent.proc.returncode == 3, absent.describe()
    assert lines[-1].startswith('replay: error: no controller: service '
                                '/nobody/controller/get_parameters not found within 1 s'), \
        absent.describe()
    assert_clean(absent)

    waiting.wait_for_line('waiting for the controller', 60.0)
    waiting.proc.send_signal(signal.SIGINT)
    assert waiting.wait(15.0) == 130, waiting.describe()
    assert waiting.stderr.strip().splitlines()[-1] == ('replay: interrupted while waiting for '
                                                       'the controller and replaying')
    assert_clean(waiting)

    refusing.wait_for_line('controller lyapunov', 60.0)
    refused = launcher.run('refused step', [replay, str(bag), '--namespace', '/refusing',
                                            '--step-timeout', '1'], timeout=REPLAY_TIMEOUT)
    assert refused.proc.returncode == 3, refused.describe()
    assert refused.stderr.strip().splitlines()[-1] == (
        'replay: error: no /refusing/motor_command answering imu stamped 0.002000 s (step 1 '
        'of 3) within 1 s: the controller stopped, or refused that imu'), refused.describe()
    assert_clean(refused)
    assert_clean(refusing)
