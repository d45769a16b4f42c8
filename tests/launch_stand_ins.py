"""
Load a launch file of ours without ROS launch installed (launch and launch_ros are not on PyPI).

Shared by tests/integration/test_launch_file.py, test_multi_vehicle_launch_file.py and
test_position_example_launch.py: minimal ``launch`` / ``launch_ros`` modules whose actions and
substitutions only record their arguments (:class:`Recorded`), so a test can build the
launch file's actions and check what they would start.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from typing import Any, Optional


class Recorded:
    """Stand-in for any launch action or substitution: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args = args
        self.kwargs = kwargs


class Config(Recorded):
    """LaunchConfiguration stand-in: performs to the value the test gives."""


def install_stand_ins(monkeypatch: Any, log_dir: Optional[str] = None) -> None:
    """Install the stand-in modules (``launch.logging`` too when ``log_dir`` is given)."""
    names = ['launch', 'launch.actions', 'launch.substitutions', 'launch_ros',
             'launch_ros.actions', 'launch_ros.substitutions']
    if log_dir is not None:
        names.append('launch.logging')
    modules = {name: types.ModuleType(name) for name in names}
    modules['launch'].LaunchContext = object
    modules['launch'].LaunchDescription = Recorded
    for name in ('DeclareLaunchArgument', 'OpaqueFunction', 'Shutdown'):
        setattr(modules['launch.actions'], name, Recorded)
    if log_dir is not None:
        modules['launch.logging'].launch_config = types.SimpleNamespace(log_dir=log_dir)
    modules['launch.substitutions'].LaunchConfiguration = Config
    modules['launch.substitutions'].PathJoinSubstitution = Recorded
    modules['launch_ros.actions'].Node = Recorded
    modules['launch_ros.substitutions'].FindPackageShare = Recorded
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)


def load_launch_file(path: str, module_name: str) -> types.ModuleType:
    """Execute the launch file at ``path`` as module ``module_name`` (stand-ins installed)."""
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
