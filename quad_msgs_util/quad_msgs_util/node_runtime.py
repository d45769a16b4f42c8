"""
Start and stop an rclpy node the same way in every executable of the system.

rclpy.init() installs SIGINT/SIGTERM handlers; spinning then ends with
KeyboardInterrupt or ExternalShutdownException. Both are a normal stop: the
node is given a chance to close what it holds, destroyed, and the process
exits 0 without a traceback.
"""

from __future__ import annotations

import os
import sys
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def make_executor(kind: Optional[str] = None):  # noqa: ANN201 - rclpy has no common base
    """
    Return the executor named by ``kind`` or $QUAD_EXECUTOR: 'events' (default) or 'single'.

    rclpy's experimental EventsExecutor halves the per-message CPU cost, but in the pinned
    rclpy its ``spin()`` never fires timers, so :func:`run_node` drives it with
    ``spin_once`` in a loop.
    """
    kind = kind or os.environ.get('QUAD_EXECUTOR', 'events')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            return SingleThreadedExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f'QUAD_EXECUTOR = {kind!r}: must be events or single')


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
            return 2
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
