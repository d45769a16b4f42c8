"""
quad_msgs_util.ros.rclpy_compat: every non-public rclpy use still works on the installed rclpy.

One test per use. When an rclpy update renames or removes something, the failing test names
the attribute (``rclpy changed: Executor._tasks ...``) instead of the LeanExecutor failing in
a node. The version gate is checked too: the installed rclpy must be one the LeanExecutor
was tested with (bumping the pin in constraints.txt fails here first), and any other gives
rclpy's SingleThreadedExecutor with one log line.
"""

from __future__ import annotations

from contextlib import contextmanager
import os
import re
import time
from typing import Any, Iterator

from conftest import REPO_ROOT
import pytest

rclpy = pytest.importorskip('rclpy')

from quad_msgs_util.ros import node_runtime  # noqa: E402
from quad_msgs_util.ros import rclpy_compat as compat  # noqa: E402
from quad_msgs_util.ros.lean_executor import LeanExecutor  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.guard_condition import GuardCondition  # noqa: E402
from std_msgs.msg import Int32  # noqa: E402


@contextmanager
def node_in_context(ros_env: dict[str, str]) -> Iterator[Any]:
    """Yield a node in a private context on the test's domain (no executor)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('compat_test', context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _live_owners(node: Any) -> dict[str, Any]:
    """One live object per owner named in PRIVATE_ATTRIBUTES."""
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.waitable import Waitable
    executor = LeanExecutor(context=node.context)
    subscription = node.create_subscription(Int32, 'compat', lambda m: None, 10)
    return {'rclpy_implementation': rclpy_implementation, 'Executor': executor,
            'Subscription': subscription, 'Future': rclpy.task.Future(),
            'Waitable': Waitable(node.default_callback_group)}


@pytest.mark.parametrize('owner, attribute, where, why', compat.PRIVATE_ATTRIBUTES,
                         ids=[f'{o}.{a}' for o, a, _w, _y in compat.PRIVATE_ATTRIBUTES])
def test_private_attribute_exists(ros_env, owner, attribute, where, why):
    with node_in_context(ros_env) as node:
        target = _live_owners(node)[owner]
        assert hasattr(target, attribute), (
            f'rclpy changed: {owner}.{attribute} ({why}) is gone; '
            'quad_msgs_util/ros/rclpy_compat.py must be adapted')


@pytest.mark.parametrize('name, methods', compat.C_METHODS, ids=[n for n, _ in compat.C_METHODS])
def test_c_methods_exist(name, methods):
    from rclpy.impl.implementation_singleton import rclpy_implementation
    cls = getattr(rclpy_implementation, name, None)
    assert cls is not None, f'rclpy changed: rclpy_implementation.{name} is gone'
    for method in methods:
        assert hasattr(cls, method), (f'rclpy changed: rclpy_implementation.{name}.{method} is '
                                      'gone; quad_msgs_util/ros/rclpy_compat.py must be adapted')
    assert compat.missing_private_attributes() == []


def test_every_private_attribute_in_the_module_is_listed():
    """An underscore access added to rclpy_compat without its entry (and test) fails here."""
    path = os.path.join(REPO_ROOT, 'quad_msgs_util', 'quad_msgs_util', 'ros', 'rclpy_compat.py')
    with open(path, encoding='utf-8') as stream:
        used = set(re.findall(r'\b(?:executor|subscription|future|waitable)\.(_\w+)',
                              stream.read()))
    listed = {attribute for _o, attribute, _w, _y in compat.PRIVATE_ATTRIBUTES}
    assert used and used <= listed, f'not in PRIVATE_ATTRIBUTES: {sorted(used - listed)}'


def test_installed_rclpy_is_one_the_lean_executor_was_tested_with():
    version = compat.rclpy_version()
    assert version in compat.TESTED_RCLPY_VERSIONS, (
        f'rclpy {version} is installed; the LeanExecutor was tested with '
        f'{compat.TESTED_RCLPY_VERSIONS}: run the suite on it, then add it to '
        'quad_msgs_util/ros/rclpy_compat.py TESTED_RCLPY_VERSIONS')
    assert compat.lean_executor_unsupported() is None


def test_the_pinned_rclpy_wheel_is_the_installed_one():
    """constraints.txt pins ros-rclpy; what is installed is that pin (7.1.6 ships rclpy 7.1.5)."""
    import importlib.metadata
    with open(os.path.join(REPO_ROOT, 'constraints.txt'), encoding='utf-8') as stream:
        pins = dict(re.findall(r'^(ros-rclpy)==(\S+)$', stream.read(), re.M))
    assert pins['ros-rclpy'] == importlib.metadata.version('ros-rclpy')


def test_an_untested_rclpy_gets_a_reason():
    reason = compat.lean_executor_unsupported('99.0.0')
    assert reason is not None and 'rclpy 99.0.0' in reason and '7.1.5' in reason
    assert 'version unknown' in compat.lean_executor_unsupported('')


def test_a_missing_attribute_is_a_reason_too(monkeypatch):
    monkeypatch.setattr(compat, 'C_METHODS', compat.C_METHODS + (('Timer', ('call_timer_v2',)),))
    reason = compat.lean_executor_unsupported(compat.TESTED_RCLPY_VERSIONS[0])
    assert reason == ('rclpy lacks rclpy_implementation.Timer.call_timer_v2, which the '
                      'LeanExecutor uses')


def test_make_executor_falls_back_with_one_log_line(ros_env, monkeypatch, capfd):
    with node_in_context(ros_env) as node:
        monkeypatch.setattr(node_runtime, 'lean_executor_unsupported',
                            lambda: 'rclpy 99.0.0 is not one the LeanExecutor was tested with')
        monkeypatch.delenv('QUAD_EXECUTOR', raising=False)
        executor = node_runtime.make_executor(context=node.context)
        assert type(executor) is SingleThreadedExecutor
        executor.shutdown()
        lines = [line for line in capfd.readouterr().err.splitlines() if 'LeanExecutor' in line]
        assert len(lines) == 1 and 'rclpy 99.0.0' in lines[0], lines
        monkeypatch.undo()
        monkeypatch.delenv('QUAD_EXECUTOR', raising=False)
        executor = node_runtime.make_executor(context=node.context)
        assert type(executor) is LeanExecutor
        executor.shutdown()
        monkeypatch.setenv('QUAD_EXECUTOR', 'single')  # what executor_variants gives the nodes
        executor = node_runtime.make_executor(context=node.context)
        assert type(executor) is SingleThreadedExecutor
        executor.shutdown()
        with pytest.raises(ValueError, match='must be lean or single'):
            node_runtime.make_executor('events', context=node.context)


# -- one test per use ------------------------------------------------------------------------
def test_executor_guard_conditions_are_its_wake_and_sigint_guards(ros_env):
    with node_in_context(ros_env) as node:
        executor = LeanExecutor(context=node.context)
        guards = compat.executor_guard_conditions(executor)
        assert len(guards) == 2 and all(isinstance(g, GuardCondition) for g in guards)
        # wake() triggers the first: a wait set holding it returns at once.
        wait_set = compat.WaitSet(node.context, (), (), (), (), guards, ())
        executor.wake()
        start = time.monotonic()
        wait_set.wait(5_000_000_000)
        assert time.monotonic() - start < 4.0
        assert list(wait_set.ready('guard_condition')) == [guards[0]]
        executor.shutdown()


def test_lean_executor_keeps_its_own_tasks_and_shutdown_flag(ros_env):
    """Tasks and the shutdown state go through the public create_task/shutdown, not privates."""
    with node_in_context(ros_env) as node:
        executor = LeanExecutor(context=node.context)
        first = executor.create_task(lambda: 1)
        second = executor.create_task(lambda: 2)
        executor.spin_once(timeout_sec=0.1)
        assert (first.result(), second.result()) == (1, 2)
        assert executor._pending == []  # noqa: SLF001 - ours: finished tasks are dropped
        executor.shutdown()
        executor.spin_once(timeout_sec=5.0)  # returns at once: nothing to run after shutdown
        late = executor.create_task(lambda: 3)
        executor.spin_once(timeout_sec=0.1)
        assert not late.done()


def test_bind_future_makes_the_executor_run_done_callbacks(ros_env):
    with node_in_context(ros_env) as node:
        executor = LeanExecutor(context=node.context)
        future = rclpy.task.Future()
        called: list[Any] = []
        future.add_done_callback(called.append)
        compat.bind_future(future, executor)
        future.set_result(3)
        assert called == []  # scheduled on the executor, not run inline
        executor.spin_once(timeout_sec=0.1)
        assert called == [future]
        executor.shutdown()


def test_waitable_futures_are_those_added(ros_env):
    from rclpy.waitable import Waitable
    with node_in_context(ros_env) as node:
        waitable = Waitable(node.default_callback_group)
        future = rclpy.task.Future()
        waitable.add_future(future)
        assert list(compat.waitable_futures(waitable)) == [future]


def test_wants_message_info_follows_the_callback_signature(ros_env):
    with node_in_context(ros_env) as node:
        plain = node.create_subscription(Int32, 'compat', lambda message: None, 10)
        informed = node.create_subscription(Int32, 'compat', lambda message, info: None, 10)
        assert not compat.wants_message_info(plain)
        assert compat.wants_message_info(informed)


def test_takes_from_destroyed_entities_take_nothing(ros_env):
    """Each take holds the handle: a destroyed entity is 'nothing taken', not an RCLError."""
    from rcl_interfaces.srv import GetParameters
    with node_in_context(ros_env) as node:
        timer = node.create_timer(0.001, lambda: None)
        subscription = node.create_subscription(Int32, 'compat', lambda m: None, 10)
        service = node.create_service(GetParameters, 'compat_srv', lambda q, r: r)
        client = node.create_client(GetParameters, 'compat_srv')
        time.sleep(0.01)
        assert compat.take_timer(timer)  # due: taken
        assert compat.take_message(subscription) is None  # nothing published
        node.destroy_timer(timer)
        node.destroy_subscription(subscription)
        node.destroy_service(service)
        node.destroy_client(client)
        time.sleep(0.01)
        assert compat.take_timer(timer) is False
        assert compat.take_message(subscription) is None
        assert compat.take_request(service) == (None, None)
        assert compat.take_response(client) == (None, None)


def test_wait_set_reports_ready_entities_by_kind(ros_env):
    with node_in_context(ros_env) as node:
        timer = node.create_timer(0.001, lambda: None)
        idle = node.create_timer(60.0, lambda: None)
        publisher = node.create_publisher(Int32, 'compat_ws', 10)
        subscription = node.create_subscription(Int32, 'compat_ws', lambda m: None, 10)
        wait_set = compat.WaitSet(node.context, [subscription], [timer, idle], (), (), (), ())
        deadline = time.monotonic() + 10.0
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        publisher.publish(Int32(data=5))
        seen: set[str] = set()
        while seen != {'timer', 'subscription'} and time.monotonic() < deadline:
            wait_set.wait(100_000_000)
            if list(wait_set.ready('timer')) == [timer]:
                seen.add('timer')
                compat.take_timer(timer)
            if list(wait_set.ready('subscription')) == [subscription]:
                seen.add('subscription')
                assert compat.take_message(subscription)[0].data == 5
        assert seen == {'timer', 'subscription'}
        assert compat.RCLError.__name__ == 'RCLError'
