"""
Start and stop an rclpy node the same way in every executable of the system.

rclpy.init() installs SIGINT/SIGTERM handlers; spinning then ends with
KeyboardInterrupt or ExternalShutdownException. Both are a normal stop: the
node is given a chance to close what it holds, destroyed, and the process
exits 0 without a traceback.
"""

from __future__ import annotations

import functools
import math
import os
import re
import sys
import time
from typing import Any, Callable, Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node


def make_executor(kind: Optional[str] = None):  # noqa: ANN201 - rclpy has no common base
    """
    Return the executor named by ``kind`` or $QUAD_EXECUTOR: 'single' (default) or 'events'.

    rclpy's experimental EventsExecutor halves the per-message CPU cost (lockstep 1064-1286
    steps/s against 863 measured here), but in the pinned rclpy its ``spin()`` never fires timers,
    so :func:`run_node` drives it with ``spin_once`` in a loop; and in one fault test its
    watchdog timer fired 0.8 s late. It stays opt-in until that is understood.
    """
    kind = kind or os.environ.get('QUAD_EXECUTOR', 'single')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            return SingleThreadedExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f'QUAD_EXECUTOR = {kind!r}: must be events or single')


def stops_quietly(callback: Callable) -> Callable:
    """
    Turn a publish that fails because the context was just shut down into a normal stop.

    rclpy's SIGINT/SIGTERM handler shuts the context down from another thread; a timer or
    subscription callback running at that moment gets ``RCLError: publisher's context is
    invalid`` from its next publish. That is a shutdown, not a fault: it is re-raised as
    ExternalShutdownException, which ends spinning like the signal itself (exit code 0).
    """
    @functools.wraps(callback)
    def guarded(node: Node, *args: Any) -> Any:
        try:
            return callback(node, *args)
        except rclpy_implementation.RCLError:
            if node.context.ok():
                raise
            raise ExternalShutdownException() from None
    return guarded


class ThrottledWarnings:
    """Warnings throttled per kind, so that a flood of one kind never hides another."""

    def __init__(self, node: Node, period: float) -> None:
        self._node = node
        self._period = period
        self._gate: dict[str, tuple[float, int]] = {}

    def warn(self, kind: str, text: str) -> None:
        """Log ``text`` unless ``kind`` was logged less than ``period`` s ago; count those."""
        now = time.monotonic()
        last, suppressed = self._gate.get(kind, (-math.inf, 0))
        if now - last < self._period:
            self._gate[kind] = (last, suppressed + 1)
            return
        self._gate[kind] = (now, 0)
        more = f' ({suppressed} more since the last report)' if suppressed else ''
        self._node.get_logger().warning(text + more)


_TYPE_ERROR = re.compile(r"Trying to set parameter '(?P<name>[^']*)' to '(?P<value>.*)' of "
                         r"type '(?P<given>\w+)', expecting type '(?P<wanted>[^']*)'")
_VALUE_ERROR = re.compile(r'Invalid parameter value \((?P<value>.*)\) for parameter\. '
                          r'Reason: (?P<reason>.*): (?P<name>[^:]*)$')
_RANGE = re.compile(r'out of range Min: (?P<low>\S+), Max: (?P<high>\S+), value')


def parameter_error_line(error: Exception) -> str:
    """
    Return one line for an rclpy parameter exception raised while declaring a parameter.

    ``-p k1:=-1.0`` gives ``parameter k1 = -1.0: out of range [1e-06, 100.0]``; ``-p k1:=1``
    gives ``parameter k1 = 1: is INTEGER, must be DOUBLE (write 1.0)``.
    """
    text = ' '.join(str(error).split())
    match = _TYPE_ERROR.search(text)
    if match:
        hint = ''
        if match['given'] == 'INTEGER' and match['wanted'] == 'DOUBLE':
            hint = f' (write {match["value"]}.0)'
        return (f'parameter {match["name"]} = {match["value"]}: is {match["given"]}, must be '
                f'{match["wanted"]}{hint}')
    match = _VALUE_ERROR.search(text)
    if match:
        reason = match['reason']
        bounds = _RANGE.search(reason)
        if bounds:
            reason = f'out of range [{bounds["low"]}, {bounds["high"]}]'
        return f'parameter {match["name"]} = {match["value"]}: {reason}'
    return f'parameter error: {text}'


def run_node(factory: Callable[[], Node], args: Optional[Sequence[str]] = None,
             on_shutdown: Optional[Callable[[Node], None]] = None) -> int:
    """Create the node, spin it until a signal, close it cleanly; return the exit code."""
    rclpy.init(args=args)
    node: Optional[Node] = None
    code = 0
    try:
        try:
            node = factory()
        except ValueError as error:
            # Start-up configuration errors (bad parameter, file): one line, no traceback.
            print(f'error: {error}', file=sys.stderr)
            sys.stdout.flush()
            sys.stderr.flush()
            # Leave at once: the half-built rclpy node can deadlock the interpreter's
            # teardown (seen once: a controller with a missing vehicle file printed this
            # line and then hung). Nothing is open yet, so there is nothing to close.
            os._exit(2)
        executor = make_executor()
        executor.add_node(node)
        if isinstance(executor, SingleThreadedExecutor):
            executor.spin()
        else:
            while rclpy.ok(context=node.context):
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else 0
    except Exception:
        # SIGTERM/SIGINT shut the context down while a callback was publishing or the
        # executor was waiting: rclpy then raises from inside spin. That is a normal stop;
        # anything raised while the context is still valid is a real error.
        if node is None or rclpy.ok(context=node.context):
            raise
    finally:
        if node is not None:
            if on_shutdown is not None:
                on_shutdown(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
