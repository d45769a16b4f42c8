"""
A parameter dump reloads to the same configuration (issue 16), in-process.

``ros2 param dump`` showed ``vehicle_file: ''`` and ``fuzzy_file: ''`` where the README shows
the installed file: the nodes now declare the file they read, as a full path (the installed
default for an empty or unset value, a relative path made absolute). Each node is built,
its parameters are dumped the way ``ros2 param dump`` writes them (``/<node>:
ros__parameters:``), reloaded through ``--params-file`` (rcl parses it) into a new node in a
new context, and the two sets compared.
"""

from __future__ import annotations

import os
from typing import Any, Callable

import pytest
from quad_control.controller_node import make_controller
from quad_control.fuzzy import default_fuzzy_file
from quad_msgs_util.vehicle_parameters import default_vehicle_file
from quad_plant.plant_node import make_plant
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
import yaml


def _plain(value: Any) -> Any:
    """Return a parameter value as YAML writes it (arrays as lists)."""
    return value if isinstance(value, (bool, int, float, str)) else list(value)


def _parameters(factory: Callable, domain_id: int, args: list,
                overrides: list | None = None) -> tuple[str, dict]:
    """Build a node in a context of its own; return its name and every parameter's value."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id, args=['--ros-args', *args])
    try:
        node = factory(context=context, parameter_overrides=overrides or [])
        try:
            values = {name: _plain(parameter.value) for name, parameter
                      in node.get_parameters_by_prefix('').items()}
            return node.get_name(), values
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('factory, files', [
    (make_plant, {'vehicle_file': default_vehicle_file}),
    (make_controller, {'vehicle_file': default_vehicle_file,
                       'fuzzy_file': default_fuzzy_file}),
])
def test_a_dump_reloads_to_the_same_parameters(factory, files, ros_domain_id, tmp_path):
    name, dumped = _parameters(factory, ros_domain_id, [])
    for parameter, default_file in files.items():
        assert dumped[parameter] == default_file(), parameter
        assert os.path.isabs(dumped[parameter]) and os.path.isfile(dumped[parameter])
    dump = tmp_path / 'dump.yaml'
    dump.write_text(yaml.safe_dump({f'/{name}': {'ros__parameters': dumped}}))
    _name, reloaded = _parameters(factory, ros_domain_id, ['--params-file', str(dump)])
    # Every parameter, rclpy's start_type_description_service too (declare_checked dropped
    # it when a file gave it).
    assert reloaded == dumped


def test_a_relative_file_is_declared_as_its_full_path(ros_domain_id, tmp_path, monkeypatch):
    monkeypatch.chdir(os.path.dirname(default_vehicle_file()))
    relative = os.path.basename(default_vehicle_file())
    _name, values = _parameters(make_plant, ros_domain_id, [],
                                [Parameter('vehicle_file', value=relative)])
    assert values['vehicle_file'] == os.path.abspath(relative)
