"""
Start and stop an rclpy node the same way in every executable of the system.

rclpy.init() installs SIGINT/SIGTERM handlers; spinning then ends with
KeyboardInterrupt or ExternalShutdownException. Both are a normal stop: the
node is given a chance to close what it holds, destroyed, and the process
exits 0 without a traceback.
"""

from __future__ import annotations

import functools
import gc
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Optional, Sequence

from quad_msgs_util.ros.lean_executor import LeanExecutor
from quad_msgs_util.ros.rclpy_compat import lean_executor_unsupported, RCLError
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

#: Values of $QUAD_EXECUTOR.
EXECUTORS = ('lean', 'single')


def make_executor(kind: Optional[str] = None, context: Optional[Context] = None) -> Executor:
    """
    Return the executor named by ``kind`` or $QUAD_EXECUTOR: 'lean' (default) or 'single'.

    'lean' is :class:`quad_msgs_util.ros.lean_executor.LeanExecutor`, which keeps its wait set
    between spins and costs about 40 % less CPU a message than rclpy's
    SingleThreadedExecutor ('single', kept to compare against and as a fallback). On an rclpy
    it was not tested with (``rclpy_compat.TESTED_RCLPY_VERSIONS``), 'lean' gives rclpy's
    SingleThreadedExecutor and one warning line that says why.
    """
    kind = kind or os.environ.get('QUAD_EXECUTOR', 'lean')
    if kind not in EXECUTORS:
        raise ValueError(f'QUAD_EXECUTOR = {kind!r}: must be lean or single')
    if kind == 'lean':
        reason = lean_executor_unsupported()
        if reason is None:
            return LeanExecutor(context=context)
        rclpy.logging.get_logger('quad_msgs_util.ros.node_runtime').warning(
            f"{reason}: using rclpy's SingleThreadedExecutor instead of the LeanExecutor")
    return SingleThreadedExecutor(context=context)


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
        except RCLError:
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


def run_node(factory: Callable[[], Node], args: Optional[Sequence[str]] = None,
             farewell: Optional[Callable[[Node], str]] = None) -> int:
    """Create the node, spin it until a signal, close it cleanly; return the exit code."""
    return run_nodes([factory], args, farewell)


def run_nodes(factories: Sequence[Callable[[], Node]], args: Optional[Sequence[str]] = None,
              farewell: Optional[Callable[[Node], str]] = None) -> int:
    """
    Create the nodes, spin them in one executor until a signal, close them; return the code.

    ``farewell(node)`` gives a last line (a summary) for each node; it is logged under the
    node's logger name once the node is destroyed, so that it goes to the console and the
    log file but not to /rosout, whose publisher the signal has already invalidated (rcl
    printed "Failed to publish log message to rosout" for it before).

    Several nodes in one process is ROS 2's manual composition: each stays a node of its own
    (name, parameters, topics), and the messages between them never wake another process.
    """
    try:
        rclpy.init(args=args)
    except RCLError as error:
        # A malformed --ros-args (e.g. ``-p name`` without ``:=value``): rcl's reason, one line.
        reason = ' '.join(str(error).split()).split(', at /')[0]
        print(f'error: invalid ROS arguments: {reason}', file=sys.stderr)
        return 2
    nodes: list[Node] = []
    code = 0
    try:
        try:
            for factory in factories:
                nodes.append(factory())
        except ValueError as error:
            # Start-up configuration errors (bad parameter, file): one line, no traceback.
            print(f'error: {error}', file=sys.stderr)
            sys.stdout.flush()
            sys.stderr.flush()
            # Leave at once: a half-built rclpy node can deadlock the interpreter's
            # teardown (seen once: a controller with a missing vehicle file printed this
            # line and then hung). Nothing has run yet, so there is nothing to close.
            os._exit(2)
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # Everything built so far (modules, the nodes) lives as long as the process: keep
        # it out of the cyclic collector, whose full passes over it took milliseconds.
        gc.freeze()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else 0
    except Exception:
        # SIGTERM/SIGINT shut the context down while a callback was publishing or the
        # executor was waiting: rclpy then raises from inside spin. That is a normal stop;
        # anything raised while the context is still valid is a real error.
        if not nodes or rclpy.ok(context=nodes[0].context):
            raise
    finally:
        # A second SIGINT must not break the close: ros2 launch, when its stdin is not a
        # terminal, forwards its own SIGINT on top of the one the process group got, and that
        # one used to land in destroy_node() as a KeyboardInterrupt traceback. A SIGTERM now
        # ends the process at once, without a traceback.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for node in nodes:
            line = farewell(node) if farewell is not None else ''
            logger_name = node.get_logger().name
            node.destroy_node()
            if line:
                rclpy.logging.get_logger(logger_name).info(line)
        rclpy.try_shutdown()
    return code
