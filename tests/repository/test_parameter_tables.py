"""
One parameter spec (quad_msgs_util.parameter_table) for both nodes and the laws; docs follow it.

- the README's plant_node and controller_node tables list exactly the table's parameters,
  with their defaults, ranges, allowed values and read-only flags;
- config/plant.yaml and config/controller.yaml hold valid values, each the table's default;
- the one check: types, ranges (with the unit), choices, arrays, the lenient conversion a
  file needs, ``validated`` all or nothing.
"""

from __future__ import annotations

import math
from pathlib import Path
import re
from typing import Any, Sequence

import pytest
from quad_control.attitude_controller import parameter_specs
from quad_control.controller_parameters import CONTROLLER_PARAMETERS
from quad_msgs_util.parameter_table import (check_value, defaults, ParameterSpec, quoted,
                                            validated)
from quad_plant.plant_parameters import PLANT_PARAMETERS, RCLPY_PARAMETERS
import yaml

ROOT = Path(__file__).resolve().parents[2]
NODES = {
    'plant_node': (PLANT_PARAMETERS, ROOT / 'quad_plant' / 'config' / 'plant.yaml'),
    'controller_node': (CONTROLLER_PARAMETERS + parameter_specs(),
                        ROOT / 'quad_control' / 'config' / 'controller.yaml'),
}
RCLPY_NAMES = {spec.name for spec in RCLPY_PARAMETERS}


def readme_rows(node: str) -> list[tuple[list[str], list[str]]]:
    """Return (names, cells) of each row of the README's ``### <node> parameters`` table."""
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    section = text.split(f'### {node} parameters', 1)[1].split('\n#', 1)[0]
    rows = []
    for line in section.splitlines():
        if not line.startswith('| ') or line.startswith('| name '):
            continue
        cells = [cell.strip() for cell in line.strip().strip('|').split('|')]
        names = re.findall(r'`([a-z0-9_.*]+)`', cells[0])
        prefix = names[0].split('_', 1)[0]
        rows.append(([prefix + n if n.startswith('_') else n for n in names], cells))
    return rows


def _matches(pattern: str, specs: Sequence[ParameterSpec]) -> list[ParameterSpec]:
    if pattern.endswith('.*'):
        return [s for s in specs if s.name.startswith(pattern[:-1])]
    return [s for s in specs if s.name == pattern]


def _parsed_default(text: str) -> Any:
    text = text.strip().strip('`')
    if text in ('true', 'false'):
        return text == 'true'
    if text.startswith('['):
        return [float(v) for v in text.strip('[]').split(',')]
    try:
        return float(text)
    except ValueError:
        return text


@pytest.mark.parametrize('node', sorted(NODES))
def test_readme_parameter_table_says_what_the_table_says(node: str) -> None:
    specs, _config = NODES[node]
    documented = set()
    for names, cells in readme_rows(node):
        found = [spec for name in names for spec in _matches(name, specs)]
        unknown = [n for n in names if not _matches(n, specs) and n not in RCLPY_NAMES]
        assert not unknown, f'README {node}: {unknown} not in the table'
        documented |= {spec.name for spec in found}
        if not found or names[0].endswith('.*'):
            continue
        read_only = '(read-only)' in cells[3]
        for spec in found:
            assert spec.read_only == read_only, f'README {node}: {spec.name} read-only is ' \
                f'{spec.read_only} in the table'
        values = [cells[1]] if len(found) == 1 else re.split(r', (?![^\[]*\])', cells[1])
        for spec, text in zip(found, values, strict=True):
            value = _parsed_default(text)
            if spec.default == '':
                assert value in spec.description, (spec.name, text)  # "empty = <that path>"
            else:
                assert value == spec.default, (spec.name, text)
        span = re.match(r'([0-9.e+-]+) \.\. ([0-9.e+-]+)', cells[2])
        if span and len(found) == 1:
            assert (float(span[1]), float(span[2])) == (found[0].minimum, found[0].maximum), \
                (found[0].name, cells[2])
        choices = re.findall(r'`([a-z_]+)`', cells[2])
        if choices and len(found) == 1:
            assert tuple(choices) == found[0].choices, (found[0].name, cells[2])
    assert documented == {spec.name for spec in specs}, \
        f'README {node}: missing {sorted({s.name for s in specs} - documented)}'


@pytest.mark.parametrize('node', sorted(NODES))
def test_config_file_holds_the_table_defaults(node: str) -> None:
    specs, config = NODES[node]
    table = {spec.name: spec for spec in specs}
    values = yaml.safe_load(config.read_text(encoding='utf-8'))['/**']['ros__parameters']
    assert values
    for name, value in values.items():
        assert name in table, f'{config.name}: {name} is not a parameter of {node}'
        assert check_value(table[name], value) is None, (config.name, name, value)
        assert value == table[name].default, f'{config.name}: {name} = {value!r}, ' \
            f'table {table[name].default!r}'


def test_every_default_passes_its_own_check() -> None:
    for specs, _config in NODES.values():
        for spec in specs:
            assert check_value(spec, spec.default) is None, spec.name
            assert spec.check(spec.default) == spec.default


GAIN = ParameterSpec('pid.roll_rate_p', 0.06, 'gain', minimum=0.0, maximum=10.0,
                     unit='N m s/rad')
COUNT = ParameterSpec('count', 5, 'count', minimum=1, maximum=10)


@pytest.mark.parametrize('spec, value, reason', [
    (GAIN, -1.0, 'parameter pid.roll_rate_p = -1.0: out of range [0.0, 10.0] N m s/rad'),
    (GAIN, math.inf, 'parameter pid.roll_rate_p = inf: must be a finite number'),
    (GAIN, 'x', "parameter pid.roll_rate_p = 'x': is STRING, must be DOUBLE"),
    (GAIN, True, 'parameter pid.roll_rate_p = True: is BOOL, must be DOUBLE'),
    (GAIN, 1, 'parameter pid.roll_rate_p = 1: is INTEGER, must be DOUBLE (write 1.0)'),
    (COUNT, 2.5, 'parameter count = 2.5: is DOUBLE, must be INTEGER'),
    (COUNT, 11, 'parameter count = 11: out of range [1, 10]'),
])
def test_one_check(spec: ParameterSpec, value: Any, reason: str) -> None:
    assert check_value(spec, value) == reason


def test_check_is_lenient_where_a_file_is() -> None:
    """A YAML 1 is a DOUBLE's 1.0, a whole float an INTEGER; the rest as strict."""
    assert GAIN.check(1) == 1.0 and isinstance(GAIN.check(1), float)
    assert COUNT.check(3.0) == 3 and isinstance(COUNT.check(3.0), int)
    with pytest.raises(ValueError, match=r'^pid.roll_rate_p = 11.0: out of range'):
        GAIN.check(11)
    with pytest.raises(ValueError, match='is BOOL'):
        GAIN.check(True)


def test_validated_is_all_or_nothing() -> None:
    current = defaults((GAIN, COUNT))
    assert validated((GAIN, COUNT), current, {'count': 7}) == {
        'pid.roll_rate_p': 0.06, 'count': 7}
    with pytest.raises(ValueError, match='^nope: unknown parameter; allowed: pid.roll_rate_p'):
        validated((GAIN, COUNT), current, {'count': 7, 'nope': 1})
    assert current == {'pid.roll_rate_p': 0.06, 'count': 5}


def test_reasons_quote_a_value_capped() -> None:
    reason = check_value(GAIN, 'x' * 100_000)
    assert reason is not None and len(reason) < 120
    assert quoted(list(range(100))).endswith("'...']")
