"""
controller_node as an adapter of the input guard: a smoke per path, issue #12 injected.

One in-process smoke per input path, and the hostile inputs of issue #12 injected into the
real node, one each.

In-process tests build the node in a private rclpy Context on the test's own ROS_DOMAIN_ID and
never spin it: they call the subscription callbacks (with serialized bytes where the
subscription is raw, as DDS hands them over), the timers and ``set_parameters`` directly and
capture what each publisher is given. The rules themselves are unit-tested in
quad_control/test/test_input_guard.py; here each test shows that the node uses them:

- #12.1 an IMU stamped now + 1000 s during a 60 s ramp is rejected (``stamp``) and the ramp
  goes on (before: the reference jumped to the ramp's end and stayed there);
- #12.2 the trajectory subscription is raw and its size is checked before decoding;
- #12.3-5 run-time ``fuzzy_file`` set to a deeply nested file, an alias bomb, a FIFO, a 200 MB
  file, /etc/passwd: refused in one line that quotes nothing, the loaded law kept, commands
  still answered; at start-up the same files are one line on stderr and exit code 2;
- #12.9 a 1 MB joint name gives a short ``last_error`` in /diagnostics;
- a trajectory stamped years ahead is reported as scheduled, with its start;
- #13: every law starts with its own gains logged and switches at run time with the
  cross-fade; V follows the law's layout (none under PID, said in /diagnostics); the fuzzy law
  stuck at rest is said once with the remedy and cleared (state stamps, no timing); the rule
  strengths are the engine's (and reach a real subscriber: the one DDS smoke here).

The reader of trajectory bytes is checked against rclpy's serializer (property-based).
About 10 s, most of it the start-up processes.
"""

from __future__ import annotations

from contextlib import contextmanager
import math
import os
from pathlib import Path
import signal
import time
from typing import Any, Iterator, Sequence

from hypothesis import given, HealthCheck, settings, strategies as st
from node_harness import built_node
import pytest
import ros_processes

launcher = ros_processes.launcher  # fixture

NS = 1_000_000_000
AXES = ('roll', 'pitch', 'yaw')
SECRET = 'hunter2-SECRET-marker'


# -- harness -------------------------------------------------------------------------------------
@contextmanager
def controller(domain_id: int, **parameters: Any) -> Iterator[Any]:
    """Yield a controller node (private context), its publishes captured, its log kept."""
    from quad_control.controller_node import ControllerNode, make_controller
    with built_node(ControllerNode, make_controller, domain_id, parameters) as (node, log):
        node.log = log.lines
        yield node


def on(node: Any, topic: str) -> list[Any]:
    return [m for t, m in node.published if t.endswith(topic)]


def diagnostics(node: Any) -> dict[str, str]:
    node._publish_diagnostics()
    status = on(node, 'diagnostics')[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    values['message'] = status.message
    values['level'] = int.from_bytes(status.level, 'little') if isinstance(
        status.level, bytes) else int(status.level)
    return values


def imu_bytes(stamp_ns: int, roll: float = 0.0) -> bytes:
    from quad_msgs_util.ros.cdr_codec import ImuEncoder
    return ImuEncoder('base_link').encode(
        stamp_ns, (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)), (0.0, 0.0, 0.0),
        (0.0, 0.0, 9.81))


def trajectory_bytes(axes: Sequence[str], times: Sequence[float],
                     positions: Sequence[Sequence[float]], start_ns: int = 0) -> bytes:
    from quad_msgs_util.ros.conversions import joint_trajectory
    from rclpy.serialization import serialize_message
    return serialize_message(joint_trajectory(axes, times, positions, start_ns=start_ns))


def set_parameter(node: Any, name: str, value: Any) -> Any:
    from rclpy.parameter import Parameter
    return node.set_parameters([Parameter(name, value=value)])[0]


# -- #12.1: future stamps ------------------------------------------------------------------------
@pytest.mark.integration
def test_future_stamped_imu_does_not_end_the_trajectory(ros_domain_id: int) -> None:
    with controller(ros_domain_id) as node:
        now = time.time_ns()  # the node's clock is the system clock here
        node._on_trajectory_raw(trajectory_bytes(['roll'], [0.0, 60.0], [[0.0], [1.0]]))
        node._on_imu_raw(imu_bytes(now))
        node._on_imu_raw(imu_bytes(now + 1000 * NS))  # one forged state, 1000 s ahead
        node._on_imu_raw(imu_bytes(now + 4 * 10**6))
        commands = on(node, 'motor_command')
        references = [m.vector.x for m in on(node, 'attitude_reference')]
        assert len(commands) == 2, 'the forged state was answered'
        assert references[-1] < 0.01, f'the ramp jumped to {references[-1]}'
        assert node.references.trajectory is not None, 'the forged stamp ended the ramp'
        values = diagnostics(node)
        assert values['rejected_imu_stamp'] == '1', values
        assert 'ahead of the controller clock' in values['last_error']
        assert [t for level, t in node.log if 'rejected imu (stamp)' in t]


# -- #12.2: trajectory size ----------------------------------------------------------------------
@pytest.mark.integration
def test_trajectory_longer_than_the_limit_is_refused_from_its_length(
        ros_domain_id: int) -> None:
    with controller(ros_domain_id, max_trajectory_points=100) as node:
        times = [k * 0.01 for k in range(101)]
        node._on_trajectory_raw(trajectory_bytes(AXES, times, [[0.1, 0.0, 0.0]] * 101))
        assert node.references.trajectory is None
        values = diagnostics(node)
        assert values['rejected_trajectory_size'] == '1', values
        assert 'more than max_trajectory_points 100' in values['last_error']
        node._on_trajectory_raw(trajectory_bytes(AXES, times[:100], [[0.1, 0.0, 0.0]] * 100))
        assert len(node.references.trajectory.times) == 100
        assert [t for _, t in node.log if t.startswith('trajectory accepted: 100 points')]
        assert set_parameter(node, 'max_trajectory_points', 200).successful
        assert node.guard.settings.max_trajectory_points == 200  # applied post-set
        node._on_trajectory_raw(trajectory_bytes(AXES, times, [[0.1, 0.0, 0.0]] * 101))
        assert len(node.references.trajectory.times) == 101


# -- #12.9 and scheduled trajectories ------------------------------------------------------------
@pytest.mark.integration
def test_huge_joint_name_gives_a_short_last_error(ros_domain_id: int) -> None:
    with controller(ros_domain_id) as node:
        node._on_trajectory_raw(trajectory_bytes(['r' * 1_000_000], [1.0], [[0.1]]))
        values = diagnostics(node)
        assert values['rejected_trajectory_joint_names'] == '1'
        assert len(values['last_error']) <= 300, len(values['last_error'])
        assert all(len(text) <= 400 for _, text in node.log)


@pytest.mark.integration
def test_trajectory_stamped_years_ahead_is_reported_as_scheduled(ros_domain_id: int) -> None:
    with controller(ros_domain_id) as node:
        now = time.time_ns()
        node._on_imu_raw(imu_bytes(now))
        start = now + 3 * 365 * 86400 * NS
        node._on_trajectory_raw(trajectory_bytes(['roll'], [0.0, 1.0], [[0.0], [0.2]], start))
        values = diagnostics(node)
        assert values['trajectory'] == 'scheduled', values
        assert float(values['trajectory_start_s']) == pytest.approx(start * 1e-9)
        assert float(values['trajectory_starts_in_s']) == pytest.approx(3 * 365 * 86400, 1e-6)
        assert 'scheduled at t=' in values['message'] and values['level'] == 0
        assert [t for _, t in node.log if 'starts at t=' in t and '(in 94608000' in t]
        node._on_trajectory_raw(trajectory_bytes(['roll'], [0.0, 60.0], [[0.0], [0.2]]))
        node._on_imu_raw(imu_bytes(now + 2 * 10**6))
        assert diagnostics(node)['trajectory'] == 'active'


# -- one smoke per callback path -----------------------------------------------------------------
@pytest.mark.integration
def test_each_input_path_counts_logs_and_reports(ros_domain_id: int) -> None:
    from geometry_msgs.msg import Vector3Stamped
    from quad_control.input_guard import INPUT_ERRORS
    with controller(ros_domain_id) as node:
        now = time.time_ns()
        for _ in range(20):  # a flood of one kind: one log line (throttled)
            node._on_imu_raw(imu_bytes(now)[:-8])
        bad = Vector3Stamped()
        bad.vector.x = math.nan
        node._on_setpoint(bad)
        node._on_trajectory_raw(trajectory_bytes(['roll'], [1.0, 1.0], [[0.1], [0.2]]))
        steep = Vector3Stamped()
        steep.vector.x, steep.vector.y, steep.vector.z = 3.0, -2.0, 7.0
        node._on_setpoint(steep)
        node._on_imu_raw(imu_bytes(now))
        reference = on(node, 'attitude_reference')[-1].vector
        assert (reference.x, reference.y) == (1.3, -1.3)
        assert reference.z == pytest.approx(7.0 - 2 * math.pi)
        values = diagnostics(node)
        assert values['rejected_imu_malformed'] == '20' and values['rejected_imu'] == '20'
        assert values['rejected_setpoint_non_finite'] == '1'
        assert values['rejected_trajectory_times'] == '1'
        assert values['clamped_setpoints'] == '1' and values['wrapped_setpoints'] == '1'
        assert values['updates'] == '1' and values['message'] == 'lyapunov: running'
        for source, kinds in INPUT_ERRORS.items():
            assert sum(int(values[f'rejected_{source}_{k}']) for k in kinds) == \
                int(values[f'rejected_{source}'])
        lines = [t for _, t in node.log]
        assert sum('rejected imu (malformed)' in t for t in lines) == 1, lines
        assert any(t.startswith('setpoint accepted: roll 1.300000 pitch -1.300000')
                   for t in lines)


@pytest.mark.integration
def test_stale_state_and_recovery(ros_domain_id: int) -> None:
    with controller(ros_domain_id, state_timeout=0.05) as node:
        node._on_imu_raw(imu_bytes(time.time_ns()))
        time.sleep(0.08)
        node._check_stale()
        values = {kv.key: kv.value for kv in on(node, 'diagnostics')[-1].status[0].values}
        assert values['stale'] == 'true' and node.guard.stale
        node._on_imu_raw(imu_bytes(time.time_ns()))
        assert diagnostics(node)['stale'] == 'false'
        assert len(on(node, 'motor_command')) == 2


# -- parameters at run time ----------------------------------------------------------------------
def hostile_files(tmp: Path) -> dict[str, str]:
    """Files that crashed, hung or leaked through fuzzy_file (issue #12.3-5)."""
    deep = tmp / 'deep.yaml'
    deep.write_text('[' * 500 + ']' * 500)
    lines = ['a0: &a0 [laugh]'] + [f'a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * 9) + ']'
                                   for k in range(1, 10)]
    bomb = tmp / 'bomb.yaml'
    bomb.write_text('\n'.join(lines) + '\n')
    fifo = tmp / 'fifo.yaml'
    os.mkfifo(fifo)
    huge = tmp / 'huge.yaml'
    with open(huge, 'wb') as stream:
        stream.truncate(200 * 1024 * 1024)
    secret = tmp / 'secret.yaml'
    secret.write_text(f'{SECRET}: 1\nsystems: "{SECRET}"\n')
    files = {'deep': str(deep), 'bomb': str(bomb), 'fifo': str(fifo), 'huge': str(huge),
             'secret': str(secret)}
    if os.path.isfile('/etc/passwd'):
        files['passwd'] = '/etc/passwd'
    return files


@pytest.mark.integration
def test_hostile_fuzzy_files_are_refused_at_run_time(ros_domain_id: int,
                                                     tmp_path: Path) -> None:
    def blocked(*_: Any) -> None:
        raise AssertionError('set_parameters(fuzzy_file) blocked for 10 s')
    previous = signal.signal(signal.SIGALRM, blocked)
    signal.alarm(10)
    try:
        with controller(ros_domain_id) as node:
            fuzzy = node.controller.laws['fuzzy']
            now = time.time_ns()
            tried = hostile_files(tmp_path)
            for what, path in tried.items():
                started = time.perf_counter()
                result = set_parameter(node, 'fuzzy_file', path)
                took = time.perf_counter() - started
                print(f'{what}: refused in {took * 1e3:.1f} ms: {result.reason}')
                assert not result.successful, what
                assert result.reason.startswith(f'parameter fuzzy_file: {path}: '), result
                assert '\n' not in result.reason and len(result.reason) < 400
                assert SECRET not in result.reason and 'root:' not in result.reason
                assert 'laugh' not in result.reason
                assert node.controller.laws['fuzzy'] is fuzzy
                # The old value kept: the default, declared as its path (issue 16).
                from quad_control.fuzzy import default_fuzzy_file
                assert node.get_parameter('fuzzy_file').value == default_fuzzy_file()
                now += 2 * 10**6
                node._on_imu_raw(imu_bytes(now))  # the loop still answers
            assert len(on(node, 'motor_command')) == len(tried), 'a command was missed'
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.integration
def test_runtime_parameters_checked_then_applied(ros_domain_id: int, tmp_path: Path) -> None:
    from quad_control.fuzzy import default_fuzzy_file
    broken = tmp_path / 'broken.yaml'
    broken.write_text('systems: [roll, pitch\n')
    with controller(ros_domain_id) as node:
        fuzzy = node.controller.laws['fuzzy']
        gains = node.controller.laws['lyapunov'].gains
        refused = {
            'controller': set_parameter(node, 'controller', 'bang_bang'),
            'k1 < 0': set_parameter(node, 'k1', -1.0),
            'k2 nan': set_parameter(node, 'k2', math.nan),
            'k3 = 0': set_parameter(node, 'k3', 0.0),
            'blend_time inf': set_parameter(node, 'blend_time', math.inf),
            'fuzzy_file malformed': set_parameter(node, 'fuzzy_file', str(broken)),
            'fuzzy_file missing': set_parameter(node, 'fuzzy_file', str(tmp_path / 'no.yaml')),
            'vehicle_file': set_parameter(node, 'vehicle_file', str(tmp_path / 'x.yaml')),
            'max_tilt type': set_parameter(node, 'max_tilt', 'steep'),
            'max_stamp_jump range': set_parameter(node, 'max_stamp_jump', 0.0),
        }
        for what, result in refused.items():
            print(f'{what}: {result.reason}')
            assert not result.successful and result.reason, what
        assert "'bang_bang'" in refused['controller'].reason
        assert str(broken) in refused['fuzzy_file malformed'].reason
        assert node.controller.laws['fuzzy'] is fuzzy
        assert node.controller.laws['lyapunov'].gains == gains
        assert set_parameter(node, 'fuzzy_file', default_fuzzy_file()).successful
        assert node.controller.laws['fuzzy'] is not fuzzy
        assert set_parameter(node, 'k1', 0.07).successful
        assert node.controller.laws['lyapunov'].gains[0] == 0.07
        assert set_parameter(node, 'max_tilt', 0.5).successful
        assert node.guard.settings.max_tilt == 0.5
        assert set_parameter(node, 'max_stamp_jump', 1.0).successful
        assert node.guard.settings.max_stamp_jump == 1.0
        # a zero blend time set in the middle of a cross-fade ends it
        now = time.time_ns()
        assert set_parameter(node, 'controller', 'fuzzy').successful
        node._on_imu_raw(imu_bytes(now))
        assert node.controller.law_name == 'fuzzy' and node.controller._previous_law
        assert set_parameter(node, 'blend_time', 0.0).successful
        assert node.controller._previous_law is None
        node._on_imu_raw(imu_bytes(now + 2 * 10**6))
        assert node.updates == 2
        # the table laws' gains: declared, checked, applied after the check
        assert not set_parameter(node, 'pid.roll_rate_p', -1.0).successful
        assert set_parameter(node, 'pid.roll_rate_p', 0.08).successful
        assert node.controller.law_parameters()['pid.roll_rate_p'] == 0.08


@pytest.mark.integration
def test_law_table_parameters_at_start_up(ros_domain_id: int) -> None:
    """Overrides of pid.*/lqr.* reach the laws (the scenario runner passes them so)."""
    with controller(ros_domain_id, **{'pid.roll_rate_p': 0.1, 'lqr.roll_r_torque': 50}) as node:
        values = node.controller.law_parameters()
        assert values['pid.roll_rate_p'] == 0.1 and values['lqr.roll_r_torque'] == 50.0
        assert node.get_parameter('lqr.roll_r_torque').value == 50.0
    with pytest.raises(ValueError, match=r'^parameter pid.roll_rate_p = -1.0: out of range '
                                         r'\[0.0, 10.0\] N m s/rad$'):
        with controller(ros_domain_id, **{'pid.roll_rate_p': -1.0}):
            pass


# -- #13: every law behind `controller` ----------------------------------------------------------
@pytest.mark.integration
def test_every_law_starts_with_its_own_gains_in_the_log(ros_domain_id: int) -> None:
    from quad_control.attitude_controller import LAWS
    words = {'lyapunov': 'gains k1=0.05, k2=0.05, k3=0.5',
             'fuzzy': "fuzzy_file the default (the paper's) (rules: roll 6, pitch 6, yaw 6)",
             'pid': 'pid.roll_rate_p=0.06', 'lqr': 'lqr.', 'geometric': 'geometric.'}
    assert set(words) == set(LAWS)
    for law in LAWS:
        with controller(ros_domain_id, controller=law) as node:
            described = node.describe_parameter('controller')
            assert described.additional_constraints == f'one of {", ".join(LAWS)}'
            refused = set_parameter(node, 'controller', 'bang_bang').reason
            assert all(name in refused for name in LAWS), refused
            first = node.log[0][1]
            print(first)
            assert first.startswith(f'controller {law}, vehicle os4, '), first
            assert words[law] in first, first
            assert 'k1=' not in first or law == 'lyapunov', first


@pytest.mark.integration
def test_every_law_switches_at_run_time_with_the_cross_fade(ros_domain_id: int) -> None:
    """
    Switch lyapunov -> pid -> lqr -> geometric -> fuzzy -> lyapunov over the real node.

    At each switch the torque starts at the old law's, is half-way at half the blend time and
    is the new law's after it; V follows the law's layout (none for PID: nothing published,
    /diagnostics says why).
    """
    from quad_msgs_util.ros.cdr_codec import ImuEncoder
    encoder = ImuEncoder('base_link')
    blend = 0.2
    with controller(ros_domain_id, blend_time=blend) as node:
        updates = []
        real_update = node.controller.update

        def update(state: Any, reference: Any) -> Any:
            updates.append((state, reference, node.controller._previous_law))
            return real_update(state, reference)
        node.controller.update = update
        now = 1000 * NS  # behind the clock is accepted; small times keep the fractions exact
        sequence = ('pid', 'lqr', 'geometric', 'fuzzy', 'lyapunov')
        old = 'lyapunov'
        node._on_imu_raw(imu_bytes(now, 0.2))
        for law in sequence:
            assert set_parameter(node, 'controller', law).successful
            before = {topic: len(on(node, topic)) for topic in ('/lyapunov', 'lyapunov_rate')}
            for fraction in (0.0, 0.5, 1.05):
                stamp = now + int((0.5 + fraction * blend) * NS)
                # rates, so that the fuzzy rules fire (at e_dot = 0 none does)
                node._on_imu_raw(encoder.encode(
                    stamp, (math.sin(0.1), 0.0, 0.0, math.cos(0.1)), (0.3, -0.2, 0.1),
                    (0.0, 0.0, 9.81)))
                state, reference, _ = updates[-1]
                torque = on(node, 'control_effort')[-1].wrench.torque
                new_torque = node.controller.laws[law].torques(state, reference)
                old_torque = node.controller.laws[old].torques(state, reference)
                expected = [o + min(fraction, 1.0) * (n - o)
                            for o, n in zip(old_torque, new_torque)]
                assert [torque.x, torque.y, torque.z] == pytest.approx(expected, abs=1e-12), \
                    (old, law, fraction)
            assert node.controller.law_name == law and node.controller._previous_law is None
            assert any(t.startswith(f'law switched to {law} at t=') for _, t in node.log)
            values = diagnostics(node)
            assert values['controller'] == law and values['message'] == f'{law}: running'
            published = on(node, '/lyapunov')[before['/lyapunov']:]
            rates = on(node, 'lyapunov_rate')[before['lyapunov_rate']:]
            assert len(rates) == len(published)
            if law == 'pid':
                assert published == [], 'pid published a V'
                assert values['lyapunov'] == ('none: pid has no Lyapunov function; nothing is '
                                              'published on lyapunov and lyapunov_rate')
            else:
                assert len(published) == 3
                v = published[-1].vector
                expected_v = node.controller.laws[law].lyapunov(state, reference)
                assert (v.x, v.y, v.z) == pytest.approx(expected_v, rel=1e-12)
                layout = 'total' if law == 'geometric' else 'per_axis'
                assert values['lyapunov'].startswith(f'{layout}: ')
                if law == 'geometric':
                    assert v.x > 0.0 and v.y == v.z == 0.0
            now += NS
            old = law


# -- #13: the fuzzy law from rest, and which rule acts -------------------------------------------
def imu_moving(stamp_ns: int, roll: float, rates: Sequence[float]) -> bytes:
    from quad_msgs_util.ros.cdr_codec import ImuEncoder
    return ImuEncoder('base_link').encode(
        stamp_ns, (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)), tuple(rates),
        (0.0, 0.0, 9.81))


def setpoint_message(roll: float) -> Any:
    from geometry_msgs.msg import Vector3Stamped
    message = Vector3Stamped()
    message.vector.x = roll
    return message


@pytest.mark.integration
def test_fuzzy_law_stuck_at_rest_is_said_once_with_the_remedy_and_cleared(
        ros_domain_id: int) -> None:
    """
    The paper's rule base at rest with a 10 deg roll setpoint: no rule fires, nothing moves.

    Times are the IMU stamps (as in lockstep), 10 ms apart, so nothing depends on timing.
    Nobody subscribes to the rule strengths here: the warning does not need them published.
    """
    from quad_control.controller_node import FROM_REST_FILE
    period = 10_000_000
    with controller(ros_domain_id, controller='fuzzy') as node:
        node.rule_strengths_pub.get_subscription_count = lambda: 0

        def warnings() -> list[str]:
            return [t for level, t in node.log if level == 'warning']
        node._on_setpoint(setpoint_message(math.radians(10.0)))
        now = 1000 * NS
        for _ in range(90):  # 0.9 s at rest
            node._on_imu_raw(imu_bytes(now))
            now += period
        assert warnings() == [] and diagnostics(node)['fuzzy_idle_axes'] == 'none'
        for _ in range(110):  # to 2 s: said once, at 1 s
            node._on_imu_raw(imu_bytes(now))
            now += period
        assert len(warnings()) == 1, warnings()
        line = warnings()[0]
        print(line)
        assert line.startswith('fuzzy: roll: no fuzzy rule has fired for 1.0 s with an error '
                               'of -10.0 deg (threshold 2.0 deg): '), line
        assert 'remedy: set fuzzy_file to ' in line and FROM_REST_FILE in line
        remedy = line.split('set fuzzy_file to ', 1)[1].split(' ', 1)[0]
        assert os.path.isfile(remedy), f'the remedy names a file that is not there: {remedy}'
        values = diagnostics(node)
        assert values['level'] == 1 and values['fuzzy_idle_axes'] == 'roll', values
        assert values['message'].startswith('fuzzy: no rule fires on roll') and \
            remedy in values['message']
        assert all(m.wrench.torque.x == 0.0 for m in on(node, 'control_effort')), \
            'a rule acted after all'
        # a roll rate: the rules fire, the warning clears (said once)
        node._on_imu_raw(imu_moving(now, 0.0, (0.05, 0.0, 0.0)))
        now += period
        cleared = [t for level, t in node.log if level == 'info' and 'warning cleared' in t]
        assert cleared == ['fuzzy: roll: fuzzy rules act again (a rule fires again): warning '
                           'cleared'], node.log[-3:]
        values = diagnostics(node)
        assert values['level'] == 0 and values['message'] == 'fuzzy: running'
        assert values['fuzzy_idle_axes'] == 'none'
        # stuck again, then another law: cleared too
        for _ in range(120):
            node._on_imu_raw(imu_bytes(now))
            now += period
        assert len(warnings()) == 2 and diagnostics(node)['level'] == 1
        assert set_parameter(node, 'controller', 'lyapunov').successful
        node._on_imu_raw(imu_bytes(now))
        now += period
        assert node.log[-1][1] == ('fuzzy: roll: fuzzy rules act again (fuzzy law no longer '
                                   'active): warning cleared'), node.log[-2:]
        assert diagnostics(node)['fuzzy_idle_axes'] == 'none'
        # the remedy: the from-rest rule base acts at rest, so nothing is said
        assert set_parameter(node, 'fuzzy_file', remedy).successful
        assert set_parameter(node, 'controller', 'fuzzy').successful
        for _ in range(200):
            node._on_imu_raw(imu_bytes(now))
            now += period
        assert len(warnings()) == 2, warnings()
        assert on(node, 'control_effort')[-1].wrench.torque.x != 0.0


def strengths_by_definition(system: Any, *inputs: float) -> list[float]:
    """Each rule's min (and) or max (or) of its clause memberships, inputs clipped."""
    values = {v.name: (v, min(max(x, v.universe[0]), v.universe[1]))
              for v, x in zip(system.inputs, inputs)}
    out = []
    for rule in system.rules:
        grades = [values[name][0].sets[set_name].value(values[name][1])
                  for name, set_name in rule.antecedents]
        out.append(min(grades) if rule.connective == 'and' else max(grades))
    return out


@pytest.mark.integration
def test_rule_strengths_are_the_engines_and_published_only_when_asked(
        ros_domain_id: int) -> None:
    from quad_control.fuzzy import default_fuzzy_file
    with controller(ros_domain_id, controller='fuzzy', blend_time=0.0) as node:
        updates = []
        real_update = node.controller.update

        def update(state: Any, reference: Any) -> Any:
            updates.append((state, reference))
            return real_update(state, reference)
        node.controller.update = update
        law = node.controller.laws['fuzzy']
        systems = {'roll': law.roll_system, 'pitch': law.pitch_system, 'yaw': law.yaw_system}
        node._on_setpoint(setpoint_message(0.1))
        now = 1000 * NS
        for roll, rates in ((0.3, (0.2, -0.4, 0.1)), (-0.05, (-0.6, 0.01, -0.02)),
                            (0.0, (0.0, 0.0, 0.0))):
            node._on_imu_raw(imu_moving(now, roll, rates))
            message = on(node, 'fuzzy_rule_strengths')[-1]
            assert (message.header.stamp.sec, message.header.stamp.nanosec) == (now // NS,
                                                                                now % NS)
            assert list(message.velocity) == [] and list(message.effort) == []
            state, reference = updates[-1]
            (errors, e_dots) = law.errors(state, reference)
            names, strengths = list(message.name), list(message.position)
            k = 0
            for axis, e, e_dot in zip(AXES, errors, e_dots):
                system = systems[axis]
                mine = strengths[k:k + len(system.rules)]
                assert names[k:k + len(system.rules)] == [f'{axis}/rule_{r}'
                                                          for r in range(len(system.rules))]
                assert mine == list(system.rule_strengths(e, e_dot))
                assert mine == pytest.approx(strengths_by_definition(system, e, e_dot),
                                             rel=1e-12, abs=1e-300)
                # the engine's own clip levels: per output set, the max of its rules' strengths
                levels = system.clip_levels(e, e_dot)
                for set_name, level in levels.items():
                    assert level == max([s for s, rule in zip(mine, system.rules)
                                         if rule.consequent == set_name], default=0.0)
                fired = system.evaluate_detailed(e, e_dot)[1]
                assert fired == any(s > 0.0 for s in mine), (axis, e, e_dot)
                k += len(system.rules)
            assert k == len(names)
            now += 2_000_000
        assert any(p > 0.0 for p in on(node, 'fuzzy_rule_strengths')[0].position)
        assert all(p == 0.0 for p in on(node, 'fuzzy_rule_strengths')[-1].position)  # e_dot 0
        from_rest = os.path.join(os.path.dirname(default_fuzzy_file()),
                                 'fuzzy_lyapunov_from_rest.yaml')
        assert set_parameter(node, 'fuzzy_file', from_rest).successful
        node._on_imu_raw(imu_moving(now, 0.3, (0.0, 0.0, 0.0)))
        now += 2_000_000
        law = node.controller.laws['fuzzy']
        message = on(node, 'fuzzy_rule_strengths')[-1]
        assert len(message.name) == sum(len(getattr(law, f'{axis}_system').rules)
                                        for axis in AXES)
        assert max(message.position) > 0.0  # ours acts at rest
        count = len(on(node, 'fuzzy_rule_strengths'))
        node.rule_strengths_pub.get_subscription_count = lambda: 0  # lazy: nobody listens
        node._on_imu_raw(imu_moving(now, 0.3, (0.2, 0.0, 0.0)))
        node.rule_strengths_pub.get_subscription_count = lambda: 1
        assert set_parameter(node, 'controller', 'pid').successful  # only under the fuzzy law
        node._on_imu_raw(imu_moving(now + 2_000_000, 0.3, (0.2, 0.0, 0.0)))
        assert len(on(node, 'fuzzy_rule_strengths')) == count


@pytest.mark.integration
def test_rule_strengths_reach_a_subscriber_over_dds(ros_domain_id: int) -> None:
    """The one DDS smoke of fuzzy_rule_strengths: a real subscriber gets a JointState."""
    import rclpy
    from quad_control.controller_node import make_controller
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    received: list[Any] = []
    try:
        node = make_controller(context=context, parameter_overrides=[
            Parameter('controller', value='fuzzy')])
        listener = rclpy.create_node('strengths_listener', context=context)
        listener.create_subscription(JointState, 'fuzzy_rule_strengths', received.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(listener)
        deadline = time.monotonic() + 20.0
        while not node.rule_strengths_pub.get_subscription_count():
            assert time.monotonic() < deadline, 'the listener never matched'
            executor.spin_once(timeout_sec=0.05)
        node._on_imu_raw(imu_moving(1000 * NS, 0.3, (0.2, -0.4, 0.1)))
        while not received:
            assert time.monotonic() < deadline, 'no fuzzy_rule_strengths arrived'
            executor.spin_once(timeout_sec=0.05)
        message = received[0]
        assert message.name[0] == 'roll/rule_0' and len(message.name) == 18
        assert len(message.position) == 18 and max(message.position) > 0.0
        assert message.header.stamp.sec == 1000
        executor.shutdown()
        node.destroy_node()
        listener.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_reset_transients_ends_the_fade_and_forgets_v() -> None:
    from quad_control.attitude_controller import AttitudeController
    from quad_control.reference import AttitudeReference
    from quad_control.measured_state import AttitudeState
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    controller = AttitudeController(load_vehicle(default_vehicle_file()))
    state = AttitudeState(1.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    controller.update(state, AttitudeReference())
    controller.switch('fuzzy', 1.0)
    controller.update(state, AttitudeReference())
    controller.reset_transients()
    output = controller.update(AttitudeState(1.01, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0),
                               AttitudeReference())
    assert output.lyapunov_rate == (0.0, 0.0, 0.0)
    faded = controller.update(AttitudeState(1.02, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0),
                              AttitudeReference())
    pure = controller.laws['fuzzy'].torques(AttitudeState(1.02, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0),
                                            AttitudeReference())
    assert faded.torque == pytest.approx(pure)


# -- the trajectory reader against rclpy's serializer --------------------------------------------
@st.composite
def trajectory_messages(draw: Any) -> Any:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    message = JointTrajectory()
    message.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    message.header.stamp.nanosec = draw(st.integers(0, 2**32 - 1))
    # C strings of UTF-8: no NUL, no lone surrogate (rclpy cannot serialize one at all)
    text = st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
                   max_size=9)
    message.header.frame_id = draw(text)
    message.joint_names = draw(st.lists(text, max_size=3))
    widths = draw(st.tuples(*[st.integers(0, 4)] * 4))
    value = st.floats(allow_nan=False)
    for _ in range(draw(st.integers(0, 7))):
        point = JointTrajectoryPoint()
        point.positions, point.velocities, point.accelerations, point.effort = (
            draw(st.lists(value, min_size=w, max_size=w)) for w in widths)
        point.time_from_start = Duration(sec=draw(st.integers(-2**31, 2**31 - 1)),
                                         nanosec=draw(st.integers(0, 2**32 - 1)))
        message.points.append(point)
    return message


@settings(max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(message=trajectory_messages())
def test_trajectory_reader_matches_rclpy(message: Any) -> None:
    from quad_control.input_guard import arrays_from_message
    from quad_control.trajectory_cdr import read_trajectory
    from rclpy.serialization import serialize_message
    read = read_trajectory(serialize_message(message), 100)
    expected = arrays_from_message(message)
    assert read.stamp_ns == expected.stamp_ns
    assert read.joint_names == list(message.joint_names)
    assert read.times.tolist() == expected.times.tolist()
    assert read.positions.tolist() == expected.positions.tolist()
    assert read.velocities.tolist() == expected.velocities.tolist()


# -- start-up, as processes ----------------------------------------------------------------------
@pytest.mark.integration
def test_hostile_files_at_startup_are_one_line_exit_2(launcher: Any, install_exe: Any,
                                                      tmp_path: Path) -> None:
    files = hostile_files(tmp_path)
    cases = {f'fuzzy {what}': ('quad_control', 'controller_node', f'fuzzy_file:={path}',
                               'fuzzy_file') for what, path in files.items()}
    cases.update({
        'vehicle deep (controller)': ('quad_control', 'controller_node',
                                      f'vehicle_file:={files["deep"]}', 'vehicle_file'),
        'vehicle deep (plant)': ('quad_plant', 'plant_node', f'vehicle_file:={files["deep"]}',
                                 'vehicle_file'),
        'max_stamp_jump range': ('quad_control', 'controller_node', 'max_stamp_jump:=0.0',
                                 'max_stamp_jump'),
        'max_trajectory_points type': ('quad_control', 'controller_node',
                                       'max_trajectory_points:=1.5', 'max_trajectory_points'),
    })
    processes = {what: launcher.start(what, [install_exe(pkg, exe), '--ros-args', '-p', param])
                 for what, (pkg, exe, param, _) in cases.items()}  # all at once: ~3 s
    for what, (*_, name) in cases.items():
        process = processes[what]
        process.assert_parameter_refused(name, what)
        assert SECRET not in process.text()
        assert 'root:' not in process.text() and 'laugh' not in process.text()


def test_trajectory_tool_refuses_what_the_controller_would(capsys: Any) -> None:
    """#12.2: the tool refuses more than max_trajectory_points, warns above best-effort size."""
    from quad_control.cli.trajectory import main
    assert main(['trajectory', '--preset', 'paper', '--sample-period', '0.01']) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith('error: 6301 points: more than the controller accepts '
                            '(max_trajectory_points 5000)'), error
    from quad_control.cli.trajectory import (build_trajectory, parse_arguments, size_problems,
                                             trajectory_message)
    args = parse_arguments(['--preset', 'paper', '--sample-period', '0.01',
                            '--max-points', '9000'])
    trajectory = build_trajectory(args)
    refused, warning = size_problems(trajectory, trajectory_message(trajectory), 9000)
    assert refused is None and 'may be lost on the way' in warning


# -- issue #16: the standard setpoint interfaces -------------------------------------------------
def quaternion_message(values: Sequence[float]) -> Any:
    from geometry_msgs.msg import QuaternionStamped
    message = QuaternionStamped()
    q = message.quaternion
    q.x, q.y, q.z, q.w = values
    return message


def thrust_message(force: Sequence[float], torque: Sequence[float] = (0.0, 0.0, 0.0)) -> Any:
    from geometry_msgs.msg import WrenchStamped
    message = WrenchStamped()
    message.header.frame_id = 'base_link'
    f, t = message.wrench.force, message.wrench.torque
    f.x, f.y, f.z = force
    t.x, t.y, t.z = torque
    return message


def rate_message(rates: Sequence[float]) -> Any:
    from geometry_msgs.msg import Vector3Stamped
    message = Vector3Stamped()
    message.vector.x, message.vector.y, message.vector.z = rates
    return message


@pytest.mark.integration
def test_quaternion_setpoint_is_held_like_the_euler_one(ros_domain_id: int) -> None:
    from quad_msgs_util.attitude_math import quaternion_from_euler
    with controller(ros_domain_id) as node:
        now = time.time_ns()
        node._on_setpoint_quaternion(quaternion_message(quaternion_from_euler(0.2, -0.1, 0.5)))
        node._on_imu_raw(imu_bytes(now))
        reference = on(node, 'attitude_reference')[-1].vector
        assert (reference.x, reference.y, reference.z) == pytest.approx((0.2, -0.1, 0.5))
        for garbage in ((0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 3.0)):
            node._on_setpoint_quaternion(quaternion_message(garbage))
        node._on_setpoint_quaternion(quaternion_message(quaternion_from_euler(1.45, 0.0, 0.0)))
        node._on_imu_raw(imu_bytes(now + 2 * 10**6))
        assert on(node, 'attitude_reference')[-1].vector.x == 1.3  # max_tilt, as Euler's
        values = diagnostics(node)
        assert values['rejected_quaternion_setpoint_norm'] == '2', values
        assert values['rejected_quaternion_setpoint_non_finite'] == '1'
        assert values['rejected_quaternion_setpoint'] == '3'
        assert values['clamped_setpoints'] == '1' and values['level'] == 0
        lines = [t for _, t in node.log]
        assert any(t.startswith('quaternion setpoint accepted: roll 0.200000') for t in lines)
        assert any('rejected quaternion_setpoint (norm)' in t for t in lines)


@pytest.mark.integration
def test_thrust_setpoint_replaces_the_feed_forward_until_it_is_old(ros_domain_id: int) -> None:
    with controller(ros_domain_id, thrust_timeout=0.3) as node:
        now = time.time_ns()
        weight = node.vehicle.mass * node.vehicle.gravity
        node._on_imu_raw(imu_bytes(now))
        assert on(node, 'control_effort')[-1].wrench.force.z == pytest.approx(weight)
        node._on_thrust_setpoint(thrust_message((0.0, 0.0, 8.0)))
        for garbage in (((0.0, 0.0, -1.0),), ((0.0, 0.0, math.nan),),
                        ((0.5, 0.0, 8.0),), ((0.0, 0.0, 8.0), (0.0, 0.0, 0.1)),
                        ((0.0, 0.0, 100.0),)):
            node._on_thrust_setpoint(thrust_message(*garbage))
        node._on_imu_raw(imu_bytes(now + 100 * 10**6))
        assert on(node, 'control_effort')[-1].wrench.force.z == 8.0
        values = diagnostics(node)
        assert values['thrust'] == 'thrust_setpoint 8.000 N'
        assert values['thrust_setpoint_age_s'] == '0.100'
        for kind in ('negative', 'non_finite', 'components', 'limit'):
            assert int(values[f'rejected_thrust_setpoint_{kind}']) >= 1, (kind, values)
        assert values['rejected_thrust_setpoint'] == '5'
        node._on_imu_raw(imu_bytes(now + 301 * 10**6))  # 0.301 s of states' time: old
        assert on(node, 'control_effort')[-1].wrench.force.z == pytest.approx(weight)
        values = diagnostics(node)
        assert values['thrust'] == 'hover feed-forward'
        assert values['thrust_setpoint_expiries'] == '1'
        warnings = [t for level, t in node.log if level == 'warning']
        assert any('back to the hover feed-forward' in t for t in warnings), warnings
        assert not any('Traceback' in t for _, t in node.log)


@pytest.mark.integration
def test_rate_setpoint_under_pid_and_refused_once_under_lyapunov(ros_domain_id: int) -> None:
    with controller(ros_domain_id, rate_timeout=0.2, blend_time=0.0) as node:
        now = time.time_ns()
        node._on_imu_raw(imu_bytes(now))
        for _ in range(5):
            node._on_rate_setpoint(rate_message((0.5, 0.0, 0.0)))
        assert node.references.rates.value is None
        values = diagnostics(node)
        assert values['rejected_rate_setpoint_unsupported'] == '5'
        assert values['rate_setpoint'].startswith('none: lyapunov takes no body rates')
        refusals = [t for level, t in node.log if 'takes no body-rate setpoints' in t]
        assert refusals == ['rejected rate_setpoint (unsupported): law lyapunov takes no '
                            'body-rate setpoints (pid and geometric do): ignored']
        assert set_parameter(node, 'controller', 'pid').successful
        node._on_rate_setpoint(rate_message((0.5, 0.0, 0.0)))  # the law being switched to
        node._on_rate_setpoint(rate_message((math.nan, 0.0, 0.0)))
        node._on_rate_setpoint(rate_message((0.0, 20.0, 0.0)))
        node._on_imu_raw(imu_bytes(now + 10 * 10**6))
        effort = on(node, 'control_effort')[-1].wrench.torque
        assert effort.x > 0.0 and abs(effort.y) < 1e-12  # rolls right, holds pitch
        values = diagnostics(node)
        assert values['rate_setpoint'] == 'tracking 0.500, 0.000, 0.000'
        assert values['rejected_rate_setpoint_non_finite'] == '1'
        assert values['rejected_rate_setpoint_limit'] == '1'
        node._on_imu_raw(imu_bytes(now + 211 * 10**6, 0.1))  # old: level at the heading
        assert on(node, 'attitude_reference')[-1].vector.x == 0.0
        assert diagnostics(node)['rate_setpoint_expiries'] == '1'
        assert any('levelled at yaw' in t for level, t in node.log if level == 'warning')


@pytest.mark.integration
def test_reference_marker_is_the_reference_at_the_vehicle(ros_domain_id: int) -> None:
    from quad_control.reference import multiply
    with pytest.raises(ValueError, match=r"^parameter frame_prefix = '/v0': must be auto"):
        with controller(ros_domain_id, frame_prefix='/v0'):
            pass
    with controller(ros_domain_id, frame_prefix='quad7') as node:
        now = time.time_ns()
        node._on_setpoint(setpoint_message(0.3))
        node._on_imu_raw(imu_bytes(now, 0.1))
        node._on_imu_raw(imu_bytes(now + 2 * 10**6, 0.1))  # within 0.1 s wall: throttled
        arrays = on(node, 'attitude_reference_marker')
        assert len(arrays) == 1 and len(arrays[0].markers) == 3
        x_arrow = arrays[0].markers[0]
        assert x_arrow.header.frame_id == 'quad7/base_link' and x_arrow.type == x_arrow.ARROW
        q = x_arrow.pose.orientation
        body = (math.sin(0.05), 0.0, 0.0, math.cos(0.05))
        world = multiply(body, (q.x, q.y, q.z, q.w))  # the arrow's attitude in the world
        assert world == pytest.approx((math.sin(0.15), 0.0, 0.0, math.cos(0.15)), abs=1e-12)
        assert x_arrow.header.stamp.nanosec == now % NS


@pytest.mark.integration
@pytest.mark.parametrize('topic', ['attitude_setpoint_quaternion', 'thrust_setpoint',
                                   'rate_setpoint', 'attitude_reference_marker'])
def test_setpoint_topics_over_dds(ros_domain_id: int, topic: str) -> None:
    """One DDS smoke per new topic: garbage counted, then a good one in the reference."""
    import rclpy
    from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
    from quad_control.controller_node import make_controller
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray
    kinds = {'attitude_setpoint_quaternion': (QuaternionStamped, quaternion_message,
                                              (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0998, 0.995)),
             'thrust_setpoint': (WrenchStamped, thrust_message, (0.0, 0.0, -2.0),
                                 (0.0, 0.0, 7.5)),
             'rate_setpoint': (Vector3Stamped, rate_message, (math.nan, 0.0, 0.0),
                               (0.0, 0.0, 0.4))}
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = SingleThreadedExecutor(context=context)
    try:
        node = make_controller(context=context, parameter_overrides=[
            Parameter('controller', value='geometric')])
        peer = rclpy.create_node('setpoint_peer', context=context)
        executor.add_node(node)
        executor.add_node(peer)
        deadline = time.monotonic() + 20.0

        def spin_until(condition: Any, what: str) -> None:
            while not condition():
                assert time.monotonic() < deadline, what
                executor.spin_once(timeout_sec=0.05)

        now = time.time_ns()
        node._on_imu_raw(imu_bytes(now))
        if topic == 'attitude_reference_marker':
            received: list[Any] = []
            peer.create_subscription(MarkerArray, topic, received.append, 10)
            spin_until(node.marker_pub.get_subscription_count, 'the listener never matched')
            node._on_imu_raw(imu_bytes(now + 2 * 10**6))
            spin_until(lambda: received, 'no marker arrived')
            assert len(received[0].markers) == 3
            return
        msg_type, build, garbage, good = kinds[topic]
        publisher = peer.create_publisher(msg_type, topic, 10)
        spin_until(lambda: publisher.get_subscription_count(), 'the controller never matched')
        source = {'attitude_setpoint_quaternion': 'quaternion_setpoint'}.get(topic, topic)
        spin_until(lambda: publisher.publish(build(garbage)) or node.guard.rejected[source],
                   'the garbage was never counted')
        held = {'attitude_setpoint_quaternion': lambda: node.references.setpoint[2] > 0.19,
                'thrust_setpoint': lambda: node.references.thrust.value == 7.5,
                'rate_setpoint': lambda: node.references.rates.value == (0.0, 0.0, 0.4)}[topic]
        spin_until(lambda: publisher.publish(build(good)) or held(), 'the setpoint never held')
        assert not node.guard.rejected_kinds.get(f'{source}_unsupported')
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
