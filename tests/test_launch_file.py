"""
attitude_sim.launch.py without ROS launch installed (launch is not on PyPI).

- The composed overrides (quad_control.launch_overrides) are the file the launch passes to
  attitude_sim: keys ``/**/plant`` and ``/**/controller``, one deterministic file per
  namespace, rewritten (not accumulated) by a second launch.
- The launch file itself, loaded with stand-ins for the launch and launch_ros modules: the
  composed branch writes into the launch's log directory and leaves nothing in the temporary
  directory (the old one left an attitude_sim_*.yaml there every time).
"""

from __future__ import annotations

import glob
import importlib.util
import os
import sys
import tempfile
import types
from typing import Any

from conftest import REPO_ROOT
from quad_control.launch_overrides import (attitude_sim_overrides, overrides_path,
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


class _Recorded:
    """Stand-in for any launch action or substitution: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args = args
        self.kwargs = kwargs


class _Config(_Recorded):
    """LaunchConfiguration stand-in: performs to the value the test gives."""


def _stub_launch_modules(monkeypatch: Any, log_dir: str) -> None:
    """Install minimal launch / launch_ros modules: what attitude_sim.launch.py imports."""
    modules = {name: types.ModuleType(name) for name in (
        'launch', 'launch.actions', 'launch.conditions', 'launch.logging',
        'launch.substitutions', 'launch_ros', 'launch_ros.actions', 'launch_ros.substitutions')}
    modules['launch'].LaunchContext = object
    modules['launch'].LaunchDescription = _Recorded
    for name in ('DeclareLaunchArgument', 'OpaqueFunction', 'Shutdown'):
        setattr(modules['launch.actions'], name, _Recorded)
    modules['launch.conditions'].IfCondition = _Recorded
    modules['launch.conditions'].UnlessCondition = _Recorded
    modules['launch.logging'].launch_config = types.SimpleNamespace(log_dir=log_dir)
    modules['launch.substitutions'].LaunchConfiguration = _Config
    modules['launch.substitutions'].PathJoinSubstitution = _Recorded
    modules['launch_ros.actions'].Node = _Recorded
    modules['launch_ros.substitutions'].FindPackageShare = _Recorded
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)


def _load_launch_file() -> types.ModuleType:
    spec = importlib.util.spec_from_file_location('attitude_sim_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_composed_launch_writes_into_the_log_dir_and_leaves_no_temporary_file(
        tmp_path, monkeypatch):
    log_dir = tmp_path / 'launch_log'
    scratch = tmp_path / 'tmp'
    scratch.mkdir()
    monkeypatch.setenv('TMPDIR', str(scratch))
    monkeypatch.setattr(tempfile, 'tempdir', None)  # re-read TMPDIR
    _stub_launch_modules(monkeypatch, str(log_dir))
    launch = _load_launch_file()
    description = launch.generate_launch_description()
    opaque = [a for a in description.args[0] if a.kwargs.get('function') is launch._composed]
    assert len(opaque) == 1
    values = {'time_mode': 'lockstep', 'controller': 'fuzzy', 'use_sim_time': 'true',
              'namespace': 'uav2'}
    context = types.SimpleNamespace(perform_substitution=lambda c: values[c.args[0]])
    for _ in range(2):  # launching twice leaves one file, not two
        (node,) = launch._composed(context, 'plant.yaml', 'controller.yaml')
    parameters = node.kwargs['parameters']
    assert parameters[:2] == ['plant.yaml', 'controller.yaml']
    assert parameters[2] == str(log_dir / 'attitude_sim_uav2_overrides.yaml')
    assert os.listdir(log_dir) == ['attitude_sim_uav2_overrides.yaml']
    with open(parameters[2], encoding='utf-8') as stream:
        assert yaml.safe_load(stream) == attitude_sim_overrides('lockstep', 'fuzzy', True)
    assert os.listdir(scratch) == []
    assert not glob.glob(os.path.join(tempfile.gettempdir(), 'attitude_sim_*.yaml'))
