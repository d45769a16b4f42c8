"""
Every use of rclpy that is not its public API, in one place (rclpy 7.1, ROS 2 Jazzy).

Our :class:`~quad_msgs_util.ros.lean_executor.LeanExecutor` does what rclpy's executors do, so it
needs what they use: the C wait set of ``rclpy.impl``, the entities' C handles, and a few
underscore attributes of ``Executor``, ``Subscription``, ``Future`` and ``Waitable`` (its task
queue and shutdown flag it keeps itself, through the public create_task and shutdown). Nothing
else in the project may touch them; they all go through the functions here, and
tests/integration/test_rclpy_compat.py checks each one against the installed rclpy, naming the
attribute
when it has gone or changed.

Two guards keep a different rclpy from breaking the nodes:

* :data:`TESTED_RCLPY_VERSIONS` lists the rclpy releases the LeanExecutor was tested with;
  :func:`lean_executor_unsupported` says why it must not be used (another version, a missing
  attribute), and ``node_runtime.make_executor`` then falls back to rclpy's
  SingleThreadedExecutor with one log line. rclpy after Jazzy, for one, passes a TimerInfo to
  timer callbacks that ask for it, which this executor does not.
* Every take from an entity holds its handle (``with entity.handle:``) as rclpy's executor
  does: a handle destroyed meanwhile (a callback destroyed another ready timer, say) raises
  InvalidHandle, which the take turns into "nothing taken", instead of rcl's "timer argument
  is null" RCLError out of the spin.
"""

from __future__ import annotations

import functools
import importlib.metadata
from typing import Any, Optional, Sequence

from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.waitable import Waitable

#: rclpy releases (the version in rclpy's own package.xml) the LeanExecutor was tested with.
#: The wheel pinned in constraints.txt, ros-rclpy 7.1.6, ships rclpy 7.1.5.
TESTED_RCLPY_VERSIONS = ('7.1.5',)

#: rcl's error type (rclpy does not export it outside its C extension).
RCLError = _rclpy.RCLError

#: The private attributes used here: (owner, attribute, on the class or on each instance, what
#: for). tests/integration/test_rclpy_compat.py checks every one on live objects; the version gate
# checks
#: those a class or module carries itself.
PRIVATE_ATTRIBUTES = (
    ('rclpy_implementation', 'WaitSet', 'class', 'the C wait set kept between spins'),
    ('rclpy_implementation', 'RCLError', 'class', "rcl's error type"),
    ('Executor', '_guard', 'instance', 'wakes the wait when nodes or tasks change'),
    ('Executor', '_sigint_gc', 'instance', 'wakes the wait on SIGINT'),
    ('Subscription', '_callback_type', 'instance', 'message only, or with MessageInfo'),
    ('Future', '_set_executor', 'class', 'the executor that runs done-callbacks'),
    ('Waitable', '_futures', 'instance', "the futures a waitable's execute completes"),
)
#: The methods of rclpy's C classes (rclpy.impl ... rclpy_implementation.<class>) called here
#: on the entities' handles and on the wait set.
C_METHODS = (
    ('Timer', ('is_timer_ready', 'call_timer', 'pointer')),
    ('Subscription', ('take_message', 'pointer')),
    ('Service', ('service_take_request', 'pointer')),
    ('Client', ('take_response', 'pointer')),
    ('GuardCondition', ('pointer',)),
    ('Destroyable', ('__enter__', '__exit__')),
    ('WaitSet', ('clear_entities', 'add_subscription', 'add_timer', 'add_client', 'add_service',
                 'add_guard_condition', 'wait', 'get_ready_entities')),
)
_OWNERS = {'rclpy_implementation': _rclpy, 'Executor': Executor, 'Subscription': Subscription,
           'Future': Future, 'Waitable': Waitable}


# -- the version gate --------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def rclpy_version() -> Optional[str]:
    """Return rclpy's version (its package.xml version, as its egg-info states), or None."""
    try:
        return importlib.metadata.version('rclpy')
    except importlib.metadata.PackageNotFoundError:
        return None


def lean_executor_unsupported(version: Optional[str] = None) -> Optional[str]:
    """
    Return why the LeanExecutor must not run on this rclpy, or None when it may.

    ``version`` defaults to the installed rclpy's. The reason is one line, for the log.
    """
    version = rclpy_version() if version is None else version
    if version not in TESTED_RCLPY_VERSIONS:
        return (f'rclpy {version or "(version unknown)"} is not one the LeanExecutor was '
                f'tested with ({", ".join(TESTED_RCLPY_VERSIONS)})')
    missing = missing_private_attributes()
    if missing:
        return f'rclpy lacks {", ".join(missing)}, which the LeanExecutor uses'
    return None


def missing_private_attributes() -> list[str]:
    """Name what rclpy no longer has of :data:`C_METHODS` and the class-level attributes."""
    missing = [f'{owner}.{attribute}' for owner, attribute, where, _why in PRIVATE_ATTRIBUTES
               if where == 'class' and not hasattr(_OWNERS[owner], attribute)]
    for name, methods in C_METHODS:
        cls = getattr(_rclpy, name, None)
        missing += [f'rclpy_implementation.{name}.{m}' for m in methods
                    if cls is None or not hasattr(cls, m)]
    return missing


# -- executor internals ------------------------------------------------------------------------
def executor_guard_conditions(executor: Executor) -> list[Any]:
    """Return the executor's own guard conditions: its wake-up guard and the SIGINT one."""
    return [executor._guard, executor._sigint_gc]  # noqa: SLF001


def bind_future(future: Future, executor: Executor) -> None:
    """Make ``executor`` the one that runs the future's done-callbacks (rclpy does this too)."""
    future._set_executor(executor)  # noqa: SLF001


def waitable_futures(waitable: Waitable) -> Sequence[Future]:
    """Return the futures a waitable will complete in its ``execute``."""
    return waitable._futures  # noqa: SLF001


def wants_message_info(subscription: Subscription) -> bool:
    """Return True when the subscription's callback takes (message, MessageInfo)."""
    return subscription._callback_type is not Subscription.CallbackType.MessageOnly  # noqa


# -- taking from entities (each holds the handle, as rclpy's executor does) -------------------
def take_timer(timer: Any) -> bool:
    """Mark a ready timer as called; False when it is not ready or was destroyed."""
    handle = timer.handle  # a property: read once (this is the executor's hot path)
    try:
        with handle:
            if not handle.is_timer_ready():
                return False
            handle.call_timer()
            return True
    except InvalidHandle:
        return False


def take_message(subscription: Subscription) -> Optional[tuple]:
    """Return (message, info) taken from a subscription, or None (nothing, or destroyed)."""
    handle = subscription.handle
    try:
        with handle:
            return handle.take_message(subscription.msg_type, subscription.raw)
    except InvalidHandle:
        return None


def take_request(service: Any) -> tuple[Any, Any]:
    """Return (request, header) taken from a service; header None when there was none."""
    handle = service.handle
    try:
        with handle:
            return handle.service_take_request(service.srv_type.Request)
    except InvalidHandle:
        return None, None


def take_response(client: Any) -> tuple[Any, Any]:
    """Return (header, response) taken from a client; header None when there was none."""
    handle = client.handle
    try:
        with handle:
            return handle.take_response(client.srv_type.Response)
    except InvalidHandle:
        return None, None


# -- the C wait set ------------------------------------------------------------------------------
class WaitSet:
    """
    An rcl wait set over fixed entities, kept between waits, and where each ready one leads.

    rclpy's executors build a new one for every wait; this one is built once for a given set
    of entities and refilled before each wait (rcl_wait drops the entities not ready).
    """

    def __init__(self, context: Any, subscriptions: Sequence, timers: Sequence,
                 clients: Sequence, services: Sequence, guards: Sequence,
                 waitables: Sequence) -> None:
        self.subscriptions = list(subscriptions)
        self.timers = list(timers)
        self.clients = list(clients)
        self.services = list(services)
        self.guards = list(guards)
        self.waitables = list(waitables)
        extra = [w.get_num_entities() for w in self.waitables]
        self.handle = _rclpy.WaitSet(
            len(self.subscriptions) + sum(n.num_subscriptions for n in extra),
            len(self.guards) + sum(n.num_guard_conditions for n in extra),
            len(self.timers) + sum(n.num_timers for n in extra),
            len(self.clients) + sum(n.num_clients for n in extra),
            len(self.services) + sum(n.num_services for n in extra),
            sum(n.num_events for n in extra), context.handle)
        self._by_kind = {
            'subscription': {s.handle.pointer: s for s in self.subscriptions},
            'timer': {t.handle.pointer: t for t in self.timers},
            'client': {c.handle.pointer: c for c in self.clients},
            'service': {s.handle.pointer: s for s in self.services},
            'guard_condition': {g.handle.pointer: g for g in self.guards},
        }

    def ready(self, kind: str) -> Sequence[Any]:
        """Return the entities of ``kind`` ('timer', 'subscription', ...) the last wait found."""
        pointers = self.handle.get_ready_entities(kind)
        if not pointers:  # most kinds, most waits: skip building a list
            return ()
        table = self._by_kind[kind]
        return [table[p] for p in pointers if p in table]

    def ready_waitables(self) -> Sequence[Waitable]:
        """Return the waitables the last wait found ready."""
        if not self.waitables:
            return ()
        return [w for w in self.waitables if w.is_ready(self.handle)]

    def wait(self, timeout_ns: int) -> None:
        """Put every entity back and wait up to ``timeout_ns`` (negative: forever)."""
        handle = self.handle
        handle.clear_entities()
        for subscription in self.subscriptions:
            handle.add_subscription(subscription.handle)
        for timer in self.timers:
            handle.add_timer(timer.handle)
        for client in self.clients:
            handle.add_client(client.handle)
        for service in self.services:
            handle.add_service(service.handle)
        for guard in self.guards:
            handle.add_guard_condition(guard.handle)
        for waitable in self.waitables:
            waitable.add_to_wait_set(handle)
        handle.wait(timeout_ns)
