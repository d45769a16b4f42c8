"""
The plant node as an adapter around quad_plant.supervisor: one smoke test per path.

The node is built in this process, in a private rclpy Context on the test's own ROS_DOMAIN_ID,
and never spun: the tests call its callbacks and timers directly and capture what each
publisher is given (the decisions themselves are unit-tested in
quad_plant/test/test_plant_supervisor.py).

- commands: raw bytes of every kind reach the supervisor, its counters and capped
  ``last_error`` reach /diagnostics, a clamped command reaches the motors;
- realtime: the failsafe goes WARN at once, queued old commands (SIGSTOP/SIGCONT of the
  controller) do not release it, a fresh one does;
- lockstep: /diagnostics is stamped in simulated time; a stalled lockstep stays WARN although
  the watchdog re-publishes, and is OK at the next answer;
- a second node publishing motor_command: ERROR at once when both send (the writers'
  publication sequence numbers interleave), with the ``refuse`` policy set at run time every
  command is refused, OK again when it is gone;
- run-time parameters: a rejected value keeps the old one, an accepted one reaches the
  supervisor (post-set callback).
"""

from __future__ import annotations

import math
import time
from typing import Any

from node_harness import plant
import pytest


ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
NS = 1_000_000_000


def take(node: Any, topic: str) -> list[Any]:
    """Return the messages published on ``topic`` since the last call (forget every topic)."""
    found = [m for t, m in node.captured if t.endswith(topic)]
    node.captured.clear()
    return found


def diagnostics(node: Any, publish: bool = True) -> tuple[int, dict[str, str], Any]:
    """Return level, values (with the message) and stamp [ns] of the last /diagnostics."""
    if publish:
        node._publish_diagnostics()
    arrays = take(node, '/diagnostics')
    assert arrays, 'no /diagnostics published'
    status = arrays[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    values['message'] = status.message
    stamp = arrays[-1].header.stamp
    return ord(status.level), values, stamp.sec * NS + stamp.nanosec


def command_bytes(stamp_ns: int, volts: float = 6.0, names: Any = ROTORS) -> bytes:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    message = JointState(name=list(names), effort=[volts] * 4)
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
    return serialize_message(message)


def advance(node: Any) -> None:
    """Realtime ticks that step the physics (the first tick only sets the time origin)."""
    node._realtime_tick()
    time.sleep(0.004)
    node._realtime_tick()


def now_ns(node: Any) -> int:
    return node.get_clock().now().nanoseconds


# -- commands ----------------------------------------------------------------------------------
def test_commands_reach_the_supervisor_and_diagnostics(ros_domain_id: int) -> None:
    with plant(ros_domain_id) as node:
        node._on_command_raw(command_bytes(now_ns(node), 7.0))
        advance(node)
        assert list(take(node, 'rotor_speeds')[-1].effort) == [7.0] * 4
        for _ in range(20):  # a flood of one kind: one log line
            node._on_command_raw(command_bytes(now_ns(node), names=ROTORS[:3] + ('prop',)))
        node._on_command_raw(b'\x00\x01\x00')
        huge = 'x' * 1_000_000  # issue #12 item 9: a 1 MB joint name
        node._on_command_raw(command_bytes(now_ns(node), names=(huge,) + ROTORS[1:]))
        level, values, _ = diagnostics(node)
        assert values['rejected_unknown_name'] == '21' and values['rejected_malformed'] == '1'
        assert values['bad_commands'] == '22' and values['commands_received'] == '1'
        assert len(values['last_error']) < 400, len(values['last_error'])
        assert all(len(text) < 400 for _, text in node.log.lines)
        assert len(node.log.find('(unknown_name)')) == 1, node.log.lines
        node._on_command_raw(command_bytes(now_ns(node), 1e9))  # clamped to the supply
        advance(node)
        motor = node.vehicle.motor
        assert list(take(node, 'rotor_speeds')[-1].effort) == [motor.voltage_max] * 4
        assert level == 0 and diagnostics(node)[1]['clamped_commands'] == '1'


def test_realtime_failsafe_ignores_queued_old_commands(ros_domain_id: int) -> None:
    with plant(ros_domain_id, command_timeout=0.05) as node:
        node._on_command_raw(command_bytes(now_ns(node), 7.0))
        advance(node)
        time.sleep(0.08)  # the controller is stopped (SIGSTOP): commands go stale
        node._realtime_tick()
        level, values, _ = diagnostics(node, publish=False)  # published at the transition
        assert level == 1 and values['failsafe'] == 'true', values
        hover = node.sim.hover_voltage
        # SIGCONT: the controller answers the states it had queued, 0.47-0.49 s old.
        for age in (0.49, 0.48, 0.47):
            node._on_command_raw(command_bytes(now_ns(node) - round(age * NS), 9.0))
        node._realtime_tick()
        assert list(take(node, 'rotor_speeds')[-1].effort) == [hover] * 4
        level, values, _ = diagnostics(node)
        assert level == 1 and values['failsafe'] == 'true', 'old commands released it'
        assert values['stale_commands'] == '3'
        node._on_command_raw(command_bytes(now_ns(node), 6.5))  # a fresh answer
        level, values, _ = diagnostics(node, publish=False)
        assert level == 0 and values['failsafe'] == 'false'
        advance(node)
        assert list(take(node, 'rotor_speeds')[-1].effort) == [6.5] * 4
        assert node.log.find('failsafe released', 'info')


# -- lockstep ----------------------------------------------------------------------------------
def test_lockstep_stall_warns_and_diagnostics_in_simulated_time(ros_domain_id: int) -> None:
    with plant(ros_domain_id, time_mode='lockstep', min_subscribers=0,
               lockstep_timeout=0.05) as node:
        node._lockstep_watchdog()  # starts: publishes the state at t = 0
        assert [m.header.stamp.nanosec for m in take(node, 'imu')] == [0]
        node._on_command_raw(command_bytes(0))
        assert [m.header.stamp.nanosec for m in take(node, 'imu')] == [2_000_000]
        level, values, stamp = diagnostics(node)
        assert level == 0 and stamp == 2_000_000, 'not stamped in simulated time'
        for _ in range(3):  # the controller was killed: re-published, and WARN throughout
            time.sleep(0.07)
            node._lockstep_watchdog()
            assert [m.header.stamp.nanosec for m in take(node, 'imu')] == [2_000_000]
            level, values, stamp = diagnostics(node)
            assert level == 1 and values['lockstep_stalled'] == 'true', values
            assert values['message'] == 'lockstep stalled at t=0.002 s: no command'
        assert int(values['lockstep_timeouts']) == 3 and stamp == 2_000_000
        assert len(node.log.find('lockstep stalled at t=0.002 s', 'warning')) == 1
        node._on_command_raw(command_bytes(2_000_000))  # a controller answers again
        level, values, stamp = diagnostics(node)
        assert level == 0 and values['lockstep_stalled'] == 'false' and stamp == 4_000_000


# -- command sources ---------------------------------------------------------------------------
def test_second_command_source_is_an_error(ros_domain_id: int) -> None:
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    with plant(ros_domain_id) as node:
        first = Node('controller', context=node.context)
        second = Node('controller', namespace='rogue', context=node.context)
        try:
            first.create_publisher(JointState, '/motor_command', 10)
            node._count_command_sources()
            assert node.supervisor.command_sources == 1 and not node.supervisor.has_news
            rogue = second.create_publisher(JointState, '/motor_command', 10)
            node._count_command_sources()
            assert node.supervisor.command_sources == 2
            assert diagnostics(node)[0] == 0, 'a second publisher that never sent'
            for sequence in (101, 1, 102, 2):  # both send: the writers' numbers interleave
                node._on_command_with_info(command_bytes(now_ns(node), 7.0),
                                           {'publication_sequence_number': sequence})
            level, values, _ = diagnostics(node, publish=False)  # published at once
            assert level == 2 and values['command_sources'] == '2', values
            assert node.log.find("'/rogue/controller'", 'error'), node.log.lines
            node._on_command_raw(command_bytes(now_ns(node), 7.0))
            assert node.supervisor.voltages == [7.0] * 4  # warn: still applied
            result = node.set_parameters([Parameter('multiple_command_sources',
                                                    value='refuse')])[0]
            assert result.successful and diagnostics(node, False)[1]['multiple_command_sources'] \
                == 'refuse'
            node._on_command_raw(command_bytes(now_ns(node), 9.0))
            level, values, _ = diagnostics(node)
            assert values['refused_commands'] == '1' and node.supervisor.voltages == [7.0] * 4
            assert level == 2 and 'refusing' in values['message']
            second.destroy_publisher(rogue)
            node._count_command_sources()
            node._on_command_raw(command_bytes(now_ns(node), 6.5))
            level, values, _ = diagnostics(node)
            assert level == 0 and node.supervisor.voltages == [6.5] * 4
        finally:
            first.destroy_node()
            second.destroy_node()


# -- parameters --------------------------------------------------------------------------------
def test_runtime_parameters_rejected_old_kept(ros_domain_id: int) -> None:
    from rclpy.parameter import Parameter
    with plant(ros_domain_id) as node:
        def set_one(**values: Any) -> Any:
            return node.set_parameters([Parameter(k, value=v) for k, v in values.items()])[0]
        for values in ({'failsafe': 'parachute'}, {'command_timeout': math.nan},
                       {'command_timeout': -1.0}, {'publish_rate': 100.0},
                       {'vehicle_file': '/tmp/other.yaml'},
                       {'multiple_command_sources': 'ignore'}, {'lockstep_timeout': 1}):
            result = set_one(**values)
            print(f'{values}: {result.reason}')
            assert not result.successful and result.reason, values
        settings = node.supervisor.settings
        assert (settings.failsafe, settings.command_timeout) == ('hover', 0.1)
        assert settings.multiple_command_sources == 'warn' and settings.lockstep_timeout == 0.5
        assert set_one(failsafe='off', lockstep_timeout=2.0).successful
        assert (settings.failsafe, settings.lockstep_timeout) == ('off', 2.0)
        assert node.get_parameter('failsafe').value == 'off'


def test_startup_overrides_checked_before_declaring(ros_domain_id: int) -> None:
    """One line naming the parameter; another node's override (attitude_sim) is left alone."""
    with pytest.raises(ValueError, match=r"^parameter failsafe = 'parachute': must be one of "
                                         r'hover, off$'):
        with plant(ros_domain_id, failsafe='parachute'):
            pass
    with pytest.raises(ValueError, match=r'^parameter publish_rate = 500: is INTEGER, must be '
                                         r'DOUBLE \(write 500\.0\)$'):
        with plant(ros_domain_id, publish_rate=500):
            pass
    with pytest.raises(ValueError, match=r"^parameter use_sim_time = 'yes': is STRING, must be "
                                         r'BOOL$'):  # rclpy's own parameter: checked too
        with plant(ros_domain_id, use_sim_time='yes'):
            pass
    with plant(ros_domain_id, k1=0.3, command_timeout=0.2) as node:
        assert not node.has_parameter('k1')
        assert node.supervisor.settings.command_timeout == 0.2
        described = node.describe_parameter('command_timeout')
        assert described.floating_point_range[0].to_value == 60.0


def test_graph_query_after_context_shutdown_is_a_clean_stop(ros_domain_id: int) -> None:
    """A signal shuts the context down while the sources timer runs: a normal stop."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    with plant(ros_domain_id) as node:
        rclpy.shutdown(context=node.context)
        with pytest.raises(ExternalShutdownException):
            node._count_command_sources()
