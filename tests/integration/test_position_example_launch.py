"""
position_example.launch.py without ROS launch installed (launch is not on PyPI).

The launch file is loaded with stand-ins for the launch and launch_ros modules, as
tests/integration/test_launch_file.py does for attitude_sim.launch.py, and its node actions are
built the way launch would at launch time: three nodes in one namespace (the free-flight plant,
the controller, the example), ``use_sim_time`` exactly in lockstep, the waypoints argument
parsed to floats (a bad one is a one-line error), an including launch's parameters last (they
win).
"""

from __future__ import annotations

import os
import types
from typing import Any

from conftest import REPO_ROOT
from launch_stand_ins import install_stand_ins, load_launch_file, Recorded
import pytest

LAUNCH_FILE = os.path.join(REPO_ROOT, 'quad_control', 'launch', 'position_example.launch.py')
#: The mission of tests/integration/test_position_example.py: the launch's default.
WAYPOINTS = [1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.5, 0.5, 0.0, 0.0, 1.0, 0.0]
ARGUMENTS = {'namespace': 'uav1', 'time_mode': 'realtime', 'controller': 'pid',
             'waypoints': None}


@pytest.fixture(name='launch')
def launch_fixture(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """Return the launch file loaded with stand-in launch / launch_ros modules."""
    install_stand_ins(monkeypatch)
    return load_launch_file(LAUNCH_FILE, 'position_example_launch')


def _context(launch: types.ModuleType, global_params: Any = None,
             **values: str) -> types.SimpleNamespace:
    """Return a LaunchContext stand-in: the arguments' values, the includer's globals."""
    arguments = {**ARGUMENTS, 'waypoints': launch.DEFAULT_WAYPOINTS, **values}
    configurations = {} if global_params is None else {'global_params': global_params}
    return types.SimpleNamespace(perform_substitution=lambda c: arguments[c.args[0]],
                                 launch_configurations=configurations)


def _own(node: Recorded) -> dict:
    """Return the dict entries of a node's parameters merged (later wins), files left out."""
    merged: dict = {}
    for item in node.kwargs['parameters']:
        if isinstance(item, dict):
            merged.update(item)
    return merged


def test_the_arguments_are_declared_and_the_nodes_come_at_launch_time(launch):
    actions = launch.generate_launch_description().args[0]
    defaults = {a.args[0]: a.kwargs['default_value'] for a in actions
                if 'default_value' in a.kwargs}
    assert defaults == {'namespace': '', 'time_mode': 'realtime', 'controller': 'pid',
                        'waypoints': launch.DEFAULT_WAYPOINTS}
    assert [a.kwargs['function'] for a in actions if 'function' in a.kwargs] == [launch._nodes]
    assert launch.launch_waypoints(launch.DEFAULT_WAYPOINTS) == WAYPOINTS


@pytest.mark.parametrize('time_mode', ['realtime', 'lockstep'])
def test_plant_controller_and_example_in_one_namespace(launch, time_mode):
    plant, controller, example = launch._nodes(_context(launch, time_mode=time_mode))
    assert [(n.kwargs['package'], n.kwargs['executable'], n.kwargs['name'])
            for n in (plant, controller, example)] == [
        ('quad_plant', 'plant_node', 'plant'), ('quad_control', 'controller_node', 'controller'),
        ('quad_control', 'example_position_controller', 'position_controller')]
    for node in (plant, controller, example):
        assert node.kwargs['namespace'].args == ('namespace',)
        assert isinstance(node.kwargs['on_exit'], Recorded)  # Shutdown(): one exits, all do
    assert _own(plant) == {'mode': 'free_flight', 'time_mode': time_mode}
    lockstep = time_mode == 'lockstep'
    assert _own(controller)['use_sim_time'] is lockstep
    assert _own(controller)['controller'].args == ('controller',)
    assert _own(example) == {'waypoints': WAYPOINTS, 'use_sim_time': lockstep}
    # The package files first, so that this launch's values win over them.
    for node, package, name in ((plant, 'quad_plant', 'plant.yaml'),
                                (controller, 'quad_control', 'controller.yaml')):
        first = node.kwargs['parameters'][0]
        assert first.args[0][0].args == (package,) and first.args[0][1:] == ['config', name]


def test_an_includers_parameters_come_last(launch):
    context = _context(launch, global_params=[('max_tilt', 0.2), '/tmp/includer.yaml'])
    for node in launch._nodes(context):
        assert node.kwargs['parameters'][-2:] == [{'max_tilt': 0.2}, '/tmp/includer.yaml']


def test_whole_numbers_are_taken_as_floats(launch):
    example = launch._nodes(_context(launch, waypoints='[1, 2, 3, 0]'))[2]
    assert _own(example)['waypoints'] == [1.0, 2.0, 3.0, 0.0]
    assert all(isinstance(v, float) for v in _own(example)['waypoints'])


@pytest.mark.parametrize('values, says', [
    ({'waypoints': '[1.0, 2.0, 3.0]'}, 'launch argument waypoints: 3 numbers: must be x, y, z'),
    ({'waypoints': 'up and away'}, "launch argument waypoints = 'up and away': must be a list"),
    ({'waypoints': '[1.0, 2.0, 3.0, .nan]'}, 'launch argument waypoints: waypoint 0 yaw = nan'),
    ({'waypoints': '[true, 2.0, 3.0, 0.0]'}, 'launch argument waypoints = '),
    ({'waypoints': '[[1.0], 2.0, 3.0, 0.0]'}, 'launch argument waypoints: waypoint 0 x = [1.0]'),
    ({'time_mode': 'fast'}, "launch argument time_mode = 'fast': must be one of realtime, "),
])
def test_a_bad_argument_is_a_one_line_error(launch, values, says):
    with pytest.raises(ValueError) as error:
        launch._nodes(_context(launch, **values))
    assert str(error.value).startswith(says) and '\n' not in str(error.value), str(error.value)
