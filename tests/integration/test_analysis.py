"""Bag analysis against closed-form answers, through real bags written by BagWriter."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from quad_msgs_util.analysis import analyze_bags, BagReadError, read_bag_series
from quad_msgs_util.analysis.bag_series import joint_state_data, match_topics
from quad_msgs_util.analysis.cdr_columns import decode_columns
from quad_msgs_util.analysis.effort_metrics import (
    effort_metrics,
    saturation_from_diagnostics,
    saturation_from_voltages,
)
from quad_msgs_util.analysis.lyapunov_check import lyapunov_check
from quad_msgs_util.analysis.step_metrics import detect_steps, step_response_metrics
from quad_msgs_util.analysis.tracking_metrics import tracking_metrics
from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
from synthetic_bags import (
    first_order_step,
    joint_state,
    second_order_step,
    ser,
    TS,
    vector3_stamped,
    write_run,
)

PKG_ROOT = Path(__file__).resolve().parents[2] / 'quad_msgs_util'  # source tree
DT = 0.001


def _bisect(f, lo: float, hi: float) -> float:
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (flo > 0):
            lo, flo = mid, f(mid)
        else:
            hi = mid
    return 0.5 * (lo + hi)


def second_order_truth(zeta: float, wn: float) -> dict[str, float]:
    """Exact metrics of the unit second-order step (roots of the analytic response)."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)

    def s(tau: float) -> float:
        return 1 - math.exp(-zeta * wn * tau) / math.sqrt(1 - zeta ** 2) * math.sin(wd * tau + phi)
    tp = math.pi / wd
    t10 = _bisect(lambda x: s(x) - 0.1, 0.0, tp)
    t90 = _bisect(lambda x: s(x) - 0.9, 0.0, tp)
    # the last exit from the 2 % band: scan the deviation extrema k*pi/wd backwards
    k = 1
    while math.exp(-zeta * wn * k * math.pi / wd) / math.sqrt(1 - zeta ** 2) > 0.02:
        k += 1
    # the envelope bound may be loose: take the last crossing of |s - 1| = 0.02 on a grid
    grid = np.linspace(0, (k + 1) * math.pi / wd, 200001)
    dev = np.abs(1 - np.exp(-zeta * wn * grid) / math.sqrt(1 - zeta ** 2)
                 * np.sin(wd * grid + phi) - 1)
    i = int(np.flatnonzero(dev > 0.02)[-1])
    ts = _bisect(lambda x: abs(s(x) - 1) - 0.02, grid[i], grid[i + 1])
    return {'overshoot_pct': 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)),
            'peak_time': tp, 'rise_time': t90 - t10, 'settling_time': ts}


# -- step metrics ------------------------------------------------------------------------------
@pytest.mark.parametrize('zeta,wn,y0,y1', [(0.5, 8.0, 0.0, 0.3), (0.3, 6.0, 0.2, -0.25),
                                           (0.7, 12.0, -0.1, -0.4), (0.15, 20.0, 0.05, 0.35)])
def test_second_order_step_closed_form(zeta: float, wn: float, y0: float, y1: float) -> None:
    t = np.arange(0.0, 12.0, DT)
    y = second_order_step(t, 1.0, y0, y1, zeta, wn)
    m = step_response_metrics(t, y, 1.0, y0, y1, axis='roll')
    truth = second_order_truth(zeta, wn)
    assert m.overshoot_pct == pytest.approx(truth['overshoot_pct'], abs=0.02)
    assert m.peak_time == pytest.approx(truth['peak_time'], abs=DT)
    assert m.rise_time == pytest.approx(truth['rise_time'], abs=2e-4)
    assert m.settling_time == pytest.approx(truth['settling_time'], abs=2e-4)
    assert m.steady_state_error == pytest.approx(0.0, abs=1e-6)
    assert m.amplitude == pytest.approx(y1 - y0)


def test_first_order_step_closed_form() -> None:
    tau = 0.25
    t = np.arange(0.0, 6.0, DT)
    y = first_order_step(t, 0.5, 0.3, 0.1, tau) + 0.004  # negative step, 0.004 offset
    m = step_response_metrics(t, y, 0.5, 0.3, 0.1)
    assert m.rise_time == pytest.approx(tau * math.log(9), abs=2e-4)
    assert m.settling_time == pytest.approx(tau * math.log(50), abs=2e-4)
    assert m.overshoot_pct == pytest.approx(0.0, abs=1e-5)
    assert m.steady_state_error == pytest.approx(-0.004, abs=1e-6)


def test_detect_steps() -> None:
    t = np.arange(0, 10, DT)
    assert detect_steps(t, 0.3 * np.sin(t)) == []
    assert detect_steps(t, 0.05 * t) == []
    assert detect_steps(t, np.full_like(t, 0.2)) == []
    r = np.where(t >= 2, 0.3, 0.0) + np.where(t >= 6, -0.5, 0.0)
    steps = detect_steps(t, r)
    assert [round(s.t, 6) for s in steps] == [2.0, 6.0]
    assert steps[1].before == pytest.approx(0.3) and steps[1].after == pytest.approx(-0.2)


# -- tracking ------------------------------------------------------------------------------------
@pytest.mark.parametrize('lag', [0.0, 0.0372, 0.08, -0.02])
def test_tracking_sinusoid_known_lag(lag: float) -> None:
    a, f = 0.3, 0.5
    t = np.arange(0.0, 11.0, DT)
    r = a * np.sin(2 * np.pi * f * t)
    y = a * np.sin(2 * np.pi * f * (t - lag))
    m = tracking_metrics(t, y, t, r, transient=1.0)
    amp = 2 * a * abs(math.sin(math.pi * f * lag))
    assert m is not None
    assert m.rms_error == pytest.approx(amp / math.sqrt(2), abs=1e-4)
    assert m.max_error == pytest.approx(amp, abs=1e-4)
    assert m.lag_xcorr == pytest.approx(lag, abs=DT / 4)
    assert m.lag_phase == pytest.approx(lag, abs=1e-5)
    assert m.frequency == pytest.approx(f, rel=1e-3)
    assert m.window_start == pytest.approx(1.0)


def test_tracking_yaw_wraps() -> None:
    t = np.arange(0.0, 8.0, DT)
    raw_r = math.pi - 0.05 + 0.1 * np.sin(2 * np.pi * 0.5 * t)
    raw_y = math.pi - 0.05 + 0.1 * np.sin(2 * np.pi * 0.5 * (t - 0.05))
    wrap = lambda x: (x + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    m = tracking_metrics(t, wrap(raw_y), t, wrap(raw_r), transient=1.0, wrap=True)
    assert m is not None and m.max_error < 0.02
    assert m.lag_xcorr == pytest.approx(0.05, abs=DT)


def test_tracking_constant_reference_is_none() -> None:
    t = np.arange(0.0, 3.0, DT)
    assert tracking_metrics(t, np.zeros_like(t), t, np.full_like(t, 0.1)) is None


# -- effort ------------------------------------------------------------------------------------
def test_effort_and_saturation() -> None:
    t = np.arange(0.0, 10.0, DT)
    torque = np.column_stack([0.2 * np.sin(2 * np.pi * t), np.zeros_like(t), -0.05 + 0 * t])
    force = np.column_stack([0 * t, 0 * t, 9.81 + 0 * t])
    e = effort_metrics(t, force, torque)
    assert e['tau_x'].rms == pytest.approx(0.2 / math.sqrt(2), rel=1e-4)
    assert e['tau_x'].peak == pytest.approx(0.2, rel=1e-4)
    assert e['tau_z'].rms == pytest.approx(0.05) and e['thrust'].mean == pytest.approx(9.81)
    volts = np.full((len(t), 4), 6.0)
    volts[(t >= 2) & (t < 4), 1] = 12.0
    volts[(t >= 3) & (t < 3.5), 3] = 0.0
    s = saturation_from_voltages(t, volts, 0.0, 12.0)
    assert s.time_saturated == pytest.approx(2.0, abs=2 * DT)
    assert s.fraction == pytest.approx(0.2, abs=1e-3)
    assert s.per_motor[1] == pytest.approx(2.0, abs=2 * DT)
    assert s.per_motor[3] == pytest.approx(0.5, abs=2 * DT)


# -- Lyapunov ------------------------------------------------------------------------------------
def test_lyapunov_check() -> None:
    t = np.arange(0.0, 5.0, DT)
    v = np.exp(-t)
    c = lyapunov_check(t, v, t, -v)
    assert c.monotonic and c.decreased and c.fraction_positive_rate == 0.0
    assert c.max_positive_rate == 0.0
    rate = -v.copy()
    rate[:500] = 0.3  # 10 % of the samples
    v2 = v.copy()
    v2[2000:] += 0.1  # a jump up at 2 s
    c = lyapunov_check(t, v2, t, rate)
    assert c.fraction_positive_rate == pytest.approx(0.1)
    assert c.max_positive_rate == pytest.approx(0.3)
    assert c.monotonic is False and c.increases == 1
    c = lyapunov_check(t, v2, t, rate, breaks=[2.0])
    assert c.monotonic is True and c.segments == 2 and c.decreased is True


# -- bags ------------------------------------------------------------------------------------
def _step_run(path: Path, storage: str = 'mcap', namespace: str = '/') -> Path:
    t = np.arange(0.0, 8.0, DT)
    ref = np.zeros((len(t), 3))
    ref[:, 0] = np.where(t >= 1.0, -0.25, 0.1)
    ref[:, 1] = 0.05
    ref[:, 2] = np.where(t >= 2.0, 0.5, 0.0)
    att = np.column_stack([second_order_step(t, 1.0, 0.1, -0.25, 0.4, 9.0),
                           np.full_like(t, 0.05), first_order_step(t, 2.0, 0.0, 0.5, 0.3)])
    err = ref - att
    v = 0.5 * err ** 2
    effort = (np.full(len(t), 9.81), np.column_stack([np.sin(t), 0 * t, 0 * t]))
    volts = np.full((len(t), 4), 6.0)
    volts[t < 1.5, 0] = 12.0
    return write_run(path, t, att, ref, storage=storage, namespace=namespace, lyapunov=v,
                     lyapunov_rate=-v, effort=effort, motor_volts=volts,
                     rotor_speeds=np.full((len(t), 4), 420.0), recv_offset=0.0005)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_series_roundtrip(tmp_path: Path, storage: str) -> None:
    bag = _step_run(tmp_path / 'run', storage)
    b = read_bag_series(bag)
    assert b.namespace == '/'
    assert {'attitude', 'attitude_reference', 'lyapunov', 'control_effort',
            'motor_command', 'rotor_speeds'} <= set(b.series)
    assert 'imu' in b.missing and '/clock' in b.missing
    att = b.series['attitude']
    assert len(att) == 8000 and att.time_source == 'header'
    assert att.t[1] - att.t[0] == pytest.approx(DT)
    assert att.t_recv[0] - att.t[0] == pytest.approx(0.0005, abs=1e-9)
    assert att['value'].shape == (8000, 3) and att['value'][0, 0] == pytest.approx(0.1)
    assert np.all(b.series['rotor_speeds']['velocity'] == 420.0)
    assert b.series['control_effort']['force'][5, 2] == pytest.approx(9.81)


def test_step_metrics_from_bag(tmp_path: Path) -> None:
    res = analyze_bags([_step_run(tmp_path / 'run')], tmp_path / 'out',
                       voltage_limits=(0.0, 12.0))
    m = res['runs']['run']
    assert set(m['step']) == {'roll', 'yaw'}  # pitch has no step: ignored
    truth = second_order_truth(0.4, 9.0)
    roll = m['step']['roll']
    assert roll['t_step'] == pytest.approx(1.0) and roll['amplitude'] == pytest.approx(-0.35)
    assert roll['overshoot_pct'] == pytest.approx(truth['overshoot_pct'], abs=0.02)
    assert roll['rise_time'] == pytest.approx(truth['rise_time'], abs=2e-4)
    assert roll['settling_time'] == pytest.approx(truth['settling_time'], abs=2e-4)
    yaw = m['step']['yaw']
    assert yaw['rise_time'] == pytest.approx(0.3 * math.log(9), abs=2e-4)
    assert yaw['settling_time'] == pytest.approx(0.3 * math.log(50), abs=2e-4)
    assert m['saturation']['time_saturated'] == pytest.approx(1.5, abs=2 * DT)
    assert m['effort']['thrust']['rms'] == pytest.approx(9.81)
    assert m['lyapunov']['roll']['fraction_positive_rate'] == 0.0
    assert m['lyapunov']['roll']['decreased'] is True
    out = tmp_path / 'out'
    for name in ('report.md', 'metrics.json', 'attitude.png', 'step_roll.png', 'step_yaw.png',
                 'control_effort.png', 'rotors.png', 'lyapunov.png'):
        assert (out / name).stat().st_size > 0, name
    json.loads((out / 'metrics.json').read_text())


def test_tracking_from_bag_and_side_by_side(tmp_path: Path) -> None:
    t = np.arange(0.0, 11.0, DT)
    ref = np.column_stack([0.2 * np.sin(np.pi * t), 0 * t, 0.4 * np.sin(np.pi * t)])
    bags = []
    for name, lag in (('lyap', 0.06), ('fuzzy', 0.03)):
        att = np.column_stack([0.2 * np.sin(np.pi * (t - lag)), 0 * t,
                               0.4 * np.sin(np.pi * (t - lag))])
        bags.append(write_run(tmp_path / name, t, att, ref))
    paper = {'paper Lyapunov': {'tracking': {'roll': {'rms_error': 0.05}}},
             'paper fuzzy': {'tracking.roll.rms_error': 0.02, 'custom.note': 1.0}}
    res = analyze_bags(bags, tmp_path / 'cmp', paper, labels=['Lyapunov', 'Fuzzy'],
                       mode='tracking')
    for label, lag in (('Lyapunov', 0.06), ('Fuzzy', 0.03)):
        tr = res['runs'][label]['tracking']
        assert set(tr) == {'roll', 'yaw'}
        assert tr['roll']['lag_phase'] == pytest.approx(lag, abs=1e-5)
        assert tr['yaw']['rms_error'] == pytest.approx(
            2 * 0.4 * math.sin(math.pi * 0.5 * lag) / math.sqrt(2), abs=1e-4)
    report = (tmp_path / 'cmp' / 'report.md').read_text()
    header = next(line for line in report.splitlines() if line.startswith('| metric'))
    assert 'Lyapunov' in header and 'Fuzzy' in header and 'paper fuzzy (reference)' in header
    assert 'custom.note' in report and (tmp_path / 'cmp' / 'tracking.png').exists()
    saved = json.loads((tmp_path / 'cmp' / 'metrics.json').read_text())
    assert saved['paper_reference']['paper fuzzy']['tracking.roll.rms_error'] == 0.02


def test_namespace_detection(tmp_path: Path) -> None:
    bag = _step_run(tmp_path / 'ns', namespace='quad1')
    b = read_bag_series(bag)
    assert b.namespace == '/quad1/' and b.series['attitude'].topic == '/quad1/attitude'
    assert 'attitude' in read_bag_series(bag, namespace='/quad1').series
    assert 'attitude' not in read_bag_series(bag, namespace='/other').series
    with pytest.raises(BagReadError):
        match_topics(['/a/attitude', '/b/attitude'])


def test_read_errors_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(BagReadError, match='does not exist'):
        read_bag_series(tmp_path / 'nope')
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(BagReadError, match='not a rosbag2 bag'):
        read_bag_series(empty)
    bag = _step_run(tmp_path / 'cut')
    mcap = bag / 'cut.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagReadError) as err:
        read_bag_series(bag)
    assert '\n' not in str(err.value)
    (bag / 'metadata.yaml').unlink()
    with pytest.raises(BagReadError, match='record --recover'):
        read_bag_series(bag)


def test_decode_columns_fast_path_matches_deserializer() -> None:
    msgs = [joint_state(i * 0.01, [i, 2 * i, 3 * i, 4 * i], [1.0, 2.0, 3.0, 4.0])
            for i in range(50)]
    msgs[7] = joint_state(0.07, [7, 14, 21, 28], [1, 2, 3, 4],
                          names=('rotor_2', 'rotor_1', 'rotor_3', 'rotor_4'))
    other = [vector3_stamped(i * 0.1, [i, -i, 0.5]) for i in range(20)]
    other[3].header.frame_id = 'a_much_longer_frame'
    for batch in (msgs, other):
        raws = [ser(m) for m in batch]
        typ = batch[0].__msgtype__
        cols, n_fallback = decode_columns(raws, typ, TS)
        assert n_fallback == (1 if batch is msgs else 0)
        for i, m in enumerate(batch):
            assert cols['header.stamp.nanosec'][i] == m.header.stamp.nanosec
            if batch is msgs:
                assert cols['name.0'][i] == m.name[0]
                assert cols['velocity.3'][i] == m.velocity[3]
            else:
                assert cols['vector.y'][i] == m.vector.y
    # the JointState extractor puts rotor_1 first whatever the joint order
    cols, _ = decode_columns([ser(m) for m in msgs], msgs[0].__msgtype__, TS)
    vel = joint_state_data(cols, len(msgs))['velocity']
    assert vel[7].tolist() == [14.0, 7.0, 21.0, 28.0] and vel[8].tolist() == [8, 16, 24, 32]


def test_rclpy_serialized_cdr_decodes() -> None:
    """CDR from the real rmw typesupport (rclpy) decodes like rosbags' own."""
    serialization = pytest.importorskip('rclpy.serialization')
    from sensor_msgs.msg import Imu, JointState
    imu = Imu()
    imu.header.frame_id = 'quad/base_link'
    imu.header.stamp.sec, imu.header.stamp.nanosec = 12, 345
    imu.angular_velocity.x, imu.linear_acceleration.z = 0.25, 9.81
    imu.orientation.w = 1.0
    js = JointState()
    js.name = ['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4']
    js.velocity = [1.0, 2.0, 3.0, 4.0]
    js.effort = [5.0, 6.0, 7.0, 8.0]
    cols, nf = decode_columns([serialization.serialize_message(imu)] * 3,
                              'sensor_msgs/msg/Imu', TS)
    assert nf == 0 and cols['angular_velocity.x'][2] == 0.25
    assert cols['linear_acceleration.z'][0] == 9.81 and cols['header.stamp.nanosec'][1] == 345
    cols, nf = decode_columns([serialization.serialize_message(js)] * 2,
                              'sensor_msgs/msg/JointState', TS)
    assert nf == 0 and cols['effort.3'][1] == 8.0 and 'position.0' not in cols


def test_rosbag2_style_mcap_from_independent_writer(tmp_path: Path) -> None:
    """A bag laid out the way rosbag2 writes it (zstd chunks, its metadata) reads fine."""
    import mcap.writer as mcap_writer
    bag = tmp_path / 'ros2bag'
    bag.mkdir()
    msgdef, _ = TS.generate_msgdef('geometry_msgs/msg/Vector3Stamped', ros_version=2)
    qos = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n'
           '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
           '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n'
           '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
           '  avoid_ros_namespace_conventions: false')
    with open(bag / 'ros2bag_0.mcap', 'wb') as f:
        w = mcap_writer.Writer(f, compression=mcap_writer.CompressionType.ZSTD)
        w.start(profile='ros2', library='rosbag2-like')
        sid = w.register_schema('geometry_msgs/msg/Vector3Stamped', 'ros2msg', msgdef.encode())
        cid = w.register_channel('/attitude', 'cdr', sid, {
            'offered_qos_profiles': qos,
            'topic_type_hash': TS.hash_rihs01('geometry_msgs/msg/Vector3Stamped')})
        for i in range(300):
            w.add_message(cid, log_time=5_000_000_000 + i * 1_000_000,
                          publish_time=5_000_000_000 + i * 1_000_000,
                          data=ser(vector3_stamped(5.0 + i * DT, [0.01 * i, 0.0, 0.0])))
        w.finish()
    meta = {'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': 299_000_000},
        'starting_time': {'nanoseconds_since_epoch': 5_000_000_000}, 'message_count': 300,
        'topics_with_message_count': [{'topic_metadata': {
            'name': '/attitude', 'type': 'geometry_msgs/msg/Vector3Stamped',
            'serialization_format': 'cdr', 'offered_qos_profiles': qos,
            'type_description_hash': TS.hash_rihs01('geometry_msgs/msg/Vector3Stamped')},
            'message_count': 300}],
        'compression_format': '', 'compression_mode': '', 'relative_file_paths':
        ['ros2bag_0.mcap'], 'files': [{'path': 'ros2bag_0.mcap', 'starting_time':
                                       {'nanoseconds_since_epoch': 5_000_000_000},
                                       'duration': {'nanoseconds': 299_000_000},
                                       'message_count': 300}],
        'custom_data': None, 'ros_distro': 'jazzy'}}
    import yaml
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    b = read_bag_series(bag)
    att = b.series['attitude']
    assert len(att) == 300 and att['value'][299, 0] == pytest.approx(2.99)
    assert att.t[0] == pytest.approx(5.0)


def test_diagnostics_saturation(tmp_path: Path) -> None:
    diag = TS.types['diagnostic_msgs/msg/DiagnosticArray']
    status = TS.types['diagnostic_msgs/msg/DiagnosticStatus']
    kv = TS.types['diagnostic_msgs/msg/KeyValue']
    header = TS.types['std_msgs/msg/Header']
    stamp = TS.types['builtin_interfaces/msg/Time']
    bag = tmp_path / 'diag'
    with BagWriter(bag) as w:
        d = w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', [offered_qos()])
        a = w.add_topic('/attitude', 'geometry_msgs/msg/Vector3Stamped', [offered_qos()])
        for i in range(11):
            sat = 'true' if i in (3, 4) else 'false'
            msg = diag(header(stamp(i, 0), ''), [status(
                1, 'controller', 'ok', 'quad', [kv('saturated', sat), kv('count', '3')])])
            w.write(d, i * 10 ** 9, ser(msg))
            w.write(a, i * 10 ** 9, ser(vector3_stamped(float(i), [0, 0, 0])))
    b = read_bag_series(bag)
    assert len(b.diagnostics) == 11 and b.diagnostics[0].statuses[0]['name'] == 'controller'
    s = saturation_from_diagnostics(b.diagnostics, t_end=10.0)
    assert s is not None and s.time_saturated == pytest.approx(2.0)
    assert s.fraction == pytest.approx(0.2)


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(PKG_ROOT), env.get('PYTHONPATH', '')])
    return subprocess.run([sys.executable, '-m', 'quad_msgs_util.cli.analyze', *args],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


def test_analyze_cli(tmp_path: Path) -> None:
    _step_run(tmp_path / 'run1')
    res = _cli(['run1', '--step', '--voltage-limits', '0', '12'], tmp_path)
    assert res.returncode == 0, res.stderr
    out = tmp_path / 'run1_analysis'
    assert (out / 'report.md').exists() and (out / 'metrics.json').exists()
    assert json.loads((out / 'metrics.json').read_text())['settings']['mode'] == 'step'
    for bad in (['missing_bag'], ['run1', '--labels', 'a,b'], ['run1', '--mode', 'x'],
                ['run1', '--paper-reference', 'nope.json']):
        res = _cli(bad, tmp_path)
        assert res.returncode != 0, bad
        assert 'Traceback' not in res.stderr and len(res.stderr.strip().splitlines()) == 1, bad
