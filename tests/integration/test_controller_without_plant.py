"""
The controller needs no simulator (issue 11, section 5): quad_plant absent, it still runs.

A user who flies our controller on a real vehicle, or in a stack with another simulator, must
not need our plant. Three checks:

- statically, no module of quad_control imports quad_plant except quad_control.simulation,
  quad_control.study (tuning and Monte Carlo studies fly the simulator) and the two CLIs that
  drive the simulation (cli.run_scenario, cli.certify);
- in a Python where importing quad_plant raises ImportError, every other module of
  quad_control imports and each law computes finite motor voltages;
- ``controller_node`` started that way answers an imu with a motor_command and stops on SIGINT.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path
import signal
import subprocess
import sys

from ros_processes import launcher, probe  # noqa: F401 - fixtures
from sensor_msgs.msg import Imu, JointState

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / 'quad_control' / 'quad_control'
#: The modules allowed to import quad_plant: they run plant and controller together.
SIMULATOR_USERS = ('quad_control.simulation', 'quad_control.study',
                   'quad_control.cli.run_scenario', 'quad_control.cli.certify')

#: Run first in the child Python: importing quad_plant (or any submodule) raises ImportError.
BLOCK_PLANT = """
import importlib.abc, sys
class _NoPlant(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == 'quad_plant' or name.startswith('quad_plant.'):
            raise ImportError(f'{name}: blocked (the controller must not need the simulator)')
        return None
sys.meta_path.insert(0, _NoPlant())
"""

CORE_RUN = BLOCK_PLANT + """
import importlib, math, pkgutil
import quad_control
allowed = %r
for info in pkgutil.walk_packages(quad_control.__path__, 'quad_control.'):
    if not info.name.startswith(allowed):
        importlib.import_module(info.name)
from quad_control.attitude_controller import AttitudeController, LAWS
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
vehicle = load_vehicle(default_vehicle_file())
for law in LAWS:
    controller = AttitudeController(vehicle, law)
    state = AttitudeState(0.0, 0.05, -0.02, 0.01, 0.0, 0.0, 0.0)
    out = controller.update(state, AttitudeReference())
    assert all(math.isfinite(v) for v in out.voltages), (law, out)
print('core ok', ' '.join(LAWS))
assert 'quad_plant' not in sys.modules
""" % (SIMULATOR_USERS,)

NODE_RUN = BLOCK_PLANT + """
from quad_control.controller_node import main
sys.exit(main(sys.argv[1:]))
"""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def test_only_the_simulation_tools_import_quad_plant() -> None:
    offenders = []
    for path in sorted(PACKAGE.rglob('*.py')):
        module = _module_name(path)
        if module.startswith(SIMULATOR_USERS):
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ''] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f'{module}:{node.lineno} imports {name}' for name in names
                          if name == 'quad_plant' or name.startswith('quad_plant.')]
    assert not offenders, '\n'.join(offenders)
    assert len(list(PACKAGE.rglob('*.py'))) > 30  # the scan saw the package


def test_controller_core_runs_without_quad_plant() -> None:
    done = subprocess.run([sys.executable, '-c', CORE_RUN], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith('core ok lyapunov fuzzy'), done.stdout


def test_controller_node_answers_without_quad_plant(launcher, probe) -> None:  # noqa: F811
    node = launcher.start('controller', [sys.executable, '-c', NODE_RUN, '--ros-args',
                                         '-p', 'controller:=lyapunov'])
    commands = probe.record(JointState, 'motor_command', convert=lambda m: list(m.effort))
    publisher = probe.node.create_publisher(Imu, 'imu', 10)
    probe.spin_until(lambda: publisher.get_subscription_count() >= 1, 60.0,
                     'the controller subscribing imu', node.describe)

    def answered() -> bool:
        imu = Imu()
        imu.header.stamp = probe.node.get_clock().now().to_msg()
        imu.header.frame_id = 'base_link'
        imu.orientation.w = 1.0
        publisher.publish(imu)
        return bool(commands)
    probe.spin_until(answered, 30.0, 'a motor_command answering an imu', node.describe)
    assert len(commands[0]) == 4 and all(math.isfinite(v) for v in commands[0])
    node.send_signal(signal.SIGINT)
    assert node.wait(20.0) == 0, node.describe()
    assert 'Traceback' not in node.describe()
    assert 'blocked' not in node.text(), node.describe()
