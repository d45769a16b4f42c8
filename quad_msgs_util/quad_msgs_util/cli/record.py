"""
``record``: record ROS 2 topics into a rosbag2 bag (MCAP by default), or recover a bag.

Examples::

    record -o run1 imu attitude motor_command        # these topics (relative: node namespace)
    record -o run1 --all --duration 10 --use-sim-time
    record -o run1 --storage sqlite3 --all
    record --recover run1                            # after the recorder was killed
    record --recover run1 -o /other/disk/run1        # write the recovered bag elsewhere

SIGINT or SIGTERM stop the recording cleanly (exit code 0): messages already delivered to the
recorder are still written (``--drain``), the bag is closed and the per-topic counts printed.
A second signal skips the drain.

A full disk (or any failed write) stops the recording with a one-line error and exit code 1;
the per-topic counts of what the bag holds are printed and the bag is left for
``record --recover`` (in place, which needs room for a copy, or ``-o DIR`` on another disk).
If the clock runs backwards (a rogue ``/clock`` under ``--use-sim-time``) the recorder warns
once, stamps the messages with the latest time already recorded (see
:mod:`quad_msgs_util.bag.receive_time`) and reports the counts at the end.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from typing import Any, Sequence

from quad_msgs_util.bag.bag_writer import (
    BagDiskFullError,
    BagWriter,
    BagWriterError,
    check_new_path,
    DEFAULT_FLUSH_PERIOD,
    recover,
    recoverable_counts,
    STORAGE_CHOICES,
)
from quad_msgs_util.cli.parser import OneLineErrorParser


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``record``."""
    p = OneLineErrorParser(prog='record', description='Record ROS 2 topics into a rosbag2 bag.')
    p.add_argument('topics', nargs='*', metavar='TOPIC', help='topics to record')
    p.add_argument('-o', '--output', help='bag directory to create (must not exist); with '
                   '--recover: write the recovered bag there and leave BAG as it is')
    p.add_argument('--storage', choices=STORAGE_CHOICES, default='mcap',
                   help='storage plugin (default: mcap)')
    p.add_argument('-a', '--all', action='store_true', help='record all (non-hidden) topics')
    p.add_argument('--include-hidden', action='store_true', help='with --all, hidden too')
    p.add_argument('--duration', type=float, metavar='S',
                   help='stop after S seconds (wall clock)')
    p.add_argument('--use-sim-time', action='store_true',
                   help='stamp messages with the /clock time')
    p.add_argument('--qos-depth', type=int, default=1000, metavar='N',
                   help='subscription history depth (default 1000)')
    p.add_argument('--flush-period', type=float, default=DEFAULT_FLUSH_PERIOD, metavar='S',
                   help='flush to disk at least every S seconds (default 0.5)')
    p.add_argument('--discovery-period', type=float, default=0.5, metavar='S',
                   help='look for new topics every S seconds (default 0.5)')
    p.add_argument('--drain', type=float, default=2.0, metavar='S',
                   help='on stop, keep taking queued messages for up to S s (default 2)')
    p.add_argument('--recover', metavar='BAG',
                   help='rebuild a bag whose recorder died, then exit')
    p.add_argument('--force', action='store_true',
                   help='with --recover: rebuild metadata.yaml even if present')
    return p


def _check_args(p: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    if a.recover:
        if a.topics or a.all:
            p.error('--recover takes a bag path (and optionally -o/--output), not topics')
        return
    if not a.output:
        p.error('-o/--output is required')
    if a.all and a.topics:
        p.error('give either --all or topics, not both')
    if not a.all and not a.topics:
        p.error('give topics to record or --all')
    if a.duration is not None and not a.duration > 0:
        p.error('--duration must be > 0')
    if a.qos_depth < 1:
        p.error('--qos-depth must be >= 1')
    if not a.flush_period > 0 or not a.discovery_period > 0:
        p.error('periods must be > 0')
    if a.drain < 0:
        p.error('--drain must be >= 0')


def format_counts(counts: dict[str, int]) -> str:
    """Return the per-topic count table printed on close."""
    width = max([len(t) for t in counts] + [5])
    lines = [f'  {t:<{width}}  {n:>9d}' for t, n in sorted(counts.items())]
    lines.append(f'  {"total":<{width}}  {sum(counts.values()):>9d}')
    return '\n'.join(lines)


def _recover(path: str, force: bool, output: str | None) -> int:
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        rep = recover(path, force=force, output=output)
    except BagDiskFullError as err:
        if err.storage_recovered:
            where = 'the storage file is whole, only metadata.yaml is missing: free some space '
            where += 'and run --recover again'
        elif output is None:
            where = ('nothing was changed; recover into a directory on another disk with '
                     '-o/--output DIR')
        else:
            where = 'nothing was written'
        sys.stderr.write(f'record: error: {err}; {where}\n')
        _print_recoverable(path)
        return 1
    except BagWriterError as err:
        sys.stderr.write(f'record: error: {err}\n')
        return 1
    except KeyboardInterrupt:
        sys.stderr.write('record: interrupted; no partial copy is left, run --recover again\n')
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    repaired = ', '.join(rep.repaired_files) or 'none'
    print(f'recovered {rep.path} ({rep.storage}): {rep.message_count} messages, '
          f'repaired files: {repaired}, dropped {rep.dropped_bytes} bytes of a partial record')
    print(format_counts(rep.counts))
    return 0


def _print_recoverable(path: str) -> None:
    """Print what a bag that could not be recovered here holds (read only)."""
    try:
        counts = recoverable_counts(path)
    except BagWriterError:
        return
    print(f'{path} holds {sum(counts.values())} recoverable messages:')
    print(format_counts(counts), flush=True)


def _interrupt(signum: int, frame: object) -> None:
    """SIGINT/SIGTERM during a recovery: unwind (the partial copy is removed), then exit."""
    raise KeyboardInterrupt


class _StopFlag:
    """Set by SIGINT/SIGTERM; the spin loop polls it (no exception inside a bag write)."""

    def __init__(self) -> None:
        self.signals = 0

    def __call__(self, signum: int, frame: object) -> None:
        self.signals += 1


def _spin(node: Any, executor: Any, stop: _StopFlag, drain_limit: float) -> None:
    """Spin until a signal or the duration limit, then take what is already queued."""
    import rclpy

    while not stop.signals and not node.done.done() and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
    if node.error is not None:
        return  # the bag cannot take more: nothing to drain into
    # drain: messages already delivered to the subscriptions are recorded too
    seen = sum(node.writer.counts.values())
    idle_since = time.monotonic()
    deadline = idle_since + drain_limit
    while stop.signals < 2 and rclpy.ok() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
        now_seen = sum(node.writer.counts.values())
        if now_seen != seen:
            seen, idle_since = now_seen, time.monotonic()
        elif time.monotonic() - idle_since > 0.05:
            break


def _record(a: argparse.Namespace, ros_args: Sequence[str]) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from quad_msgs_util.ros.node_runtime import make_executor
    from quad_msgs_util.bag.recorder_node import RecorderNode

    try:
        check_new_path(a.output)
        writer = BagWriter(a.output, a.storage, flush_period=a.flush_period)
    except BagWriterError as err:
        sys.stderr.write(f'record: error: {err}\n')
        return 1
    stop = _StopFlag()
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    rc = 0
    try:
        try:
            # our own handlers: a signal only sets a flag, so it never interrupts a bag write
            rclpy.init(args=list(ros_args), signal_handler_options=SignalHandlerOptions.NO)
            node = RecorderNode(
                writer, None if a.all else a.topics, duration=a.duration,
                use_sim_time=a.use_sim_time, discovery_period=a.discovery_period,
                depth=a.qos_depth, include_hidden=a.include_hidden)
        except Exception as err:  # noqa: B902 - rclpy raises many types; tell the user in one line
            sys.stderr.write(f'record: error: cannot start the recorder node: '
                             f'{" ".join(str(err).split())}\n')
            rc = 1
        else:
            executor = make_executor()
            executor.add_node(node)
            print(f'recording to {a.output} ({a.storage}); Ctrl-C to stop', flush=True)
            _spin(node, executor, stop, a.drain)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagWriterError, OSError) as err:
        if writer.error is None:  # else said once below
            sys.stderr.write(f'record: error: {" ".join(str(err).split())}\n')
        rc = 1
    finally:
        # further signals only count (a second one skips the drain): closing is not interrupted
        clock_note = ''
        if node is not None:
            clock_note = node.receive_times.summary()
            node.destroy_node()
        try:
            counts = writer.close()
        except BagWriterError as err:
            writer.error = writer.error or err
        if writer.error is not None:
            sys.stderr.write(
                f'record: error: {writer.error}; recording stopped, the bag is left for '
                f'`record --recover {a.output}` (-o DIR to write it to another disk)\n')
            counts, rc = writer.written_counts, 1
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if clock_note:
        print(f'warning: {clock_note}')
    if writer.error is not None:
        print(f'stopped {a.output}: {sum(counts.values())} messages written to the bag')
    else:
        print(f'closed {a.output}: {sum(counts.values())} messages')
    print(format_counts(counts), flush=True)
    return rc


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``record``; return the exit code."""
    full = list(sys.argv if argv is None else ['record', *argv])
    try:
        from rclpy.utilities import remove_ros_args
        args = remove_ros_args(full)[1:]
    except ImportError:
        args = full[1:]
    p = build_parser()
    a = p.parse_args(args)
    _check_args(p, a)
    if a.recover:
        return _recover(a.recover, a.force, a.output)
    return _record(a, full)


if __name__ == '__main__':
    sys.exit(main())
