"""
multi_vehicle_lockstep.launch.py without ROS launch installed (launch is not on PyPI).

The launch file is loaded with stand-ins for the launch and launch_ros modules (as
test_launch_file.py does for attitude_sim.launch.py) and its nodes built for a given set of
arguments. Shown:

- every argument is declared, the nodes come at launch time (their number is an argument);
- ``vehicles:=4``: one lockstep_coordinator (on_exit: shut the launch down) whose ``vehicles``
  are the four namespaces, and per namespace a plant and a controller with the remappings and
  parameters the coordinator needs, the same as test_multi_vehicle_lockstep.py starts them with:
  the plant's ``/clock`` to ``plant_clock`` (quad_plant.lockstep_parameters.PLANT_CLOCK_TOPIC),
  ``time_mode: lockstep``, ``min_subscribers: 2``; the controller's ``motor_command`` to the
  coordinator's ``pending_motor_command``, ``use_sim_time: true``;
- an including launch's parameters come last (they win), ``params_file`` replaces the package
  files; a bad ``vehicles`` or ``prefix`` is a one-line error.
"""

from __future__ import annotations

import os
import types
from typing import Any

from conftest import REPO_ROOT
from launch_stand_ins import Config, install_stand_ins, load_launch_file, Recorded
import pytest
from quad_plant.lockstep_parameters import PENDING_TOPIC, PLANT_CLOCK_TOPIC, SPECS

LAUNCH_FILE = os.path.join(REPO_ROOT, 'quad_control', 'launch',
                           'multi_vehicle_lockstep.launch.py')
ARGUMENTS = {'vehicles': '4', 'prefix': 'v', 'controller': 'lyapunov', 'max_sim_time': '5.0',
             'params_file': ''}


@pytest.fixture
def launch(monkeypatch: Any) -> types.ModuleType:
    """Load the launch file with minimal launch / launch_ros stand-ins."""
    install_stand_ins(monkeypatch)
    return load_launch_file(LAUNCH_FILE, 'multi_vehicle_lockstep_launch')


def _context(values: dict, global_params: Any = None) -> types.SimpleNamespace:
    """Return a LaunchContext stand-in: the arguments' values, the includer's globals."""
    configurations = {} if global_params is None else {'global_params': global_params}
    return types.SimpleNamespace(perform_substitution=lambda c: values[c.args[0]],
                                 launch_configurations=configurations)


def _own(node: Recorded, context: types.SimpleNamespace) -> dict:
    """Merge the node's dict parameters in order (files left out), substitutions performed."""
    merged: dict = {}
    for item in node.kwargs['parameters']:
        if isinstance(item, dict):
            merged.update({k: context.perform_substitution(v) if isinstance(v, Config) else v
                           for k, v in item.items()})
    return merged


def test_every_argument_is_declared_and_the_nodes_come_at_launch_time(launch: Any) -> None:
    actions = launch.generate_launch_description().args[0]
    assert {a.args[0] for a in actions if 'default_value' in a.kwargs} == set(ARGUMENTS)
    assert [a.kwargs['function'] for a in actions if 'function' in a.kwargs] == [launch._nodes]


def test_four_vehicles_and_one_coordinator_wired_as_the_coordinator_needs(launch: Any) -> None:
    context = _context(ARGUMENTS)
    coordinator, *vehicles = launch._nodes(context)
    assert (coordinator.kwargs['package'], coordinator.kwargs['executable']) == (
        'quad_plant', 'lockstep_coordinator')
    assert 'on_exit' in coordinator.kwargs
    names = ['v0', 'v1', 'v2', 'v3']
    assert _own(coordinator, context) == {'vehicles': names, 'max_sim_time': 5.0}
    assert SPECS['pending_topic'].default == PENDING_TOPIC
    plants = [n for n in vehicles if n.kwargs['executable'] == 'plant_node']
    controllers = [n for n in vehicles if n.kwargs['executable'] == 'controller_node']
    assert len(plants) == len(controllers) == 4 and len(vehicles) == 8
    for name, plant, controller in zip(names, plants, controllers):
        assert plant.kwargs['namespace'] == controller.kwargs['namespace'] == name
        assert plant.kwargs['remappings'] == [('/clock', PLANT_CLOCK_TOPIC)]
        assert controller.kwargs['remappings'] == [('motor_command', PENDING_TOPIC)]
        assert _own(plant, context) == {'time_mode': 'lockstep', 'min_subscribers': 2,
                                        'max_sim_time': 5.0}
        assert _own(controller, context) == {'controller': 'lyapunov', 'use_sim_time': True}
        files = [p for p in plant.kwargs['parameters'] if isinstance(p, Recorded)]
        assert [f.args[0][1:] for f in files] == [['config', 'plant.yaml']]


def test_an_includer_wins_and_params_file_replaces_the_package_files(launch: Any) -> None:
    context = _context(dict(ARGUMENTS, vehicles='2', prefix='uav', params_file='/my.yaml'),
                       [('lockstep_timeout', 2.0), '/fleet.yaml'])
    for node in launch._nodes(context):
        parameters = node.kwargs['parameters']
        assert parameters[-2:] == [{'lockstep_timeout': 2.0}, '/fleet.yaml']
        if node.kwargs['executable'] != 'lockstep_coordinator':
            assert parameters[0] == '/my.yaml'
            assert node.kwargs['namespace'] in ('uav0', 'uav1')


@pytest.mark.parametrize('arguments, reason', [
    ({'vehicles': '0'}, 'launch argument vehicles = '), ({'vehicles': 'four'}, 'whole number'),
    ({'vehicles': '65'}, '1 to 64'), ({'prefix': '0v'}, 'launch argument prefix = '),
    ({'prefix': 'v/x'}, 'namespace token'), ({'prefix': ''}, 'launch argument prefix'),
])
def test_bad_arguments_are_one_line_errors(launch: Any, arguments: dict, reason: str) -> None:
    with pytest.raises(ValueError, match=reason) as error:
        launch._nodes(_context(dict(ARGUMENTS, **arguments)))
    assert '\n' not in str(error.value)
