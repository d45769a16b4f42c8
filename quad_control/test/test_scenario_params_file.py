"""
Scenario files take a ROS 2 parameters file (``params_file``), as ``tune`` writes it (issue 15).

The same file ``controller_node --ros-args --params-file`` reads names the law and its
constants for a scenario: tuned gains fly in-process, over DDS or in a study as written.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from quad_control.simulation.scenario import load_scenario, ScenarioError
from quad_control.study.scenario_files import parameters_mapping
import yaml


def _files(tmp_path: Path, parameters: object, scenario: str = '') -> str:
    (tmp_path / 'tuned_parameters.yaml').write_text(yaml.safe_dump(parameters))
    path = tmp_path / 'step.yaml'
    path.write_text('name: step\nduration: 1.0\nsetpoint_deg: [20.0, 0.0, 0.0]\n'
                    'params_file: tuned_parameters.yaml\n' + scenario)
    return str(path)


def test_tuned_lyapunov_gains_fly_as_written(tmp_path: Path) -> None:
    mapping = parameters_mapping('lyapunov', {'k1': 0.0512, 'k3': 0.1247})
    scenario = load_scenario(_files(tmp_path, mapping))
    assert scenario.controller == 'lyapunov'
    assert scenario.gains == (0.0512, 0.05, 0.1247)   # k2 keeps the node's default


def test_law_tables_nest_as_ros_reads_them(tmp_path: Path) -> None:
    mapping = parameters_mapping('pid', {'pid.roll_angle_p': 7.5, 'pid.roll_rate_p': 0.05})
    scenario = load_scenario(_files(tmp_path, mapping))
    assert scenario.controller == 'pid'
    assert scenario.law_parameters['pid.roll_angle_p'] == 7.5
    assert scenario.law_parameters['pid.roll_rate_p'] == 0.05


def test_a_fuzzy_file_is_found_next_to_the_parameters_file(tmp_path: Path) -> None:
    source = Path(__file__).resolve().parents[1] / 'config' / 'fuzzy_lyapunov.yaml'
    (tmp_path / 'tuned_fuzzy.yaml').write_text(source.read_text())
    mapping = parameters_mapping('fuzzy', {}, fuzzy_file='tuned_fuzzy.yaml')
    scenario = load_scenario(_files(tmp_path, mapping))
    assert scenario.controller == 'fuzzy'
    assert scenario.fuzzy_file == str(tmp_path / 'tuned_fuzzy.yaml')


@pytest.mark.parametrize('parameters, scenario, message', [
    ({'/**': {'ros__parameters': {'blend_time': 0.1}}}, '', "parameter 'blend_time' is not"),
    ({'/**': {'ros__parameters': {'k1': 0.1}}}, 'gains: [0.1, 0.1, 0.1]\n',
     'cannot be combined with gains'),
    ({'/**': {'k1': 0.1}}, '', 'one node section with ros__parameters'),
    ([1, 2], '', 'one node section with ros__parameters'),
    ({'/**': {'ros__parameters': {'controller': 'nope'}}}, '', "controller: 'nope' must be"),
    ({'/**': {'ros__parameters': {'k1': -1.0}}}, '', 'gains'),
])
def test_bad_parameters_files_are_one_line(tmp_path: Path, parameters: object, scenario: str,
                                           message: str) -> None:
    with pytest.raises(ScenarioError) as error:
        load_scenario(_files(tmp_path, parameters, scenario))
    text = str(error.value)
    assert message in text and '\n' not in text, text


def test_a_missing_parameters_file_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / 'step.yaml'
    path.write_text('name: step\nduration: 1.0\nparams_file: nowhere.yaml\n')
    with pytest.raises(ScenarioError) as error:
        load_scenario(str(path))
    assert 'nowhere.yaml' in str(error.value) and '\n' not in str(error.value)
