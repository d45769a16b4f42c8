"""
A single-threaded executor that keeps its wait set between spins.

rclpy's SingleThreadedExecutor rebuilds the wait set on every ``spin_once``: it filters
every entity of every node through its callback group, enters every handle in an
ExitStack, allocates a new rcl wait set, and wraps every ready callback in a coroutine
Task. For a node answering a 500 Hz state topic that is most of its CPU (measured with
tests/benchmarks/bench_dds.py: a bare ping-pong costs 620 us of CPU a round trip per
process with it, 390 us with this one). This executor does the same work with less
bookkeeping:

* the wait sets and the pointer-to-entity tables are rebuilt only when a node's set of
  entities changes (a subscription, timer, service, ... created or destroyed);
* every spin executes all the callbacks that one wait found ready, in a fixed order
  (timers, subscriptions, services, clients, guard conditions, waitables), instead of one;
* the QoS event handlers rclpy attaches to every publisher and subscription (two each:
  incompatible QoS, incompatible type; 20 in the controller node) are polled every
  ``EVENT_POLL_PERIOD`` seconds in a wait set of their own instead of being added to,
  and checked after, every wait: their warnings come at most that much later;
* plain callbacks are called directly; a callback that returns a coroutine, and tasks
  given to :meth:`create_task`, run as rclpy Tasks, resumed on every spin until done.

It is meant for one thread and nodes whose callbacks share one mutually exclusive group
(rclpy's default); callback groups are not consulted. Otherwise it behaves like rclpy's
executors: SIGINT ends :meth:`spin` with ExternalShutdownException, :meth:`shutdown` ends
it quietly, exceptions from callbacks propagate out of :meth:`spin_once`. Like theirs, a
``spin_once`` may return without having run a callback (here also when an event poll is
due).
"""

from __future__ import annotations

import inspect
import time
from typing import Any, Callable, Iterator, Optional, Sequence

from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException, TimeoutObject
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Future
from rclpy.utilities import timeout_sec_to_nsec

#: Seconds between two polls of the QoS event handlers.
EVENT_POLL_PERIOD = 0.5


class _WaitSet:
    """An rcl wait set over fixed entities, and where each ready pointer leads."""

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
        self.by_subscription = {s.handle.pointer: s for s in self.subscriptions}
        self.by_timer = {t.handle.pointer: t for t in self.timers}
        self.by_client = {c.handle.pointer: c for c in self.clients}
        self.by_service = {s.handle.pointer: s for s in self.services}
        self.by_guard = {g.handle.pointer: g for g in self.guards}

    def ready(self, kind: str, table: dict) -> Iterator[Any]:
        """Yield the entities of one kind that the last wait found ready, from their table."""
        for pointer in self.handle.get_ready_entities(kind):
            entity = table.get(pointer)
            if entity is not None:
                yield entity

    def wait(self, timeout_ns: int) -> None:
        """Put every entity back (rcl_wait drops the ones not ready) and wait."""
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


class LeanExecutor(Executor):
    """Single-threaded executor with persistent wait sets; see the module docstring."""

    def __init__(self, *, context: Any = None) -> None:
        super().__init__(context=context)
        self._composition: Optional[tuple] = None
        self._main: Optional[_WaitSet] = None
        self._events: Optional[_WaitSet] = None
        self._next_event_poll = 0.0

    # -- composition ------------------------------------------------------------------
    def _wait_sets(self) -> tuple[_WaitSet, Optional[_WaitSet]]:
        """Return the main and the event wait set of the nodes as they are now."""
        subscriptions: list = []
        timers: list = []
        clients: list = []
        services: list = []
        guards: list = []
        waitables: list = []
        for node in self.get_nodes():
            subscriptions.extend(node.subscriptions)
            timers.extend(node.timers)
            clients.extend(node.clients)
            services.extend(node.services)
            guards.extend(node.guards)
            waitables.extend(node.waitables)
        composition = (subscriptions, timers, clients, services, guards, waitables)
        if composition != self._composition:
            events = [w for w in waitables if isinstance(w, EventHandler)]
            others = [w for w in waitables if not isinstance(w, EventHandler)]
            self._main = _WaitSet(self._context, subscriptions, timers, clients, services,
                                  guards + [self._guard, self._sigint_gc], others)
            self._events = _WaitSet(self._context, (), (), (), (), (), events) \
                if events else None
            self._composition = composition
        return self._main, self._events

    # -- running callbacks ------------------------------------------------------------
    def _call(self, callback: Callable, *args: Any) -> Any:
        """Call a callback; a coroutine it returns goes on as a task."""
        result = callback(*args)
        if inspect.iscoroutine(result):
            self.create_task(result)
            return None
        return result

    def _run_tasks(self) -> None:
        """Resume the tasks not yet done (create_task, coroutine callbacks, waitables)."""
        if not self._tasks:
            return
        with self._tasks_lock:
            tasks = [entry for entry in self._tasks if not entry[0].done()]
            self._tasks = tasks
        for task, _entity, _node in tasks:
            if not task.executing() and not task.done():
                task()
                if task.exception() is not None:
                    raise task.exception()

    # -- spinning ---------------------------------------------------------------------
    def spin_once(self, timeout_sec: Optional[float] = None) -> None:
        """Wait once (at most until the next event poll) and run every ready callback."""
        if self._is_shutdown:
            return
        self._run_tasks()
        main, events = self._wait_sets()
        timeout_ns = timeout_sec_to_nsec(timeout_sec)
        if events is not None:
            to_poll = max(0, int((self._next_event_poll - time.monotonic()) * 1e9))
            timeout_ns = to_poll if timeout_ns < 0 else min(timeout_ns, to_poll)
        try:
            main.wait(timeout_ns)
            if self._is_shutdown:
                return
            if not self._context.ok():
                raise ExternalShutdownException()
            self._dispatch(main)
            if events is not None and time.monotonic() >= self._next_event_poll:
                self._next_event_poll = time.monotonic() + EVENT_POLL_PERIOD
                events.wait(0)
                self._dispatch(events)
        except InvalidHandle:
            # An entity was destroyed (by a callback, or another thread) while it was in a
            # wait set: read the composition again next time.
            self._composition = None
        self._run_tasks()

    def _dispatch(self, wait_set: _WaitSet) -> None:
        """Run the callback of every entity the last wait found ready."""
        handle = wait_set.handle
        for timer in wait_set.ready('timer', wait_set.by_timer):
            if timer.handle.is_timer_ready():
                timer.handle.call_timer()
                self._call(timer.callback)
        for subscription in wait_set.ready('subscription', wait_set.by_subscription):
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            if taken is None:
                continue
            message_only = subscription.CallbackType.MessageOnly
            if subscription._callback_type is message_only:  # noqa: SLF001
                self._call(subscription.callback, taken[0])
            else:
                self._call(subscription.callback, *taken)
        for service in wait_set.ready('service', wait_set.by_service):
            request, header = service.handle.service_take_request(service.srv_type.Request)
            if header is None:
                continue
            response = self._call(service.callback, request, service.srv_type.Response())
            if response is not None:
                service.send_response(response, header)
        for client in wait_set.ready('client', wait_set.by_client):
            header, response = client.handle.take_response(client.srv_type.Response)
            if header is None:
                continue
            try:
                future = client.get_pending_request(header.request_id.sequence_number)
            except KeyError:  # the request was cancelled
                continue
            future._set_executor(self)  # noqa: SLF001
            future.set_result(response)
        for guard in wait_set.ready('guard_condition', wait_set.by_guard):
            if guard.callback is not None:
                self._call(guard.callback)
        for waitable in wait_set.waitables:
            if waitable.is_ready(handle):
                data = waitable.take_data()
                for future in waitable._futures:  # noqa: SLF001
                    future._set_executor(self)  # noqa: SLF001
                self.create_task(waitable.execute, data)

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: Optional[float | TimeoutObject] = None
                                        ) -> None:
        """Spin once; the future's completion wakes the wait."""
        future.add_done_callback(lambda _: self.wake())
        if isinstance(timeout_sec, TimeoutObject):  # what spin_until_future_complete passes
            timeout_sec = timeout_sec.timeout
        self.spin_once(timeout_sec)
