"""
The ``setpoint`` and ``trajectory`` CLIs say "sent" only when the controller gets the message.

They publish once to the controller's best-effort reader. Publishing as soon as the writer
has matched the reader (``ros2 topic pub --once -w 1``), or a fixed 0.5 s later (the old
quad_msgs_util.cli.one_shot_publisher), loses the message whenever the reader's side of
discovery comes later: its participant has not yet read our writer's announcement and drops
what the writer sends. That is rare on an idle host and common on a loaded one. Here it is
forced: a hook in the CLI process stops the controller (SIGSTOP) at the moment the CLI's
writer first sees it matched, and a helper process resumes it 1.5 s later, longer than the
old CLI took to publish, linger and exit. Whenever the controller had not yet read the
writer's announcement at that moment, the old CLI's message was lost: 4 of 8 runs in a trial,
"sent" and exit 0 every time. Five setpoint runs and a trajectory run, each against a
controller of its own, run at once here; every controller must log its message.

Also: no subscriber is a one-line error and exit 1 within ``--wait``, and a reliable reader
(a probe subscription) gets the setpoint, acknowledged.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any

import pytest
import ros_processes
from ros_processes import Probe, topic_pub_qos

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

FREEZE = 1.5  # s the controller is stopped from the CLI's first match on
START = 60.0  # s: a controller's start-up on a loaded 2-core machine
CHILD = r"""
import importlib, os, signal, subprocess, sys
from rclpy.publisher import Publisher

count, frozen = Publisher.get_subscription_count, []


def hooked(self):
    matched = count(self)
    if matched and not frozen:  # the writer's side of discovery is done: stop the reader now
        frozen.append(1)
        pid, seconds = int(os.environ['FREEZE_PID']), os.environ['FREEZE_SECONDS']
        os.kill(pid, signal.SIGSTOP)
        subprocess.Popen([sys.executable, '-c', 'import os, signal, sys, time; '
                          'time.sleep(float(sys.argv[2])); os.kill(int(sys.argv[1]), 18)',
                          str(pid), seconds], start_new_session=True)
        print(f'froze the subscriber for {seconds} s', file=sys.stderr, flush=True)
    return matched


Publisher.get_subscription_count = hooked
module, sys.argv = sys.argv[1], sys.argv[2:]
sys.exit(importlib.import_module(module).main())
"""


def _cli(launcher: Any, install_exe: Any, name: str, args: list[str], ns: str,
         freeze_pid: int = 0) -> Any:
    """Start a CLI: the installed one, or its main with the freezing hook."""
    ros = ['--ros-args', '-r', f'__ns:={ns}']
    if not freeze_pid:
        return launcher.start(name, [install_exe('quad_control', name), *args, *ros])
    env = dict(launcher.env, FREEZE_PID=str(freeze_pid), FREEZE_SECONDS=str(FREEZE))
    return launcher.start(name, [sys.executable, '-c', CHILD, f'quad_control.cli.{name}',
                                 name, *args, *ros], env)


def test_readers_late_to_match_still_get_the_setpoints_and_the_trajectory(
        launcher: Any, install_exe: Any) -> None:
    """Five setpoint runs and a trajectory run, each to a controller of its own, at once."""
    rolls = ('0.110000', '0.120000', '0.130000', '0.140000', '0.150000')
    controllers = [launcher.start(f'controller {n}', [
        install_exe('quad_control', 'controller_node'), '--ros-args', '-r', f'__ns:=/late{n}'])
        for n in range(len(rolls) + 1)]
    for controller in controllers:
        controller.wait_for_line('controller lyapunov', START)
    try:
        clis = [_cli(launcher, install_exe, 'setpoint', ['--roll', roll], f'/late{n}',
                     controllers[n].proc.pid) for n, roll in enumerate(rolls)]
        clis.append(_cli(launcher, install_exe, 'trajectory', [
            '--amplitude', '0.1', '0', '0', '--frequency', '1', '0', '0', '--duration', '2'],
            f'/late{len(rolls)}', controllers[-1].proc.pid))
        expected = [(f'^sent roll {roll} ', f'setpoint accepted: roll {roll} ')
                    for roll in rolls] + [('^sent 41 points', 'trajectory accepted: 41 points')]
        for cli, controller, (sent, accepted) in zip(clis, controllers, expected):
            assert cli.wait(START) == 0, cli.describe()
            assert cli.find('froze the subscriber') and cli.find(sent), cli.describe()
            controller.wait_for_line(accepted, 10.0, hint=f'{cli.name} said: {sent}')
    finally:
        for controller in controllers:
            os.kill(controller.proc.pid, signal.SIGCONT)


def test_no_subscriber_is_one_error_line_and_exit_1(launcher: Any, install_exe: Any) -> None:
    cli = _cli(launcher, install_exe, 'setpoint', ['--roll', '0.1', '--wait', '1'], '/nobody')
    cli.wait(START)
    lines = [line for line in cli.stderr.splitlines() if line.strip()]
    assert cli.returncode == 1, cli.describe()
    assert lines == ['error: no subscriber on /nobody/attitude_setpoint within 1 s'], \
        cli.describe()


def test_a_reliable_reader_gets_the_setpoint(launcher: Any, install_exe: Any,
                                             probe: Probe) -> None:
    from geometry_msgs.msg import Vector3Stamped
    received = probe.record(Vector3Stamped, '/reliable/attitude_setpoint', topic_pub_qos())
    cli = launcher.run('setpoint', [install_exe('quad_control', 'setpoint'), '--roll', '0.2',
                                    '--ros-args', '-r', '__ns:=/reliable'], START,
                       spin=probe.spin_once)
    assert cli.returncode == 0 and cli.find('^sent roll 0.200000 '), cli.describe()
    probe.spin_until(lambda: bool(received), 5.0, 'the acknowledged setpoint on the probe')
    probe.spin_for(0.2)
    assert [m.vector.x for m in received] == [0.2], received  # one copy: reliable readers
