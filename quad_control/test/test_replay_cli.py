"""
The replay tool's answers before it touches ROS: bad input is one line and exit 2.

Also its offline mode (``--compare-with``: two bags' motor commands, no controller), the JSON
report and the exit code of the tolerance. The live replay is tests/integration/test_replay.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from quad_control.cli.replay import main
from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
from quad_msgs_util.ros.cdr_codec import JointStateEncoder

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')


def command_bag(path: Path, offset: float = 0.0, steps: int = 4) -> Path:
    """Write a bag of motor commands only (what ``ros2 bag record`` of the answers gives)."""
    writer = BagWriter(path)
    writer.add_topic('/motor_command', 'sensor_msgs/msg/JointState', [offered_qos()])
    encoder = JointStateEncoder(ROTORS)
    for k in range(steps):
        t = k * 2_000_000
        writer.write('/motor_command', t, encoder.encode(
            t, [400.0 + k + (offset if k >= 2 else 0.0), 401.0, 402.0, 403.0], [5.0] * 4))
    writer.close()
    return path


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    """Run the tool in-process; return (exit code, stdout, stderr)."""
    try:
        code = main(['replay', *args])
    except SystemExit as stop:  # argparse's usage errors
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, *words: str) -> None:
    """Check a one-line error naming ``words``, without a traceback."""
    assert 'Traceback' not in err and err.count('\n') == 1, err
    for word in words:
        assert word in err, err


def test_a_missing_bag_is_exit_2_one_line(capsys: pytest.CaptureFixture,
                                          tmp_path: Path) -> None:
    code, out, err = run(capsys, str(tmp_path / 'nothing'))
    assert code == 2 and out == ''
    assert_one_line_error(err, 'replay: error:', 'does not exist')


def test_an_unreadable_bag_is_exit_2_without_its_contents(capsys: pytest.CaptureFixture,
                                                          tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {x: [password=hunter2\n')
    code, _, err = run(capsys, str(bag))
    assert code == 2
    assert_one_line_error(err, 'cannot read bag')
    assert 'hunter2' not in err


def test_a_bag_without_imu_is_exit_2(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    code, _, err = run(capsys, str(command_bag(tmp_path / 'bag')))
    assert code == 2
    assert_one_line_error(err, 'no sensor_msgs/msg/Imu topic /imu')


@pytest.mark.parametrize('option', [['--tolerance', '-1'], ['--step-timeout', '0'],
                                    ['--wait', 'nan'], ['--max-steps', '0'],
                                    ['--figure', 'report.txt']])
def test_bad_options_are_exit_2_one_line(capsys: pytest.CaptureFixture, tmp_path: Path,
                                         option: list[str]) -> None:
    code, _, err = run(capsys, str(tmp_path), *option)
    assert code == 2
    assert_one_line_error(err, option[0])


def test_compare_with_identical_bags_exits_0(capsys: pytest.CaptureFixture,
                                             tmp_path: Path) -> None:
    recorded = command_bag(tmp_path / 'recorded')
    answers = command_bag(tmp_path / 'answers')
    code, out, _ = run(capsys, str(recorded), '--compare-with', str(answers))
    assert code == 0
    assert out == 'replay: identical: 4 steps, every velocity and effort bit for bit\n'


def test_compare_with_a_difference_reports_and_exits_1_above_the_tolerance(
        capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    recorded = command_bag(tmp_path / 'recorded')
    answers = command_bag(tmp_path / 'answers', offset=0.25)
    report = tmp_path / 'report.json'
    code, out, _ = run(capsys, str(recorded), '--compare-with', str(answers), '--json',
                       str(report))
    assert code == 1 and out.count('\n') == 1
    assert 'first at step 2 (t=0.004 s, velocity rotor_1)' in out
    data = json.loads(report.read_text())
    assert data['first_divergence']['step'] == 2 and data['tolerance_exceeded']
    assert data['difference']['velocity']['rotor_1']['max_abs'] == pytest.approx(0.25)
    figure = tmp_path / 'difference.png'
    code, out, _ = run(capsys, str(recorded), '--compare-with', str(answers),
                       '--tolerance', '0.3', '--figure', str(figure))
    assert code == 0 and out.endswith('within tolerance 0.3\n')
    assert figure.read_bytes()[:4] == b'\x89PNG'


def test_an_unwritable_report_path_is_exit_2(capsys: pytest.CaptureFixture,
                                             tmp_path: Path) -> None:
    recorded = command_bag(tmp_path / 'recorded')
    code, _, err = run(capsys, str(recorded), '--compare-with', str(recorded), '--json',
                       str(tmp_path / 'no' / 'such' / 'dir.json'))
    assert code == 2
    assert_one_line_error(err, 'cannot write')
