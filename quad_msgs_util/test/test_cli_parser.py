"""The command-line tools share one parser class: a usage error is one line and exit code 2."""

from __future__ import annotations

import pytest
from quad_msgs_util.cli.parser import OneLineErrorParser


def test_a_usage_error_is_one_line_and_exit_2(capsys):
    parser = OneLineErrorParser(prog='tool')
    parser.add_argument('--count', type=int, required=True)
    with pytest.raises(SystemExit) as stop:
        parser.parse_args(['--count', 'many'])
    assert stop.value.code == 2
    assert capsys.readouterr().err == "tool: error: argument --count: invalid int value: 'many'\n"


@pytest.mark.parametrize('module', ['quad_msgs_util.cli.analyze', 'quad_msgs_util.cli.record'])
def test_the_bag_tools_use_it(module, capsys):
    pytest.importorskip('rclpy')
    import importlib
    parser = importlib.import_module(module).build_parser()
    assert isinstance(parser, OneLineErrorParser)
    with pytest.raises(SystemExit):
        parser.parse_args(['--no-such-option'])
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'{parser.prog}: error: '), lines


def test_run_scenario_uses_it(capsys):
    from quad_control.cli.run_scenario import parse_arguments
    with pytest.raises(SystemExit) as stop:
        parse_arguments([])
    assert stop.value.code == 2
    error = capsys.readouterr().err
    assert error == 'run_scenario: error: give scenario files, --paper or --all\n'
