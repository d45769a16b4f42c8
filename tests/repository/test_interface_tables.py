"""
The interface table (quad_msgs_util.interface) is the one source: docs and users follow it.

- the README's and docs/ARCHITECTURE.md's topic tables say what it says (every topic once,
  its type, who publishes it, the QoS words), and the README's lazy/always paragraph too;
- its users take it from there: the rclpy profiles, the bag reader's types, the scenario
  bag's topics, the in-process bag's types, the axis and rotor names everywhere;
- the topics the Foxglove and PlotJuggler layouts plot are topics of the table;
- it, the parameter tables and the plant supervision import no ROS.
"""

from __future__ import annotations

import json
from pathlib import Path
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from quad_msgs_util import interface
from quad_msgs_util.interface import (BY_NAME, profile_words, publisher_words, qos_words,
                                      short_type, TOPICS)

ROOT = Path(__file__).resolve().parents[2]
LAYOUTS = ROOT / 'quad_msgs_util' / 'layouts'


def topic_rows(path: Path, heading: str) -> list[list[str]]:
    """Return the cells of the first Markdown table after ``heading`` in ``path``."""
    text = path.read_text(encoding='utf-8')
    assert heading in text, f'{path.name}: no heading {heading!r}'
    section = text.split(heading, 1)[1]
    lines = section.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('|'))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        rows.append([cell.strip() for cell in line.strip('|').split(' | ')])
    return rows


@pytest.mark.parametrize('doc, heading', [
    ('README.md', '### Topics'),
    ('docs/ARCHITECTURE.md', '## Topics'),
])
def test_docs_topic_tables_say_what_the_table_says(doc: str, heading: str) -> None:
    rows = topic_rows(ROOT / doc, heading)
    seen = []
    for cells in rows:
        names = re.findall(r'`([^`]+)`', cells[0])
        assert len(names) == 1, f'{doc}: one topic per row: {cells[0]}'
        name = names[0]
        assert name in BY_NAME, f'{doc}: {name} is not in quad_msgs_util.interface'
        spec = BY_NAME[name]
        seen.append(name)
        assert cells[1] == short_type(spec.msgtype), (doc, name, cells[1])
        assert cells[2] == publisher_words(spec), (doc, name, cells[2])
        words = qos_words(spec)
        qos = cells[3]
        assert qos == words or any(qos.startswith(words + sep) for sep in (' (', '; ', ': ')), \
            f'{doc}: {name} QoS {qos!r} must start with {words!r}'
    assert seen == [spec.name for spec in TOPICS], f'{doc}: every topic once, in table order'


def test_readme_says_which_topics_are_lazy() -> None:
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    paragraph = next(p for p in text.split('\n\n') if 'are published lazily' in p)
    lazy_text = paragraph.split('are published lazily', 1)[0]
    always_text = paragraph.split('are always published', 1)[0].rsplit('. ', 1)[1]
    lazy = set(re.findall(r'`([^`]+)`', lazy_text))
    always = set(re.findall(r'`([^`]+)`', always_text))
    assert lazy == {spec.name for spec in TOPICS if spec.lazy}
    assert always == {spec.name for spec in TOPICS if spec.qos and not spec.lazy}


def test_words_of_the_table() -> None:
    assert qos_words(BY_NAME['imu']) == 'reliable, volatile, depth 10; subscribed best effort'
    assert qos_words(BY_NAME['attitude_setpoint']) == \
        'subscribed best effort, volatile, depth 10'
    assert publisher_words(BY_NAME['odom']) == 'plant (free flight)'
    assert profile_words(interface.Qos('reliable', 'transient_local', 'keep_all', 0)) == \
        'reliable, transient local, keep all'
    assert short_type('sensor_msgs/msg/Imu') == 'sensor_msgs/Imu'


def test_the_ros_layer_builds_its_profiles_from_the_table() -> None:
    from quad_msgs_util.ros import qos_profiles as topics
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
    state, inputs, command = topics.state_qos(), topics.input_qos(), topics.command_qos()
    assert (state.reliability, state.durability, state.history, state.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, HistoryPolicy.KEEP_LAST, 10)
    assert inputs.reliability == ReliabilityPolicy.BEST_EFFORT and inputs.depth == 10
    assert command == state  # the plant subscribes reliable: a lost command stalls lockstep
    assert topics.ROTOR_NAMES is interface.ROTOR_NAMES and topics.IMU == 'imu'


def test_users_take_names_and_types_from_the_table() -> None:
    from quad_control import reference
    from quad_control.simulation.closed_loop_bag import WRITTEN
    from quad_control.laws import parameters
    from quad_control.simulation.scenario_runner import RECORDED_TOPICS
    from quad_msgs_util.analysis import bag_series
    assert reference.AXES is parameters.AXES is bag_series.AXES is interface.AXIS_NAMES
    assert bag_series.ROTORS is interface.ROTOR_NAMES
    for key, (msgtype, _paths, _extract) in bag_series.TOPICS.items():
        assert msgtype == BY_NAME[key].msgtype, key
    # every topic but the reference marker (a picture for RViz, not a time series)
    assert set(bag_series.ALL_KEYS) == set(BY_NAME) - {'attitude_reference_marker'}
    # a scenario (attitude mode) bag holds everything but free flight's odom
    assert set(RECORDED_TOPICS) == set(BY_NAME) - {'odom'}
    assert set(WRITTEN) <= set(BY_NAME)


def _foxglove_topics() -> set[str]:
    layout = json.loads((LAYOUTS / 'quad_attitude.foxglove.json').read_text(encoding='utf-8'))
    topics = set()
    for pid, cfg in layout['configById'].items():
        for path in cfg.get('paths', []):
            topics.add(path['value'].split('.')[0])
        topic = cfg.get('topicToRender') or cfg.get('topicPath', '').split('.')[0]
        if topic:
            topics.add(topic)
    return topics


def _plotjuggler_topics() -> set[str]:
    root = ET.parse(LAYOUTS / 'quad_attitude.plotjuggler.xml').getroot()
    names = ['/' + spec.name.lstrip('/') for spec in TOPICS]
    found = set()
    for curve in root.iter('curve'):
        name = curve.get('name', '')
        topic = max((n for n in names if name.startswith(n + '/')), key=len, default=None)
        assert topic is not None, f'PlotJuggler curve {name}: not a topic of the table'
        found.add(topic)
    return found


def test_layouts_plot_topics_of_the_table() -> None:
    table = {'/' + spec.name.lstrip('/') for spec in TOPICS}
    foxglove = _foxglove_topics()
    assert foxglove and foxglove <= table, foxglove - table
    plotjuggler = _plotjuggler_topics()
    assert plotjuggler and plotjuggler <= table


def test_the_tables_import_no_ros() -> None:
    """Pure modules: the tables, their checks and the supervision load no rclpy, no messages."""
    modules = ('quad_msgs_util.interface', 'quad_msgs_util.parameter_table',
               'quad_plant.supervisor', 'quad_plant.plant_parameters',
               'quad_control.controller_parameters', 'quad_control.laws.parameters')
    code = (f'import sys, {", ".join(modules)}; '
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == '[]'
