"""
The lockstep coordinator node as an adapter around quad_plant.lockstep_barrier.

The node is built in this process, in a private rclpy Context on the test's own ROS_DOMAIN_ID,
and never spun: the tests call its callbacks and timers directly and capture what each
publisher is given (the barrier's decisions are unit-tested in
quad_plant/test/test_lockstep_barrier.py; the whole over DDS in
test_multi_vehicle_lockstep.py).

- answers go on as the bytes that came (not decoded, not re-encoded), after the one /clock;
- bytes that are no JointState are counted and logged once, never forwarded, no traceback;
- the start gate: an imu subscription per vehicle once every plant and controller is in the
  graph, dropped at the vehicle's first answer; a vehicle whose plant goes leaves and the
  others go on; until every vehicle is there the log says what is missing;
- a stall is WARN in the log and at once in /diagnostics;
- parameters: bad start-up values are one-line errors naming the parameter; a run-time
  stall_timeout reaches the barrier.
"""

from __future__ import annotations

from contextlib import contextmanager
import math
import time
from typing import Any, Iterator

from node_harness import LogCapture
import pytest

pytestmark = pytest.mark.integration

NS = 1_000_000_000
VEHICLES = ['v0', 'v1', 'v2', 'v3']


@contextmanager
def coordinator(ros_domain_id: int, **parameters: Any) -> Iterator[Any]:
    """Yield a coordinator in a Context of this test only; its publishes are captured."""
    rclpy = pytest.importorskip('rclpy')
    from quad_plant.lockstep_coordinator import LockstepCoordinator
    from rclpy.parameter import Parameter
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        parameters.setdefault('vehicles', VEHICLES)
        node = LockstepCoordinator(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in parameters.items()])
        node.captured = []
        for publisher in [node.clock_pub, node.diagnostics_pub, *node.command_pubs.values()]:
            publisher.publish = (lambda message, topic=publisher.topic_name:
                                 node.captured.append((topic, message)))
        node.log = LogCapture()
        node.get_logger = lambda: node.log
        try:
            yield node
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def take(node: Any, topic: str) -> list[Any]:
    """Return what was published on ``topic`` since the last call (forget every topic)."""
    found = [m for t, m in node.captured if t == topic]
    node.captured.clear()
    return found


def command_bytes(stamp_ns: int, volts: float = 6.0) -> bytes:
    """Return a controller's motor command (its encoder's bytes), stamped ``stamp_ns``."""
    from quad_msgs_util.ros.cdr_codec import JointStateEncoder
    from quad_msgs_util.ros.qos_profiles import ROTOR_NAMES
    return JointStateEncoder(ROTOR_NAMES).encode(stamp_ns, [100.0] * 4, [volts] * 4)


def diagnostics(node: Any, publish: bool = True) -> tuple[int, dict[str, str]]:
    """Level and values (with the message) of the last /diagnostics."""
    if publish:
        node._publish_diagnostics()
    status = take(node, '/diagnostics')[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    values['message'] = status.message
    return ord(status.level), values


def test_answers_go_on_unchanged_after_the_clock_once_every_vehicle_answered(
        ros_domain_id: int) -> None:
    with coordinator(ros_domain_id) as node:
        sent = {name: command_bytes(4 * NS // 1000, 6.0 + i) for i, name in enumerate(VEHICLES)}
        for name in VEHICLES[:3]:
            node._on_answer(name, sent[name])
        assert not node.captured  # held until the fourth answer
        node._on_answer('v3', sent['v3'])
        topics = [topic for topic, _ in node.captured]
        assert topics == ['/clock'] + [f'/{name}/motor_command' for name in VEHICLES]
        clock = node.captured[0][1].clock
        assert (clock.sec, clock.nanosec) == (0, 4_000_000)
        for topic, message in node.captured[1:]:
            assert message == sent[topic.split('/')[1]]  # the very bytes
        node.captured.clear()
        level, values = diagnostics(node)
        assert level == 0 and values['releases'] == '1' and values['commands_forwarded'] == '4'
        assert values['sim_time'] == '0.004000'


def test_bytes_that_are_no_command_are_counted_not_forwarded(ros_domain_id: int) -> None:
    with coordinator(ros_domain_id, vehicles=['v0']) as node:
        for _ in range(5):
            node._on_answer('v0', b'\x00\x01\x00')
        node._on_answer('v0', b'garbage' * 1000)
        assert not node.captured
        assert len(node.log.find('v0: dropped a command', 'warning')) == 1
        assert diagnostics(node)[1]['malformed_commands'] == '6'
        assert all(len(text) < 400 for _, text in node.log.lines)


def test_start_gate_leaving_and_waiting(ros_domain_id: int, monkeypatch: Any) -> None:
    with coordinator(ros_domain_id) as node:
        presence = {name: (False, False) for name in VEHICLES}
        monkeypatch.setattr(node, '_presence', lambda name: presence[name])
        node.last_waiting_line = -math.inf
        node._watch_graph()
        (line,) = node.log.find('waiting for 4 of 4 vehicles')
        assert ('v0 (no plant on v0/imu and v0/motor_command, no controller on '
                '/v0/pending_motor_command)') in line
        assert not node.gate_subs
        presence.update({name: (True, True) for name in VEHICLES})
        node._watch_graph()
        assert sorted(node.gate_subs) == VEHICLES
        assert [s.topic_name for s in node.gate_subs.values()] == [f'/{n}/imu' for n in VEHICLES]
        for name in VEHICLES[:3]:
            node._on_answer(name, command_bytes(0))
        assert sorted(node.gate_subs) == ['v3']  # dropped at each vehicle's first answer
        node.captured.clear()
        presence['v3'] = (False, True)  # v3's plant exits
        node._watch_graph()
        assert [t for t, _ in node.captured if t != '/diagnostics'] == [
            '/clock', '/v0/motor_command', '/v1/motor_command', '/v2/motor_command']
        assert node.log.find('vehicle v3 left (its plant gone); 3 go on', 'warning')
        assert diagnostics(node)[1]['left_vehicles'] == 'v3'


def test_a_stall_is_warn_at_once(ros_domain_id: int) -> None:
    with coordinator(ros_domain_id, vehicles=['v0', 'v1'], stall_timeout=0.01) as node:
        node._on_answer('v0', command_bytes(0))
        time.sleep(0.03)
        node._watchdog()
        assert node.log.find('lockstep stalled at the start: no answer from v1', 'warning')
        level, values = diagnostics(node, publish=False)  # published with the warning
        assert level == 1 and values['lockstep_stalled'] == 'true' and values['awaited'] == 'v1'


@pytest.mark.parametrize('name, value, reason', [
    ('vehicles', [], 'parameter vehicles = []: give at least one'),
    ('vehicles', ['v0', 'v1', 'v0'], 'parameter vehicles[2] = '),
    ('vehicles', ['v0', 'bad name'], 'parameter vehicles[1] = '),
    ('vehicles', 'v0', 'parameter vehicles = '),
    ('clock_rate', 0.0, 'parameter clock_rate = 0.0: out of range'),
    ('stall_timeout', 5, 'parameter stall_timeout = 5: is INTEGER, must be DOUBLE'),
])
def test_bad_start_up_parameters_are_one_line_errors(ros_domain_id: int, name: str,
                                                     value: Any, reason: str) -> None:
    with pytest.raises(ValueError) as error:
        with coordinator(ros_domain_id, **{name: value}):
            pass
    assert str(error.value).startswith(reason), str(error.value)
    assert '\n' not in str(error.value)


def test_run_time_stall_timeout_reaches_the_barrier(ros_domain_id: int) -> None:
    from rclpy.parameter import Parameter
    with coordinator(ros_domain_id) as node:
        result = node.set_parameters([Parameter('stall_timeout', value=2.5)])[0]
        assert result.successful and node.barrier.stall_timeout == 2.5
        result = node.set_parameters([Parameter('clock_rate', value=0.5)])[0]
        assert not result.successful and node.barrier.clock_period_ns == NS // 100
