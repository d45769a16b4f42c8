"""
attitude_sim.launch.py without ROS launch installed (launch is not on PyPI).

- The composed overrides (quad_control.simulation.launch_overrides) are the file the
  launch passes to
  attitude_sim: keys ``/**/plant`` and ``/**/controller``, one deterministic file per
  namespace, rewritten (not accumulated) by a second launch.
- The launch file itself, loaded with stand-ins for the launch and launch_ros modules: the
  composed branch writes into the launch's log directory and leaves nothing in the temporary
  directory (the old one left an attitude_sim_*.yaml there every time).
- Precedence (issue 16): the parameters each node would end with, computed the way launch_ros
  jazzy hands them to the process (an includer's global params first as ``-p`` /
  ``--params-file``, then the node's own ``parameters`` in order; later wins): an includer's
  ``SetParameter(k1=0.07)`` wins over the package controller.yaml (it did not), and
  ``params_file:=`` replaces the package files.
"""

from __future__ import annotations

import glob
import os
import tempfile
import types
from typing import Any

from conftest import REPO_ROOT
from launch_stand_ins import Config, install_stand_ins, load_launch_file, Recorded
from quad_control.simulation.launch_overrides import (attitude_sim_overrides, overrides_path,
                                                      write_overrides)
import yaml

LAUNCH_FILE = os.path.join(REPO_ROOT, 'quad_control', 'launch', 'attitude_sim.launch.py')


def test_overrides_match_every_namespace():
    overrides = attitude_sim_overrides('lockstep', 'fuzzy', True)
    assert overrides == {
        '/**/plant': {'ros__parameters': {'time_mode': 'lockstep'}},
        '/**/controller': {'ros__parameters': {'controller': 'fuzzy', 'use_sim_time': True}},
    }


def test_one_file_per_namespace_rewritten_in_place(tmp_path):
    first = write_overrides(str(tmp_path), '/uav1', attitude_sim_overrides('realtime',
                                                                           'lyapunov', False))
    again = write_overrides(str(tmp_path), '/uav1', attitude_sim_overrides('lockstep',
                                                                           'lyapunov', True))
    other = write_overrides(str(tmp_path), '', attitude_sim_overrides('realtime', 'fuzzy',
                                                                      False))
    assert first == again == overrides_path(str(tmp_path), '/uav1')
    assert os.path.basename(first) == 'attitude_sim_uav1_overrides.yaml'
    assert os.path.basename(other) == 'attitude_sim_overrides.yaml'
    assert sorted(os.listdir(tmp_path)) == ['attitude_sim_overrides.yaml',
                                            'attitude_sim_uav1_overrides.yaml']
    with open(first, encoding='utf-8') as stream:
        assert yaml.safe_load(stream)['/**/plant']['ros__parameters']['time_mode'] == 'lockstep'


def _context(values: dict, global_params: list | None = None) -> types.SimpleNamespace:
    """Return a LaunchContext stand-in: the arguments' values, the includer's globals."""
    configurations = {} if global_params is None else {'global_params': global_params}
    return types.SimpleNamespace(perform_substitution=lambda c: values[c.args[0]],
                                 launch_configurations=configurations)


ARGUMENTS = {'time_mode': 'realtime', 'controller': 'lyapunov', 'use_sim_time': 'false',
             'namespace': '', 'composed': 'false', 'params_file': ''}


def _file_parameters(path: str) -> dict:
    with open(path, encoding='utf-8') as stream:
        content = yaml.safe_load(stream)
    merged: dict = {}
    for section in content.values():  # every key matches: /**, plant, controller
        merged.update(section['ros__parameters'])
    return merged


def _effective(node: Recorded, context: types.SimpleNamespace) -> dict:
    """Return the parameters launch_ros would give ``node``: globals, then its own, in order."""
    result: dict = {}
    own = node.kwargs['parameters']
    for item in context.launch_configurations.get('global_params', []) + own:
        if isinstance(item, tuple):
            result[item[0]] = item[1]
        elif isinstance(item, dict):
            result.update({k: context.perform_substitution(v) if isinstance(v, Config)
                           else v for k, v in item.items()})
        elif isinstance(item, Recorded):  # PathJoinSubstitution([FindPackageShare(p), ...])
            package, *parts = item.args[0]
            result.update(_file_parameters(os.path.join(REPO_ROOT, package.args[0], *parts)))
        else:
            result.update(_file_parameters(item))
    return result


def _launch(monkeypatch: Any, log_dir: str) -> types.ModuleType:
    install_stand_ins(monkeypatch, log_dir)
    return load_launch_file(LAUNCH_FILE, 'attitude_sim_launch')


def test_every_argument_is_declared_and_the_nodes_come_at_launch_time(tmp_path, monkeypatch):
    launch = _launch(monkeypatch, str(tmp_path))
    actions = launch.generate_launch_description().args[0]
    declared = {a.args[0] for a in actions if 'default_value' in a.kwargs}
    assert declared == set(ARGUMENTS)
    assert [a.kwargs['function'] for a in actions if 'function' in a.kwargs] == [launch._nodes]


def test_an_includers_set_parameter_wins_over_the_package_defaults(tmp_path, monkeypatch):
    launch = _launch(monkeypatch, str(tmp_path))
    plain = _context(ARGUMENTS)
    plant, controller = launch._nodes(plain)
    assert _effective(controller, plain)['k1'] == 0.05  # the package controller.yaml
    assert _effective(plant, plain)['time_mode'] == 'realtime'
    includer = _context(ARGUMENTS, [('k1', 0.07), ('use_sim_time', True),
                                    ('time_mode', 'lockstep')])
    plant, controller = launch._nodes(includer)
    assert _effective(controller, includer)['k1'] == 0.07
    assert _effective(controller, includer)['use_sim_time'] is True
    assert _effective(controller, includer)['k2'] == 0.05  # the rest stays the package's
    assert _effective(plant, includer)['time_mode'] == 'lockstep'
    assert _effective(plant, includer)['physics_step'] == 0.001


def test_an_includers_parameters_file_wins_too_and_keeps_its_order(tmp_path, monkeypatch):
    launch = _launch(monkeypatch, str(tmp_path))
    included = tmp_path / 'includer.yaml'
    included.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'k1': 0.09, 'k3': 0.4}}}))
    context = _context(ARGUMENTS, [('k1', 0.07), str(included), ('k3', 0.3)])
    _plant, controller = launch._nodes(context)
    effective = _effective(controller, context)
    assert (effective['k1'], effective['k3']) == (0.09, 0.3)


def test_params_file_replaces_the_package_defaults(tmp_path, monkeypatch):
    launch = _launch(monkeypatch, str(tmp_path))
    mine = tmp_path / 'mine.yaml'
    mine.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'k1': 0.11}},
        'plant': {'ros__parameters': {'physics_step': 0.002}}}))
    context = _context(dict(ARGUMENTS, params_file=str(mine)), [('k2', 0.12)])
    for node in launch._nodes(context):
        parameters = node.kwargs['parameters']
        assert parameters[0] == str(mine)
        assert not any(isinstance(p, Recorded) for p in parameters)  # no package file
    plant, controller = launch._nodes(context)
    assert _effective(controller, context)['k1'] == 0.11
    assert _effective(controller, context)['k2'] == 0.12
    assert 'k3' not in _effective(controller, context)  # the node's own default applies
    assert _effective(plant, context)['physics_step'] == 0.002


def test_composed_launch_writes_into_the_log_dir_and_leaves_no_temporary_file(
        tmp_path, monkeypatch):
    log_dir = tmp_path / 'launch_log'
    scratch = tmp_path / 'tmp'
    scratch.mkdir()
    monkeypatch.setenv('TMPDIR', str(scratch))
    monkeypatch.setattr(tempfile, 'tempdir', None)  # re-read TMPDIR
    launch = _launch(monkeypatch, str(log_dir))
    context = _context(dict(ARGUMENTS, time_mode='lockstep', controller='fuzzy',
                            use_sim_time='true', namespace='uav2', composed='true'),
                       [('k1', 0.07)])
    for _ in range(2):  # launching twice leaves one file, not two
        (node,) = launch._nodes(context)
    parameters = node.kwargs['parameters']
    assert [p.args[0][-1] for p in parameters[:2]] == ['plant.yaml', 'controller.yaml']
    assert parameters[2] == str(log_dir / 'attitude_sim_uav2_overrides.yaml')
    assert parameters[3:] == [{'k1': 0.07}]  # the includer's, after the package files
    assert _effective(node, context)['k1'] == 0.07
    assert os.listdir(log_dir) == ['attitude_sim_uav2_overrides.yaml']
    with open(parameters[2], encoding='utf-8') as stream:
        assert yaml.safe_load(stream) == attitude_sim_overrides('lockstep', 'fuzzy', True)
    assert os.listdir(scratch) == []
    assert not glob.glob(os.path.join(tempfile.gettempdir(), 'attitude_sim_*.yaml'))
