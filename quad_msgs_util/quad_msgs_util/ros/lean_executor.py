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

Whatever it needs of rclpy beyond the public API (the C wait set, the entities' handles, a
few underscore attributes) goes through :mod:`quad_msgs_util.ros.rclpy_compat`, which also says
which rclpy versions it was tested with: ``node_runtime.make_executor`` uses rclpy's
SingleThreadedExecutor on any other.
"""

from __future__ import annotations

import inspect
import threading
import time
from typing import Any, Callable, Optional

from quad_msgs_util.ros import rclpy_compat as compat
from quad_msgs_util.ros.rclpy_compat import WaitSet
from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException, TimeoutObject
from rclpy.task import Future, Task
from rclpy.utilities import timeout_sec_to_nsec

#: Seconds between two polls of the QoS event handlers.
EVENT_POLL_PERIOD = 0.5


class LeanExecutor(Executor):
    """Single-threaded executor with persistent wait sets; see the module docstring."""

    def __init__(self, *, context: Any = None) -> None:
        super().__init__(context=context)
        # Our own task queue and shutdown flag (rclpy's are private): create_task and
        # shutdown, both public, are overridden to keep them.
        self._pending: list[Task] = []
        self._pending_lock = threading.Lock()
        self._stopped = False
        self._composition: Optional[tuple] = None
        self._main: Optional[WaitSet] = None
        self._events: Optional[WaitSet] = None
        self._next_event_poll = 0.0

    # -- composition ------------------------------------------------------------------
    def _wait_sets(self) -> tuple[WaitSet, Optional[WaitSet]]:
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
            self._main = WaitSet(self.context, subscriptions, timers, clients, services,
                                 guards + compat.executor_guard_conditions(self), others)
            self._events = WaitSet(self.context, (), (), (), (), (), events) \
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

    def create_task(self, callback: Callable | Any, *args: Any, **kwargs: Any) -> Task:
        """Queue a callback or coroutine to run during spinning; return its Task (a Future)."""
        task = Task(callback, args, kwargs, executor=self)
        with self._pending_lock:
            self._pending.append(task)
        self.wake()
        return task

    def shutdown(self, timeout_sec: Optional[float] = None) -> bool:
        """Stop spinning (spin returns, spin_once does nothing) and release the executor."""
        self._stopped = True
        return super().shutdown(timeout_sec)

    def _run_tasks(self) -> None:
        """Resume the tasks not yet done (create_task, coroutine callbacks, waitables)."""
        if not self._pending:
            return
        with self._pending_lock:
            tasks = [task for task in self._pending if not task.done()]
            self._pending = tasks
        for task in tasks:
            if not task.executing() and not task.done():
                task()
                if task.exception() is not None:
                    raise task.exception()

    # -- spinning ---------------------------------------------------------------------
    def spin_once(self, timeout_sec: Optional[float] = None) -> None:
        """Wait once (at most until the next event poll) and run every ready callback."""
        if self._stopped:
            return
        self._run_tasks()
        main, events = self._wait_sets()
        timeout_ns = timeout_sec_to_nsec(timeout_sec)
        if events is not None:
            to_poll = max(0, int((self._next_event_poll - time.monotonic()) * 1e9))
            timeout_ns = to_poll if timeout_ns < 0 else min(timeout_ns, to_poll)
        try:
            main.wait(timeout_ns)
            if self._stopped:
                return
            if not self.context.ok():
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

    def _dispatch(self, wait_set: WaitSet) -> None:
        """Run the callback of every entity the last wait found ready."""
        for timer in wait_set.ready('timer'):
            if compat.take_timer(timer):
                self._call(timer.callback)
        for subscription in wait_set.ready('subscription'):
            taken = compat.take_message(subscription)
            if taken is None:
                continue
            if compat.wants_message_info(subscription):
                self._call(subscription.callback, *taken)
            else:
                self._call(subscription.callback, taken[0])
        for service in wait_set.ready('service'):
            request, header = compat.take_request(service)
            if header is None:
                continue
            response = self._call(service.callback, request, service.srv_type.Response())
            if response is not None:
                service.send_response(response, header)
        for client in wait_set.ready('client'):
            header, response = compat.take_response(client)
            if header is None:
                continue
            try:
                future = client.get_pending_request(header.request_id.sequence_number)
            except KeyError:  # the request was cancelled
                continue
            compat.bind_future(future, self)
            future.set_result(response)
        for guard in wait_set.ready('guard_condition'):
            if guard.callback is not None:
                self._call(guard.callback)
        for waitable in wait_set.ready_waitables():
            data = waitable.take_data()
            for future in compat.waitable_futures(waitable):
                compat.bind_future(future, self)
            self.create_task(waitable.execute, data)

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: Optional[float | TimeoutObject] = None
                                        ) -> None:
        """Spin once; the future's completion wakes the wait."""
        future.add_done_callback(lambda _: self.wake())
        if isinstance(timeout_sec, TimeoutObject):  # what spin_until_future_complete passes
            timeout_sec = timeout_sec.timeout
        self.spin_once(timeout_sec)
