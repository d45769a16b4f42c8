"""The recorder as a user runs it: a subprocess, real DDS on localhost, SIGINT/SIGTERM."""

from __future__ import annotations

from contextlib import contextmanager
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any, Iterator, Sequence

from mcap_checks import assert_chunks_hold_messages, assert_rosbag2_layout
import pytest
from quad_msgs_util.bag.bag_writer import offered_qos
from quad_msgs_util.bag.receive_time import ReceiveTimes
from quad_msgs_util.bag.recording_qos import (
    is_compatible,
    qos_from_policies,
    subscription_qos_for,
)
from quad_msgs_util.bag.topic_selection import is_hidden, resolve_name, select_topics
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosReliability

PKG_ROOT = Path(__file__).resolve().parents[2] / 'quad_msgs_util'  # source tree


# -- pure parts ----------------------------------------------------------------------------------
def test_subscription_qos_rules() -> None:
    rel, be = offered_qos('reliable'), offered_qos('best_effort')
    tl = offered_qos('reliable', 'transient_local')
    assert subscription_qos_for([rel, rel]).reliability == 'reliable'
    assert subscription_qos_for([rel, be]).reliability == 'best_effort'
    assert subscription_qos_for([tl, tl]).durability == 'transient_local'
    assert subscription_qos_for([tl, rel]).durability == 'volatile'
    assert subscription_qos_for([]).reliability == 'best_effort'
    sub = subscription_qos_for([rel])
    assert is_compatible(sub, rel) and not is_compatible(sub, be)


def test_qos_from_policies() -> None:
    q: Qos = qos_from_policies(3, 0, 1, 2, 9223372036854775807, 0, 1, 1_500_000_000)
    assert q.reliability == QosReliability.RELIABLE and q.durability == QosDurability.VOLATILE
    assert q.deadline == (9223372036, 854775807) and q.lifespan == (0, 0)
    assert q.liveliness_lease_duration == (1, 500_000_000)
    assert qos_from_policies(99, 0, 99, 99).reliability == QosReliability.UNKNOWN


def test_topic_selection() -> None:
    graph = [('/a', ['std_msgs/msg/UInt32']), ('/_hidden', ['std_msgs/msg/UInt32']),
             ('/two', ['a/msg/A', 'b/msg/B']), ('/b', ['std_msgs/msg/UInt32'])]
    new, warn = select_topics(graph, None, {'/b'})
    assert new == [('/a', 'std_msgs/msg/UInt32')] and len(warn) == 1
    new, _ = select_topics(graph, None, set(), include_hidden=True)
    assert ('/_hidden', 'std_msgs/msg/UInt32') in new
    new, _ = select_topics(graph, {'/b'}, set())
    assert new == [('/b', 'std_msgs/msg/UInt32')]
    assert resolve_name('imu', '/quad1') == '/quad1/imu'
    assert resolve_name('/clock', '/q') == '/clock'
    assert is_hidden('/a/_b') and not is_hidden('/a/b')


def test_receive_times_never_go_backwards() -> None:
    times = ReceiveTimes()
    got = [times.stamp(t) for t in (10, 20, 5, 7, 20, 25, 0, 30)]
    assert got == [10, 20, 20, 20, 20, 25, 25, 30]
    assert times.backward_jumps == 2 and times.held_messages == 3
    assert times.largest_jump_ns == 25 and times.first_jump == (20, 5)
    assert 'backwards 2 time(s)' in times.summary() and ReceiveTimes().summary() == ''


# -- subprocess helpers --------------------------------------------------------------------------
@pytest.fixture(name='env')
def env_fixture(ros_env: dict[str, str]) -> dict[str, str]:
    """
    Return the test's ROS environment (own domain, loopback) with the source tree on PYTHONPATH.

    QUAD_TEST_DOMAIN_ID, when set, replaces the domain id (to stay in a range of one's own).
    """
    env = dict(ros_env)
    env['PYTHONPATH'] = os.pathsep.join([str(PKG_ROOT), env.get('PYTHONPATH', '')])
    env['ROS_DOMAIN_ID'] = os.environ.get('QUAD_TEST_DOMAIN_ID', env['ROS_DOMAIN_ID'])
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def _record(env: dict[str, str], args: Sequence[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'quad_msgs_util.cli.record', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)


def _finish(proc: subprocess.Popen, sig: int | None = signal.SIGINT,
            timeout: float = 30) -> tuple[int, str, str]:
    if sig is not None:
        proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


@contextmanager
def ros_node(env: dict[str, str], name: str) -> Iterator[Any]:
    """Yield an rclpy node in this process on the test's domain (loopback only)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy = pytest.importorskip('rclpy')
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node(name, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _wait_matched(node: Any, pubs: Sequence[Any], timeout: float = 20.0) -> None:
    import rclpy
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() == 0 for p in pubs):
        executor.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, 'recorder never subscribed'
    executor.remove_node(node)


def _publish_at(pubs: Sequence[Any], msgs: Sequence[Any], n: int, rate: float) -> None:
    t0 = time.monotonic()
    for i in range(n):
        for p, m in zip(pubs, msgs):
            m.data = i
            p.publish(m)
        delay = t0 + (i + 1) / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def _bag_counts(bag: Path) -> tuple[dict[str, int], dict[str, list[int]], dict[str, Any]]:
    with AnyReader([bag]) as r:
        values: dict[str, list[int]] = {}
        for c, _, raw in r.messages():
            values.setdefault(c.topic, []).append(int.from_bytes(raw[4:8], 'little'))
        conns = {c.topic: c for c in r.connections}
    return {t: len(v) for t, v in values.items()}, values, conns


# -- the recorder --------------------------------------------------------------------------------
@pytest.mark.integration
def test_record_sigint_exact_counts(tmp_path: Path, env: dict[str, str]) -> None:
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    n = 2000
    topics = ['alpha', 'beta', 'gamma']
    bag = tmp_path / 'rec'
    with ros_node(env, 'test_pub') as node:
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        pubs = [node.create_publisher(UInt32, t, qos) for t in topics]
        silent = node.create_publisher(UInt32, 'silent', qos)  # never publishes
        proc = _record(env, ['-o', str(bag), '--flush-period', '0.05', *topics, 'silent'])
        try:
            _wait_matched(node, [*pubs, silent])
            time.sleep(0.3)  # flush periods without any message
            _publish_at(pubs, [UInt32() for _ in pubs], n, 1000.0)
            for p in pubs:
                assert p.wait_for_all_acked(Duration(seconds=10))
        finally:
            rc, out, err = _finish(proc)
    assert rc == 0, err
    assert 'Traceback' not in err
    counts, values, conns = _bag_counts(bag)
    assert counts == {f'/{t}': n for t in topics}
    for t in topics:
        assert values[f'/{t}'] == list(range(n))
        q = conns[f'/{t}'].ext.offered_qos_profiles
        assert q and q[0].reliability == QosReliability.RELIABLE
    for t in topics:
        assert f'/{t}' in out and str(n) in out
    assert '/silent' in conns and conns['/silent'].msgcount == 0
    assert_chunks_hold_messages(bag / 'rec.mcap')
    assert_rosbag2_layout(bag / 'rec.mcap')


@pytest.mark.integration
def test_record_all_late_publisher_sigterm_sqlite(tmp_path: Path,
                                                  env: dict[str, str]) -> None:
    """--all picks up publishers that start after the recorder; QoS follows the publisher."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    bag = tmp_path / 'all'
    proc = _record(env, ['-o', str(bag), '--all', '--storage', 'sqlite3'])
    try:
        time.sleep(2.0)  # the recorder is up before any test publisher exists
        with ros_node(env, 'late_pub') as node:
            latched = node.create_publisher(UInt32, 'latched', QoSProfile(
                depth=10, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))
            for i in range(5):  # published before the recorder subscribes: durability matters
                latched.publish(UInt32(data=i))
            rel = node.create_publisher(UInt32, 'late', QoSProfile(
                depth=100, reliability=ReliabilityPolicy.RELIABLE))
            best = node.create_publisher(UInt32, 'lossy', QoSProfile(
                depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
            _wait_matched(node, [rel, best, latched])
            time.sleep(0.3)
            _publish_at([rel, best], [UInt32(), UInt32()], 500, 1000.0)
            assert rel.wait_for_all_acked(Duration(seconds=10))
            time.sleep(0.3)
    finally:
        rc, out, err = _finish(proc, signal.SIGTERM)
    assert rc == 0, err
    assert 'Traceback' not in err
    counts, values, conns = _bag_counts(bag)
    assert counts['/late'] == 500 and values['/late'] == list(range(500))
    assert values['/latched'] == list(range(5))
    assert counts['/lossy'] >= 450  # best effort on loopback: nearly all
    assert conns['/lossy'].ext.offered_qos_profiles[0].reliability == QosReliability.BEST_EFFORT
    tl = conns['/latched'].ext.offered_qos_profiles[0]
    assert tl.durability == QosDurability.TRANSIENT_LOCAL
    assert (bag / 'metadata.yaml').exists() and any(bag.glob('*.db3'))


@pytest.mark.integration
def test_record_sim_time_and_duration(tmp_path: Path, env: dict[str, str]) -> None:
    """--use-sim-time stamps with /clock, held when a rogue /clock goes back; --duration ends."""
    from builtin_interfaces.msg import Time
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import UInt32

    bag = tmp_path / 'sim'
    with ros_node(env, 'sim_pub') as node:
        clock = node.create_publisher(Clock, '/clock', 10)
        rogue = node.create_publisher(Clock, '/clock', 10)
        pub = node.create_publisher(UInt32, 'simmed', QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE))
        proc = _record(env, ['-o', str(bag), '--use-sim-time', '--duration', '8', 'simmed'])
        try:
            _wait_matched(node, [pub, clock])
            for i in range(100):
                clock.publish(Clock(clock=Time(sec=1000, nanosec=i * 10_000_000)))
                time.sleep(0.002)
                if i in (30, 60):  # a rogue /clock: back to 0 s, twice
                    rogue.publish(Clock(clock=Time(sec=0, nanosec=0)))
                    time.sleep(0.002)
                pub.publish(UInt32(data=i))
                time.sleep(0.006)
            rc, out, err = _finish(proc, None, timeout=30)
        finally:
            if proc.poll() is None:
                _finish(proc)
    assert rc == 0, err
    assert 'Traceback' not in err
    with AnyReader([bag]) as r:
        stamps = [t for _, t, _ in r.messages()]
        duration = r.duration
    assert len(stamps) == 100
    # all but possibly the very first message carry a /clock time of 1000.xx s, also those
    # received while the rogue /clock said 0 s (they keep the latest recorded time)
    assert sum(1000e9 <= t < 1001e9 for t in stamps) >= 98
    assert stamps == sorted(stamps)
    if stamps[0] >= 1000e9:
        assert duration < 1.5e9
    assert err.count('/clock went backwards') == 1, err  # warned once
    assert 'the clock went backwards 2 time(s)' in out, out


def test_existing_output_refused(tmp_path: Path, env: dict[str, str]) -> None:
    out = tmp_path / 'exists'
    out.mkdir()
    proc = _record(env, ['-o', str(out), 'topic'])
    rc, _, err = _finish(proc, None)
    assert rc == 1
    assert 'exists' in err and 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1
    assert not any(out.iterdir())


@pytest.mark.parametrize('args', [[], ['-o', 'x'], ['-o', 'x', '--all', 't'],
                                  ['-o', 'x', '--storage', 'bag1', 't'],
                                  ['-o', 'x', '--duration', '-1', 't'],
                                  ['--recover', 'x', '--all'], ['--recover', 'x', 't']])
def test_bad_arguments_one_line(tmp_path: Path, env: dict[str, str], args: list[str]) -> None:
    res = subprocess.run([sys.executable, '-m', 'quad_msgs_util.cli.record', *args],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=60)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and 'Traceback' not in res.stderr
    assert not (tmp_path / 'x').exists()


@pytest.mark.integration
def test_recorder_sigkill_then_recover(tmp_path: Path, env: dict[str, str]) -> None:
    """A SIGKILLed recorder loses at most the last second; `record --recover` repairs it."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    bag = tmp_path / 'killed'
    with ros_node(env, 'kill_pub') as node:
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        pubs = [node.create_publisher(UInt32, t, qos) for t in ('k1', 'k2')]
        proc = _record(env, ['-o', str(bag), 'k1', 'k2'])
        try:
            _wait_matched(node, pubs)
            rate, n = 1000.0, 2500
            _publish_at(pubs, [UInt32(), UInt32()], n, rate)
            safe = n - int(1.2 * rate)  # published more than ~1 s before the kill
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.communicate(timeout=30)
    assert not (bag / 'metadata.yaml').exists()
    res = subprocess.run([sys.executable, '-m', 'quad_msgs_util.cli.record', '--recover',
                          str(bag)], capture_output=True, text=True, env=env, timeout=60)
    assert res.returncode == 0, res.stderr
    _, values, _ = _bag_counts(bag)
    for topic in ('/k1', '/k2'):
        ids = values[topic]
        assert ids == list(range(len(ids))) and len(ids) >= safe, (topic, len(ids), safe)


@pytest.mark.integration
def test_record_full_disk_one_line_then_recover_elsewhere(tmp_path: Path,
                                                          env: dict[str, str]) -> None:
    """A full disk stops the recorder in one line with the counts; --recover -o saves the bag."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from small_disk import small_disk
    from std_msgs.msg import UInt8MultiArray

    with small_disk(tmp_path / 'disk', 2048) as disk:
        bag = disk / 'full'
        with ros_node(env, 'fill_pub') as node:
            pub = node.create_publisher(UInt8MultiArray, 'fill', QoSProfile(
                depth=100, reliability=ReliabilityPolicy.RELIABLE))
            proc = _record(env, ['-o', str(bag), 'fill'])
            try:
                _wait_matched(node, [pub])
                msg = UInt8MultiArray(data=bytes(16_384))
                deadline = time.monotonic() + 30
                while proc.poll() is None and time.monotonic() < deadline:
                    pub.publish(msg)
                    time.sleep(0.002)
                rc, out, err = _finish(proc, None)
            finally:
                if proc.poll() is None:
                    _finish(proc)
        assert rc == 1, (out, err)
        errors = [line for line in err.splitlines() if not line.startswith('[INFO]')]
        assert 'Traceback' not in err and len(errors) == 1, err  # the node's log is INFO
        assert errors[0].startswith('record: error: cannot write ')
        assert 'No space left on device' in errors[0] and '--recover' in errors[0]
        written = int(out.split('stopped ')[1].split(': ')[1].split()[0])
        assert written > 0 and f'/fill  {written:>9d}' in out, out
        assert not (bag / 'metadata.yaml').exists()
        cli = [sys.executable, '-m', 'quad_msgs_util.cli.record', '--recover', str(bag)]
        res = subprocess.run(cli, capture_output=True, text=True, env=env, timeout=60)
        assert res.returncode == 1 and 'Traceback' not in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1 and '--output' in res.stderr
        assert f'holds {written} recoverable messages' in res.stdout, res.stdout
        res = subprocess.run([*cli, '-o', str(tmp_path / 'saved')], capture_output=True,
                             text=True, env=env, timeout=60)
        assert res.returncode == 0, res.stderr
    counts, _, _ = _bag_counts(tmp_path / 'saved')
    assert counts == {'/fill': written}
    assert_chunks_hold_messages(tmp_path / 'saved' / 'full.mcap')
