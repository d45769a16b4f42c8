"""
Scenario bags as users open them: rosbag2's MCAP layout, one time base, the shipped layouts.

One short DDS ``run_scenario`` run (recorder, controller and plant as processes, lockstep)
gives the bag the checks read: chunks as mcap C++ 1.3.0 (older Jazzy) needs them, the
records rosbag2_storage_mcap writes, header stamps in simulated time, and every topic and
message path the Foxglove layout plots present in the bag, resolved with the bag's own
schemas (and every PlotJuggler curve, named as PlotJuggler names series). The in-process
``run_scenario`` bag gets the layout checks too.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import subprocess
from typing import Any, Iterator

from mcap_checks import assert_chunks_hold_messages, assert_rosbag2_layout, mcap_summary
import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
FOXGLOVE_LAYOUT = REPO_ROOT / 'quad_msgs_util' / 'layouts' / 'quad_attitude.foxglove.json'
PLOTJUGGLER_LAYOUT = FOXGLOVE_LAYOUT.with_name('quad_attitude.plotjuggler.xml')
SCENARIO = """\
name: layout_roll_step
description: 2 s roll step to 10 deg, Lyapunov law (layout test)
controller: lyapunov
gains: [0.05, 0.05, 0.5]
duration: 2.0
setpoint_deg: [10.0, 0.0, 0.0]
analysis: {kind: step}
"""
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
NUMERIC = PRIMITIVES - {'string', 'wstring'}


def _run_scenario(out: Path, *options: str) -> Path:
    """Run the installed run_scenario on SCENARIO; return the bag directory."""
    import conftest
    scenario = out.parent / f'{out.name}.yaml'
    scenario.write_text(SCENARIO, encoding='utf-8')
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(conftest._next_domain_id())
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('MPLBACKEND', 'Agg')
    try:
        import dds_profile
        dds_profile.confine(env)
    except (ImportError, AttributeError):
        pass
    res = subprocess.run([conftest.install_exe('quad_control', 'run_scenario'), str(scenario),
                          '--out', str(out), *options], capture_output=True, text=True,
                         env=env, timeout=240)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out / 'layout_roll_step' / 'bag'


@pytest.fixture(scope='module', name='dds_bag')
def dds_bag_fixture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Return the bag of one DDS (lockstep, three processes) run_scenario run."""
    return _run_scenario(tmp_path_factory.mktemp('dds') / 'out')


def _mcap(bag: Path) -> Path:
    files = sorted(bag.glob('*.mcap'))
    assert len(files) == 1, files
    return files[0]


# -- the bag's own schemas --------------------------------------------------------------------
def _normal(typename: str, package: str) -> str:
    parts = typename.split('/')
    if len(parts) == 1:
        return f'{package}/msg/{parts[0]}'
    return f'{parts[0]}/msg/{parts[-1]}'


def parse_ros2msg(root: str, text: str) -> dict[str, dict[str, str]]:
    """Parse a concatenated ros2msg schema into {type: {field: type-with-array-suffix}}."""
    types: dict[str, dict[str, str]] = {}
    sections = re.split(r'^=+\s*$', text, flags=re.MULTILINE)
    for k, section in enumerate(sections):
        lines = section.strip('\n').splitlines()
        name = root
        if k:
            header = lines.pop(0).strip()
            assert header.startswith('MSG: '), header
            name = header[5:].strip()
        package = name.split('/')[0]
        fields: dict[str, str] = {}
        for line in lines:
            line = line.split('#', 1)[0].strip()
            if not line:
                continue
            ftype, rest = line.split(None, 1)
            fname = rest.split()[0]
            if '=' in fname or (len(rest.split()) > 1 and rest.split()[1].startswith('=')):
                continue  # a constant
            m = re.fullmatch(r'([A-Za-z0-9_/]+?)(<=\d+)?(\[[^\]]*\])?', ftype)
            assert m, ftype
            base, _, array = m.groups()
            base = base if base in PRIMITIVES else _normal(base, package)
            fields[fname] = base + (array or '')
        types[_normal(name, package)] = fields
    return types


def resolve_path(types: dict[str, dict[str, str]], root: str, fields: list[str]) -> str:
    """Return the type a Foxglove message path's fields end on (array indexes allowed)."""
    current = root
    for token in fields:
        m = re.fullmatch(r'([A-Za-z0-9_]+)((?:\[\d+\])*)', token)
        assert m, f'cannot parse path element {token!r}'
        name, index = m.groups()
        assert current in types, f'{current} is not a message type of the bag'
        assert name in types[current], f'{current} has no field {name!r}'
        current = types[current][name]
        if index:
            assert current.endswith(']'), f'{name} is not an array'
            current = current[:current.index('[')]
    return current


def bag_types(bag: Path) -> dict[str, tuple[str, dict[str, dict[str, str]]]]:
    """Return {topic: (type, parsed schema)} from the bag's MCAP schema records."""
    _, summary = mcap_summary(_mcap(bag))
    out = {}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == 'ros2msg'
        out[ch.topic] = (schema.name, parse_ros2msg(schema.name, schema.data.decode()))
    return out


# -- the Foxglove layout ------------------------------------------------------------------------
def _layout_leaves(node: Any) -> Iterator[str]:
    if isinstance(node, str):
        yield node
        return
    assert set(node) >= {'first', 'second', 'direction'}, node
    assert node['direction'] in ('row', 'column')
    assert 0 < node.get('splitPercentage', 50) < 100
    yield from _layout_leaves(node['first'])
    yield from _layout_leaves(node['second'])


def foxglove_plot_paths(layout: dict[str, Any]) -> list[str]:
    """Return every message path the layout's Plot panels plot."""
    return [p['value'] for pid, cfg in layout['configById'].items() if pid.startswith('Plot!')
            for p in cfg['paths']]


def test_foxglove_layout_is_an_export_of_the_app() -> None:
    """The file has the shape Foxglove's "Export layout" writes (LayoutData as JSON)."""
    layout = json.loads(FOXGLOVE_LAYOUT.read_text(encoding='utf-8'))
    assert set(layout) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig',
                           'layout'}
    leaves = list(_layout_leaves(layout['layout']))
    assert sorted(leaves) == sorted(layout['configById']), 'every panel placed exactly once'
    kinds = {pid.split('!')[0] for pid in leaves}
    assert kinds == {'Plot', 'DiagnosticSummary', 'RawMessages'}
    for pid, cfg in layout['configById'].items():
        if pid.startswith('Plot!'):
            assert cfg['xAxisVal'] == 'timestamp' and cfg['paths'] and cfg['foxglovePanelTitle']
            for p in cfg['paths']:
                assert set(p) >= {'value', 'enabled', 'timestampMethod'}
                assert p['timestampMethod'] == 'receiveTime'
    paths = foxglove_plot_paths(layout)
    for wanted in ('/attitude.vector.x', '/attitude_reference.vector.z',
                   '/control_effort.wrench.torque.y', '/rotor_speeds.velocity[3]',
                   '/rotor_speeds.effort[0]', '/lyapunov.vector.x', '/lyapunov_rate.vector.z'):
        assert wanted in paths, wanted


def test_layouts_are_installed() -> None:
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory('quad_msgs_util'))
    for layout in (FOXGLOVE_LAYOUT, PLOTJUGGLER_LAYOUT):
        installed = share / 'layouts' / layout.name
        assert installed.read_bytes() == layout.read_bytes(), installed


# -- the PlotJuggler layout ----------------------------------------------------------------------
def plotjuggler_curves() -> list[str]:
    """Return the curve names of the PlotJuggler layout (a File > Save layout document)."""
    import xml.etree.ElementTree as ET
    root = ET.parse(PLOTJUGGLER_LAYOUT).getroot()
    assert root.tag == 'root'
    widget = root.find('tabbed_widget')
    assert widget is not None and widget.get('parent') == 'main_window'
    for tab in widget.findall('Tab'):
        splitter = tab.find('Container/DockSplitter')
        assert splitter is not None
        areas = splitter.findall('DockArea')
        assert len(areas) == int(splitter.get('count', '0'))
        assert len(splitter.get('sizes', '').split(';')) == len(areas)
    return [c.get('name', '') for c in root.iter('curve')]


def _check_plotjuggler_against(bag: Path) -> None:
    """
    Resolve every curve as PlotJuggler names series from the bag.

    Generic messages are flattened to ``/topic/field/sub``; ``sensor_msgs/msg/JointState``
    gets PlotJuggler's own parser: ``/topic/<joint name>/position|velocity|effort``.
    """
    from rosbags.highlevel import AnyReader
    from quad_msgs_util.bag.bag_writer import jazzy_typestore

    types = bag_types(bag)
    joint_names: dict[str, tuple[list[str], dict[str, int]]] = {}
    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        for conn in reader.connections:
            if conn.msgtype != 'sensor_msgs/msg/JointState':
                continue
            _, _, raw = next(reader.messages(connections=[conn]))
            msg = reader.deserialize(raw, conn.msgtype)
            joint_names[conn.topic] = (list(msg.name), {
                f: len(getattr(msg, f)) for f in ('position', 'velocity', 'effort')})
    for curve in plotjuggler_curves():
        topic = max((t for t in types if curve.startswith(t + '/')), key=len, default=None)
        assert topic is not None, f'PlotJuggler curve {curve}: no such topic in the bag'
        tokens = curve[len(topic) + 1:].split('/')
        root, schema = types[topic]
        if root == 'sensor_msgs/msg/JointState':
            names, sizes = joint_names[topic]
            assert len(tokens) == 2 and tokens[0] in names, (curve, names)
            assert sizes.get(tokens[1]) == len(names), (curve, sizes)
        else:
            leaf = resolve_path(schema, root, tokens)
            assert leaf in NUMERIC, f'{curve} ends on {leaf}, not a number'


def test_plotjuggler_layout_curves_exist_in_a_dds_scenario_bag(dds_bag: Path) -> None:
    curves = plotjuggler_curves()
    assert '/rotor_speeds/rotor_1/velocity' in curves and '/lyapunov_rate/vector/z' in curves
    _check_plotjuggler_against(dds_bag)


def _check_layout_against(bag: Path, diagnostics: bool = True) -> None:
    layout = json.loads(FOXGLOVE_LAYOUT.read_text(encoding='utf-8'))
    types = bag_types(bag)
    for path in foxglove_plot_paths(layout):
        topic, *fields = path.split('.')
        assert topic in types, f'layout plots {path}, but the bag has no {topic}'
        root, schema = types[topic]
        leaf = resolve_path(schema, root, fields)
        assert leaf in NUMERIC, f'{path} ends on {leaf}, not a number'
    for pid, cfg in layout['configById'].items():
        topic = cfg.get('topicToRender') or cfg.get('topicPath', '').split('.')[0]
        if topic and diagnostics:
            found = types.get(topic, ('',))[0]
            assert found == 'diagnostic_msgs/msg/DiagnosticArray', (pid, topic, found)


def test_foxglove_layout_paths_exist_in_a_dds_scenario_bag(dds_bag: Path) -> None:
    _check_layout_against(dds_bag)


def test_dds_scenario_bag_has_rosbag2_layout(dds_bag: Path) -> None:
    assert_chunks_hold_messages(_mcap(dds_bag))
    assert_rosbag2_layout(_mcap(dds_bag))


def test_in_process_scenario_bag(tmp_path: Path) -> None:
    bag = _run_scenario(tmp_path / 'out', '--in-process')
    assert_chunks_hold_messages(_mcap(bag))
    assert_rosbag2_layout(_mcap(bag))
    _check_layout_against(bag, diagnostics=False)  # no nodes in-process: no /diagnostics
    _check_plotjuggler_against(bag)


def test_lockstep_bag_has_one_time_base(dds_bag: Path) -> None:
    """
    Every header stamp of a lockstep bag is simulated time, like the receive times.

    Needs the plant's /diagnostics stamped with simulated time in lockstep (plant_node.py).
    """
    from rosbags.highlevel import AnyReader
    from quad_msgs_util.bag.bag_writer import jazzy_typestore

    off: dict[str, list[float]] = {}
    checked: dict[str, int] = {}
    with AnyReader([dds_bag], default_typestore=jazzy_typestore()) as reader:
        start, end = reader.start_time * 1e-9, reader.end_time * 1e-9
        assert end - start < 10.0, f'the bag claims {end - start:.0f} s for a 2 s run'
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            header = getattr(msg, 'header', None)
            if header is None:
                continue
            stamp = header.stamp.sec + header.stamp.nanosec * 1e-9
            if stamp == 0.0 and conn.topic in ('/attitude_setpoint', '/attitude_trajectory'):
                continue  # a user input without a stamp: "now" for the controller
            checked[conn.topic] = checked.get(conn.topic, 0) + 1
            if not start - 1.0 <= stamp <= end + 1.0:
                off.setdefault(conn.topic, []).append(stamp)
    assert checked.get('/diagnostics', 0) >= 1 and checked.get('/imu', 0) >= 100, checked
    assert not off, {t: f"{len(v)} stamps like {v[0]:.3f} s outside the bag's "
                        f'{start:.3f}..{end:.3f} s' for t, v in off.items()}
