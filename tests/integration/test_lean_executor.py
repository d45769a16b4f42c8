"""
LeanExecutor, the nodes' default executor, does every job of rclpy's SingleThreadedExecutor.

In-process rclpy (own context, the test's domain, loopback only): timers, subscriptions
(typed and raw), services and clients, coroutine callbacks and tasks, entities created and
destroyed while spinning, exceptions, QoS events, shutdown.
"""

from __future__ import annotations

from contextlib import contextmanager
import os
import time
from typing import Any, Callable, Iterator

import pytest

rclpy = pytest.importorskip('rclpy')

from quad_msgs_util.ros.lean_executor import EVENT_POLL_PERIOD, LeanExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Int32  # noqa: E402


@contextmanager
def executor_with_node(ros_env: dict[str, str], name: str = 'lean_test') -> Iterator[Any]:
    """Yield (executor, node) in a private context on the test's domain."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node(name, context=context)
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    try:
        yield executor, node
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def spin_until(executor: LeanExecutor, done: Callable[[], bool], timeout: float = 10.0) -> float:
    """Spin until ``done()``; return the seconds it took (fails the test on timeout)."""
    start = time.monotonic()
    while not done():
        assert time.monotonic() - start < timeout, 'condition not reached'
        executor.spin_once(timeout_sec=0.05)
    return time.monotonic() - start


def test_timer_fires_repeatedly_never_ahead_of_its_period(ros_env):
    """50 ticks of a 10 ms timer, none early (a load can only make them late: no upper bound)."""
    with executor_with_node(ros_env) as (executor, node):
        ticks: list[float] = []
        node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
        spin_until(executor, lambda: len(ticks) >= 50)
        # rcl keeps its timers on the period grid and skips the grid points a late call missed:
        # after tick 0 (however late) the next is due at a grid point after it, so 49 more take
        # over 48 periods.
        assert ticks[-1] - ticks[0] > 48 * 0.01


def test_subscriptions_typed_and_raw_get_every_message(ros_env):
    with executor_with_node(ros_env) as (executor, node):
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        typed: list[int] = []
        raw: list[bytes] = []
        node.create_subscription(Int32, 'numbers', lambda m: typed.append(m.data), qos)
        node.create_subscription(Int32, 'numbers', raw.append, qos, raw=True)
        publisher = node.create_publisher(Int32, 'numbers', qos)
        spin_until(executor, lambda: publisher.get_subscription_count() == 2)
        for value in range(20):
            publisher.publish(Int32(data=value))
        spin_until(executor, lambda: len(typed) == 20 and len(raw) == 20)
        assert typed == list(range(20))
        from rclpy.serialization import deserialize_message
        assert [deserialize_message(b, Int32).data for b in raw] == list(range(20))


def test_parameter_services_answer_a_client(ros_env):
    """set/get parameters go through the node's services and a client's futures."""
    with executor_with_node(ros_env, 'lean_server') as (executor, node):
        node.declare_parameter('gain', 1.0)
        client_node = rclpy.create_node('lean_client', context=node.context)
        executor.add_node(client_node)
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import GetParameters, SetParameters
        setter = client_node.create_client(SetParameters, '/lean_server/set_parameters')
        getter = client_node.create_client(GetParameters, '/lean_server/get_parameters')
        spin_until(executor, lambda: setter.service_is_ready() and getter.service_is_ready())
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=2.5)
        future = setter.call_async(SetParameters.Request(
            parameters=[Parameter(name='gain', value=value)]))
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.result().results[0].successful
        assert node.get_parameter('gain').value == 2.5
        future = getter.call_async(GetParameters.Request(names=['gain']))
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.result().values[0].double_value == 2.5
        executor.remove_node(client_node)
        client_node.destroy_node()


def test_coroutine_callbacks_and_tasks_run_to_completion(ros_env):
    with executor_with_node(ros_env) as (executor, node):
        steps: list[str] = []
        gate = rclpy.task.Future()

        async def waits_for_gate() -> None:
            steps.append('started')
            await gate
            steps.append('finished')

        timer = node.create_timer(0.01, waits_for_gate)
        spin_until(executor, lambda: 'started' in steps)
        timer.cancel()
        assert 'finished' not in steps
        gate.set_result(True)
        spin_until(executor, lambda: 'finished' in steps)

        task = executor.create_task(lambda: 42)
        spin_until(executor, task.done)
        assert task.result() == 42


def test_entities_made_and_destroyed_while_spinning_are_served(ros_env):
    with executor_with_node(ros_env) as (executor, node):
        late: list[int] = []
        made: list[Any] = []
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        publisher = node.create_publisher(Int32, 'late', qos)

        def make_subscription() -> None:
            if not made:
                made.append(node.create_subscription(Int32, 'late',
                                                     lambda m: late.append(m.data), qos))

        maker = node.create_timer(0.01, make_subscription)
        spin_until(executor, lambda: publisher.get_subscription_count() == 1)
        node.destroy_timer(maker)
        publisher.publish(Int32(data=7))
        spin_until(executor, lambda: late == [7])
        ticks: list[int] = []
        one_shot: list[Any] = []

        def tick_then_destroy() -> None:
            ticks.append(1)
            node.destroy_timer(one_shot[0])

        one_shot.append(node.create_timer(0.01, tick_then_destroy))
        spin_until(executor, lambda: ticks == [1])
        for _ in range(10):
            executor.spin_once(timeout_sec=0.02)
        assert ticks == [1]


def test_a_callback_destroying_other_ready_entities_skips_them(ros_env):
    """
    Timers and subscriptions found ready in one wait, then destroyed by an earlier callback.

    Each take holds the entity's handle, as rclpy's executor does; without that, the take
    from the destroyed handle raised rcl's "timer argument is null" RCLError out of spin_once.
    """
    with executor_with_node(ros_env) as (executor, node):
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        calls: list[str] = []
        entities: dict[str, Any] = {}

        def destroy_the_others(name: str) -> None:
            calls.append(name)
            for other, entity in list(entities.items()):
                if other != name:
                    destroy = node.destroy_timer if other.startswith('timer') \
                        else node.destroy_subscription
                    destroy(entity)
                    del entities[other]

        publisher = node.create_publisher(Int32, 'doomed', qos)
        for name in ('sub_a', 'sub_b'):
            entities[name] = node.create_subscription(
                Int32, 'doomed', lambda m, name=name: destroy_the_others(name), qos)
        spin_until(executor, lambda: publisher.get_subscription_count() == 2)
        for name in ('timer_a', 'timer_b'):
            entities[name] = node.create_timer(0.005, lambda name=name: destroy_the_others(name))
        publisher.publish(Int32(data=1))
        time.sleep(0.05)  # both timers due and the message delivered: one wait sees all four
        executor.spin_once(timeout_sec=1.0)
        assert len(calls) == 1, calls
        for _ in range(5):
            executor.spin_once(timeout_sec=0.02)
        assert set(calls) == {calls[0]} and list(entities) == [calls[0]], calls


def test_an_exception_in_a_callback_leaves_spin_once(ros_env):
    with executor_with_node(ros_env) as (executor, node):
        def fail() -> None:
            raise RuntimeError('callback failed')

        node.create_timer(0.01, fail)
        with pytest.raises(RuntimeError, match='callback failed'):
            spin_until(executor, lambda: False, timeout=5.0)


def test_qos_events_are_delivered_within_the_poll_period(ros_env):
    """An incompatible-QoS event (best-effort publisher, reliable reader) reaches its callback."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    with executor_with_node(ros_env) as (executor, node):
        events: list[Any] = []
        node.create_subscription(
            Int32, 'mismatch', lambda m: None,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=events.append))
        node.create_publisher(Int32, 'mismatch',
                              QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        spin_until(executor, lambda: bool(events), timeout=10.0)
        assert events[0].total_count >= 1
        assert EVENT_POLL_PERIOD <= 1.0


def test_shutdown_from_a_callback_ends_spin(ros_env):
    with executor_with_node(ros_env) as (executor, node):
        node.create_timer(0.02, executor.shutdown)
        start = time.monotonic()
        executor.spin()
        assert time.monotonic() - start < 5.0


def test_context_shutdown_ends_spin_with_external_shutdown(ros_env):
    """What SIGINT does: the context goes down during the wait; spin() raises the exception."""
    import threading

    from rclpy.executors import ExternalShutdownException
    with executor_with_node(ros_env) as (executor, node):
        node.create_timer(10.0, lambda: None)  # nothing due: spin blocks in the wait
        stopper = threading.Timer(0.2, rclpy.shutdown, kwargs={'context': node.context})
        stopper.start()
        start = time.monotonic()
        with pytest.raises(ExternalShutdownException):
            executor.spin()
        assert time.monotonic() - start < 5.0
        stopper.join()
