"""Vehicle file loading and validation (quad_msgs_util.vehicle_parameters)."""

import math
from pathlib import Path

import pytest
from quad_msgs_util.vehicle_parameters import (default_vehicle_file, load_vehicle,
                                               vehicle_from_mapping, VehicleFileError)
import yaml

CONFIG = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config'
OS4 = CONFIG / 'os4.yaml'


def os4_document():
    """Return os4.yaml parsed, as a fresh mutable mapping."""
    with open(OS4, encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def write(tmp_path, document, name='vehicle.yaml'):
    """Write a YAML document (mapping or raw text) to a temp file and return its path."""
    path = tmp_path / name
    text = document if isinstance(document, str) else yaml.safe_dump(document)
    path.write_text(text, encoding='utf-8')
    return str(path)


def load_error(path):
    """Load ``path`` expecting a VehicleFileError; return its message."""
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(path)
    message = str(info.value)
    assert '\n' not in message, f'message must be one line: {message!r}'
    assert message.startswith(path), f'message must name the file: {message!r}'
    return message


def test_os4_loads_with_the_documented_values():
    """os4.yaml loads and carries the [B05] values and the BEMT thrust model."""
    vehicle = load_vehicle(str(OS4))
    assert vehicle.name == 'os4'
    assert vehicle.mass == 0.65
    assert vehicle.arm_length == 0.23
    inertia = (vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz)
    assert inertia == (7.5e-3, 7.5e-3, 1.3e-2)
    assert vehicle.rotor_inertia == 6e-5
    assert vehicle.thrust_model == 'bemt'
    assert vehicle.tabulated_thrust_coefficient == 3.13e-5
    assert vehicle.tabulated_drag_coefficient == 7.5e-7
    assert vehicle.rotor.blades == 2
    assert vehicle.motor.gear_ratio == 4.0
    assert vehicle.motor.voltage_max == 11.1


def test_inertia_plus30_is_os4_scaled():
    """The +30 % inertia file equals os4 with scaled_inertia(1.3)."""
    nominal = load_vehicle(str(OS4)).scaled_inertia(1.3)
    heavy = load_vehicle(str(CONFIG / 'os4_inertia_plus30.yaml'))
    for key in ('inertia_xx', 'inertia_yy', 'inertia_zz'):
        assert getattr(heavy, key) == pytest.approx(getattr(nominal, key), rel=1e-12)
    assert heavy.mass == nominal.mass and heavy.rotor == nominal.rotor


def test_default_vehicle_file_without_ament_environment(monkeypatch):
    """default_vehicle_file() finds the source-tree os4.yaml outside a sourced ROS shell."""
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert Path(default_vehicle_file('os4')).resolve() == OS4


def test_default_vehicle_file_unknown_name_raises(monkeypatch):
    """An unknown vehicle name is a VehicleFileError naming it, not another exception."""
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    with pytest.raises(VehicleFileError, match='no_such_vehicle'):
        default_vehicle_file('no_such_vehicle')


def set_key(document, dotted, value):
    """Set ``a.b`` in a nested mapping."""
    *parents, last = dotted.split('.')
    for key in parents:
        document = document[key]
    document[last] = value


def delete_key(document, dotted):
    """Delete ``a.b`` from a nested mapping."""
    *parents, last = dotted.split('.')
    for key in parents:
        document = document[key]
    del document[last]


@pytest.mark.parametrize('dotted', ['mass', 'arm_length', 'inertia.zz', 'rotor.radius',
                                    'motor.resistance', 'motor.voltage_max',
                                    'tabulated.thrust_coefficient'])
def test_missing_key_is_named(tmp_path, dotted):
    """A missing numeric key is reported with its full dotted name."""
    document = os4_document()
    delete_key(document, dotted)
    message = load_error(write(tmp_path, document))
    assert dotted in message and 'missing' in message


@pytest.mark.parametrize('dotted', ['inertia', 'rotor', 'motor', 'tabulated'])
def test_missing_section_is_named(tmp_path, dotted):
    """A missing section is reported by name."""
    document = os4_document()
    delete_key(document, dotted)
    assert dotted in load_error(write(tmp_path, document))


@pytest.mark.parametrize('dotted, value, allowed', [
    ('mass', -0.65, '> 0'),
    ('mass', 0.0, '> 0'),
    ('arm_length', -0.1, '> 0'),
    ('inertia.xx', -7.5e-3, '> 0'),
    ('gravity', -9.81, '>= 0'),
    ('rotor.radius', 0.0, '> 0'),
    ('rotor.pitch_root', 2.0, '<= 1.57'),
    ('motor.gearbox_efficiency', 1.5, '<= 1'),
    ('motor.resistance', -0.6, '> 0'),
    ('motor.voltage_min', -1.0, '>= 0'),
    ('mass', float('nan'), 'finite'),
    ('mass', float('inf'), 'finite'),
])
def test_out_of_range_value_names_key_and_range(tmp_path, dotted, value, allowed):
    """A value out of range is reported with its key and the allowed range."""
    document = os4_document()
    set_key(document, dotted, value)
    message = load_error(write(tmp_path, document))
    assert dotted in message
    assert allowed in message


@pytest.mark.parametrize('dotted, value', [
    ('mass', 'heavy'),
    ('mass', '0.65'),
    ('mass', True),
    ('inertia.yy', [7.5e-3]),
    ('motor.voltage_max', None),
])
def test_non_number_names_key_and_range(tmp_path, dotted, value):
    """A string/bool/list/null where a number is needed names the key and the allowed range."""
    document = os4_document()
    set_key(document, dotted, value)
    message = load_error(write(tmp_path, document))
    assert dotted in message
    assert 'number' in message
    # The allowed range must be stated too ("must be a number > 0.0"), not just the type.
    assert '> 0' in message, f'allowed range missing from {message!r}'


@pytest.mark.parametrize('low, high', [(11.1, 11.1), (12.0, 11.1)])
def test_voltage_max_not_above_voltage_min(tmp_path, low, high):
    """voltage_max <= voltage_min is rejected naming both keys."""
    document = os4_document()
    document['motor']['voltage_min'] = low
    document['motor']['voltage_max'] = high
    message = load_error(write(tmp_path, document))
    assert 'motor.voltage_max' in message and 'motor.voltage_min' in message
    assert 'must be >' in message


def test_voltage_max_too_low_to_hover(tmp_path):
    """A voltage_max whose top speed cannot lift the vehicle is rejected."""
    document = os4_document()
    document['motor']['voltage_max'] = 3.0
    message = load_error(write(tmp_path, document))
    assert 'motor.voltage_max' in message and 'hover' in message


@pytest.mark.parametrize('model', ['BEMT', 'table', 3, None])
def test_bad_thrust_model(tmp_path, model):
    """An unknown thrust_model is rejected listing the allowed models."""
    document = os4_document()
    document['thrust_model'] = model
    message = load_error(write(tmp_path, document))
    assert 'thrust_model' in message and 'bemt' in message and 'tabulated' in message


@pytest.mark.parametrize('blades', [0, -2, 2.5, 'two', True])
def test_bad_blade_count(tmp_path, blades):
    """rotor.blades must be an integer >= 1."""
    document = os4_document()
    document['rotor']['blades'] = blades
    message = load_error(write(tmp_path, document))
    assert 'rotor.blades' in message and '>= 1' in message


def test_inertia_triangle_inequality(tmp_path):
    """Physically impossible principal inertias are rejected."""
    document = os4_document()
    document['inertia']['zz'] = 0.02
    message = load_error(write(tmp_path, document))
    assert 'inertia' in message and 'triangle' in message


def test_invalid_yaml(tmp_path):
    """Unparsable YAML is a one-line VehicleFileError with the line number."""
    path = write(tmp_path, 'mass: 0.65\ninertia: {xx: 1\n  yy: [\n')
    message = load_error(path)
    assert 'YAML' in message and 'line' in message


@pytest.mark.parametrize('text', ['', '- 1\n- 2\n', 'just a string\n'])
def test_top_level_not_a_mapping(tmp_path, text):
    """An empty file, a list or a scalar document is rejected."""
    assert 'mapping' in load_error(write(tmp_path, text))


def test_missing_file(tmp_path):
    """A missing file is a VehicleFileError (not OSError) naming the path."""
    path = str(tmp_path / 'nope.yaml')
    message = load_error(path)
    assert 'cannot read' in message


def test_from_mapping_matches_file():
    """vehicle_from_mapping on the parsed document equals load_vehicle."""
    assert vehicle_from_mapping(os4_document(), str(OS4)) == load_vehicle(str(OS4))


def test_tabulated_hover_speed():
    """With the tabulated model the hover speed is sqrt(m g / 4 b) = 225.7 rad/s."""
    document = os4_document()
    document['thrust_model'] = 'tabulated'
    vehicle = vehicle_from_mapping(document)
    assert vehicle.thrust_coefficient == 3.13e-5
    assert vehicle.drag_coefficient == 7.5e-7
    expected = math.sqrt(0.65 * 9.81 / (4 * 3.13e-5))
    assert vehicle.hover_rotor_speed == pytest.approx(expected, rel=1e-12)
    assert round(vehicle.hover_rotor_speed, 1) == 225.7
