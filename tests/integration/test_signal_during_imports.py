"""
A stop signal while a node executable is still importing is a clean stop (issue 16).

The node executables' console scripts call quad_plant.entry_points / quad_control.entry_points,
which install the node runtime's stop handler before importing rclpy and the node. Here a
meta-path hook sends SIGINT to the process at the moment ``rclpy`` is first imported, inside
the entry point's import of the node: the process exits 0 at once, with no traceback and
without starting the node. The same hook in front of the node module's plain ``main`` (what
the console scripts called before) shows what that window gave: a KeyboardInterrupt traceback.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

#: Sends SIGINT to this process when rclpy is first imported, then runs ``CALL``.
KICK = """
import importlib.abc, os, signal, sys
class Kick(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == 'rclpy':
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Kick())
{call}
"""

ENTRY_POINTS = {
    'plant_node': 'from quad_plant.entry_points import plant_node as main',
    'lockstep_coordinator': 'from quad_plant.entry_points import lockstep_coordinator as main',
    'controller_node': 'from quad_control.entry_points import controller_node as main',
    'attitude_sim': 'from quad_control.entry_points import attitude_sim as main',
    'example_position_controller':
        'from quad_control.entry_points import example_position_controller as main',
}


def _run(call: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    code = KICK.format(call=call + '\nsys.exit(main())')
    return subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize('executable', sorted(ENTRY_POINTS))
def test_sigint_during_the_imports_is_a_clean_stop(executable: str, ros_env) -> None:
    done = _run(ENTRY_POINTS[executable], ros_env)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output, output
    assert '[INFO]' not in output, output  # stopped before any node started


def test_the_plain_main_had_no_handler_in_that_window(ros_env) -> None:
    done = _run('from quad_plant.plant_node import main', ros_env)
    assert done.returncode != 0 and 'KeyboardInterrupt' in done.stderr, done.stderr[-2000:]


def test_the_installed_node_executables_use_the_entry_points() -> None:
    from importlib.metadata import entry_points
    scripts = {e.name: e.value for e in entry_points(group='console_scripts')
               if e.name in ENTRY_POINTS}
    assert scripts == {name: ENTRY_POINTS[name].split()[1] + ':' + ENTRY_POINTS[name].split()[3]
                       for name in ENTRY_POINTS}
