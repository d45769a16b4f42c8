"""
Start and stop an rclpy node the same way in every executable of the system.

A SIGINT or SIGTERM is a normal stop at every moment of :func:`run_nodes`, start-up and close
included: the nodes built so far are given a chance to close what they hold, destroyed, and
the process exits 0 without a traceback. Launch sends them at any moment (it stops a vehicle
when one of its nodes exits, sometimes while another is still inside ``rclpy.init()``), so:

* :class:`StopSignals` becomes the Python-level handler of both signals first thing. It only
  records the stop and raises nothing: no KeyboardInterrupt can land inside ``rclpy.init()``,
  a constructor or a close, where it was a traceback (issue 16).
* Start-up (``rclpy.init()``, the nodes' constructors, the executor) runs without rclpy's
  handlers (``signal_handler_options=NO``) and looks at the record between its steps: a
  signal there leaves a valid context, so no constructor fails half-way (rclpy's RCLError,
  "Failed to fini rosout publisher", "Failed to publish log message to rosout") and the
  nodes built are destroyed normally. A second signal while starting exits at once (the
  sender insists: launch follows its SIGINT with a SIGTERM after 5 s).
* When spinning starts, rclpy's own handlers are installed (``install_signal_handlers``), on
  top of ours and chained to it: from then on a signal also shuts the context down and wakes
  the executor at once, from rclpy's signal thread, as it always did. Spinning also ends on
  the record alone (waits of at most :data:`SPIN_PERIOD`).
* The close ignores SIGINT (launch may forward a second one), a SIGTERM then ends the
  process at once, and a close that hangs ends after :data:`CLOSE_TIMEOUT` s with the
  threads' stacks on stderr and exit code 1 (faulthandler), instead of needing a SIGKILL.

Order matters: ``signal.signal()`` replaces the process's handler (sigaction), so called after
rclpy's handlers are in, it removes rclpy's C handler. A signal then reaches only the
Python-level handler, which runs when the main thread next executes Python code: a main
thread blocked in ``rcl_wait`` never does, and the node ignores SIGINT. Here every
``signal.signal()`` comes before rclpy's handlers are installed or after spinning has ended.

The node executables' entry points (``quad_plant.entry_points``, ``quad_control.entry_points``)
install the same handler before they import the node (0.4-3 s of imports here), so a signal
during the imports is a clean stop too. Not covered: the interpreter's own start-up and the
console-script wrapper's import of the entry point (milliseconds).
"""

from __future__ import annotations

import atexit
import faulthandler
import functools
import gc
import math
import os
import sys
import time
from typing import Any, Callable, Optional, Sequence
import warnings

from quad_msgs_util.ros.lean_executor import LeanExecutor
from quad_msgs_util.ros.rclpy_compat import lean_executor_unsupported, RCLError
from quad_msgs_util.ros.stop_signals import (STOP_SIGNALS, StopSignals,  # noqa: F401
                                             take_early_stop_signals)
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import install_signal_handlers, SignalHandlerOptions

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


#: Longest wait of one spin [s]: a stop recorded without rclpy's handler ends spinning this late.
SPIN_PERIOD = 0.5
#: Seconds a close may take before the process leaves anyway (exit code 1, stacks on stderr).
CLOSE_TIMEOUT = 10.0


class _Stop(Exception):
    """A stop signal was recorded during start-up: leave it (a normal stop, exit 0)."""


def run_node(factory: Callable[[], Node], args: Optional[Sequence[str]] = None,
             farewell: Optional[Callable[[Node], str]] = None) -> int:
    """Create the node, spin it until a signal, close it cleanly; return the exit code."""
    return run_nodes([factory], args, farewell)


def run_nodes(factories: Sequence[Callable[[], Node]], args: Optional[Sequence[str]] = None,
              farewell: Optional[Callable[[Node], str]] = None) -> int:
    """
    Create the nodes, spin them in one executor until a signal, close them; return the code.

    0 for a stop (a signal, at any moment; a node's SystemExit gives its own code), 2 for
    bad ROS arguments or a start-up configuration error (one line, no traceback).

    ``farewell(node)`` gives a last line (a summary) for each node that spun; it is logged
    under the node's logger name once rclpy is shut down, so that it goes to the console and
    never to /rosout: when rclpy's signal thread has shut the context down before the node
    is destroyed, the node's rosout publisher cannot be removed, and rcl printed "Failed to
    publish log message to rosout" for a line logged after the destruction.

    Several nodes in one process is ROS 2's manual composition: each stays a node of its own
    (name, parameters, topics), and the messages between them never wake another process.
    """
    try:
        # The handler an entry point installed before its imports (it holds a signal that
        # came during them), else a new one.
        stop = take_early_stop_signals() or StopSignals()
    except KeyboardInterrupt:  # SIGINT before the handler was in place: nothing started yet
        return 0
    nodes: list[Node] = []
    spun = False
    code = 0
    try:
        try:
            # rclpy's handlers come when spinning starts (below), not here: a signal during
            # start-up must not shut the context down under the constructors.
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except RCLError as error:
            # A malformed --ros-args (``-p name`` without ``:=value``): rcl's reason, one line.
            reason = ' '.join(str(error).split()).split(', at /')[0]
            print(f'error: invalid ROS arguments: {reason}', file=sys.stderr)
            return 2
        _build(factories, stop, nodes)
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        _check(stop)
        # Everything built so far (modules, the nodes) lives as long as the process: keep
        # it out of the cyclic collector, whose full passes over it took milliseconds.
        gc.freeze()
        stop.starting = False
        # rclpy's own handlers, chained on ours (installed before them): from now on a signal
        # also shuts the context down and wakes the executor at once, as it always did.
        install_signal_handlers(SignalHandlerOptions.ALL)
        spun = True
        while stop.received is None and executor.context.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    except (_Stop, KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else 0
    except Exception:
        # The signal shut the context down while a callback was publishing, the executor was
        # waiting or a constructor was creating entities: rclpy then raises from there. That
        # is a normal stop; anything raised with no signal and a valid context is an error.
        if not stop.requested() and rclpy.ok():
            raise
    finally:
        stop.close()
        _bound_the_close()
        lines = [(node.get_logger().name, farewell(node) if farewell is not None and spun
                  else '') for node in nodes]
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        for logger_name, line in lines:
            if line:
                rclpy.logging.get_logger(logger_name).info(line)
        faulthandler.cancel_dump_traceback_later()
    return code


def _bound_the_close() -> None:
    """
    End the process if the close, or the interpreter's exit after it, hangs (CLOSE_TIMEOUT).

    faulthandler's watchdog is a C thread: it works even while the interpreter finalizes,
    when no Python thread runs any more. The stacks it writes say where the close hung.
    """
    faulthandler.dump_traceback_later(CLOSE_TIMEOUT, exit=True)
    global _EXIT_BOUNDED
    if not _EXIT_BOUNDED:
        _EXIT_BOUNDED = True
        atexit.register(faulthandler.dump_traceback_later, CLOSE_TIMEOUT, exit=True)


_EXIT_BOUNDED = False


def _check(stop: StopSignals) -> None:
    """Leave the start-up (raise _Stop) when a stop signal has come."""
    if stop.requested():
        raise _Stop()


def _build(factories: Sequence[Callable[[], Node]], stop: StopSignals,
           nodes: list[Node]) -> None:
    """
    Build the nodes into ``nodes``; a configuration error (ValueError) exits 2 with one line.

    A signal between two constructors is a stop (_Stop). A signal inside one is a stop too:
    the constructor finishes, or raises because the signal shut the context down under it
    (rclpy's RCLError), which :func:`run_nodes` then takes as the stop. The warnings rclpy
    gives for what it could not create or undo in a context shut down under it ("Failed to
    fini rosout publisher", a RuntimeWarning) are dropped after a stop and shown otherwise.
    """
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            for factory in factories:
                _check(stop)
                try:
                    nodes.append(factory())
                except ValueError as error:
                    if stop.requested():
                        raise _Stop() from None
                    # Start-up configuration errors (bad parameter, file): one line.
                    print(f'error: {error}', file=sys.stderr)
                    sys.stdout.flush()
                    sys.stderr.flush()
                    # Leave at once: a half-built rclpy node can deadlock the interpreter's
                    # teardown (seen once: a controller with a missing vehicle file printed
                    # this line and then hung). Nothing has run yet: nothing to close.
                    os._exit(2)
    finally:
        for warning in () if stop.requested() else caught:
            warnings.showwarning(warning.message, warning.category, warning.filename,
                                 warning.lineno, warning.file, warning.line)
