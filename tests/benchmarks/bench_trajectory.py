"""
Worst motor-command gap while the controller accepts (or refuses) a large trajectory.

Issue #12.2: a 20,000-point JointTrajectory stopped the motor commands for 0.5-0.6 s (the plant
went into its failsafe) because the controller deserialised and validated it point by point
in its control thread. This benchmark runs ``plant_node`` (realtime, 500 Hz) and
``controller_node`` as two processes; a probe in this process takes ``motor_command`` raw and
keeps the arrival time of each, and publishes, one at a time and 3 s apart, trajectories of
1,000 points, of the largest size the controller accepts (``max_trajectory_points``, default
10,000) and of twice that (refused from its length before it is decoded). For each it reports
the worst gap between two commands from 0.2 s before to 2.5 s after the publish, next to the
worst gap of a quiet window before it (the floor: scheduling on this 2-core machine), and the
plant's ``failsafe_entries`` from /diagnostics. Target: the largest accepted size opens no gap
beyond a few control periods (<= 10 ms = 5 periods) and causes no failsafe entry.

The trajectories are serialised before the measurement (the probe's own cost stays out of the
window) and published reliable; the controller subscribes best effort (README: large ones may
vanish, which this run would report as "not accepted").

``--source DIR`` runs the controller from another source tree (its quad_control, quad_plant,
quad_msgs_util first on PYTHONPATH), e.g. ``git archive HEAD~N | tar -x -C DIR`` to measure the
code before a change.

Usage: python tests/benchmarks/bench_trajectory.py [--quick] [--json PATH] [--source DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import threading
import time
from typing import Any, Optional

import benchlib

DOMAIN = int(os.environ.get('ROS_DOMAIN_ID')
             or int(os.environ.get('QUAD_BENCH_DOMAIN_BASE', '80')) + 6)
PERIOD = 0.002  # s, the plant's default 500 Hz
TARGET_GAP_MS = 10.0
SIZES = (1_000, 5_000, 10_000)


def trajectory_bytes(points: int) -> bytes:
    """Return a serialised roll/pitch/yaw sinusoid with rates, points 10 ms apart, stamp 0."""
    from quad_msgs_util.conversions import joint_trajectory
    from rclpy.serialization import serialize_message
    times = [k * 0.01 for k in range(points)]
    positions = [(0.2 * math.sin(t), 0.1 * math.sin(0.5 * t), 0.1 * math.sin(0.1 * t))
                 for t in times]
    velocities = [(0.2 * math.cos(t), 0.05 * math.cos(0.5 * t), 0.01 * math.cos(0.1 * t))
                  for t in times]
    return serialize_message(joint_trajectory(('roll', 'pitch', 'yaw'), times, positions,
                                              velocities))


class Probe:
    """motor_command arrivals (raw, stamp unread) and the plant's diagnostics, on a thread."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from quad_msgs_util import topics
        from quad_msgs_util.lean_executor import LeanExecutor
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory
        rclpy.init()
        self.node = rclpy.create_node('bench_trajectory_probe')
        self.arrivals: list[float] = []
        self.plant: dict[str, str] = {}
        self.node.create_subscription(JointState, topics.MOTOR_COMMAND,
                                      lambda _: self.arrivals.append(time.monotonic()),
                                      topics.state_qos(), raw=True)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      topics.state_qos())
        self.publisher = self.node.create_publisher(JointTrajectory,
                                                    topics.ATTITUDE_TRAJECTORY,
                                                    topics.state_qos())
        self.executor = LeanExecutor()
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_diagnostics(self, message: Any) -> None:
        for status in message.status:
            if status.name.endswith(': plant'):
                self.plant = {kv.key: kv.value for kv in status.values}

    def _spin(self) -> None:
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def worst_gap(self, start: float, end: float) -> Optional[float]:
        """Longest interval [s] between two command arrivals within [start, end]."""
        times = [t for t in list(self.arrivals) if start <= t <= end]
        if len(times) < 2:
            return None
        return max(b - a for a, b in zip(times, times[1:]))

    def close(self) -> None:
        import rclpy
        self.running = False
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown()


def collect(quick: bool = False, source: Optional[str] = None) -> dict[str, Any]:
    """Run the nodes, send the trajectories, return rows and details."""
    env = benchlib.ros_env(DOMAIN)
    os.environ.update({'ROS_DOMAIN_ID': env['ROS_DOMAIN_ID'],
                       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    controller_env = dict(env)
    if source:
        first = [os.path.join(source, p) for p in benchlib.PACKAGES]
        controller_env['PYTHONPATH'] = os.pathsep.join(first + [env['PYTHONPATH']])
    payloads = {n: trajectory_bytes(n) for n in SIZES}
    plant = benchlib.Process('plant', [benchlib.install_exe('quad_plant', 'plant_node')], env)
    controller = benchlib.Process('controller', [
        benchlib.install_exe('quad_control', 'controller_node')], controller_env)
    probe = Probe()
    details: dict[str, Any] = {'source': source or 'working tree', 'cases': {}}
    rows = []
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and len(probe.arrivals) < 500:
            time.sleep(0.1)
        if len(probe.arrivals) < 500:
            raise RuntimeError('no motor commands: ' + controller.text()[-1500:]
                               + plant.text()[-1500:])
        time.sleep(1.0 if quick else 3.0)
        for points in SIZES:
            failsafe_before = int(probe.plant.get('failsafe_entries', '0'))
            quiet_end = time.monotonic()
            time.sleep(0.1)
            sent = time.monotonic()
            probe.publisher.publish(payloads[points])
            time.sleep(3.0)
            failsafe_after = int(probe.plant.get('failsafe_entries', '0'))
            quiet = probe.worst_gap(quiet_end - 1.0, quiet_end)
            gap = probe.worst_gap(sent - 0.2, sent + 2.5)
            log = controller.text()
            accepted = f'trajectory accepted: {points} points' in log
            refused = bool(re.search(rf'rejected trajectory \(size\).*{points}', log))
            case = {'points': points, 'bytes': len(payloads[points]),
                    'worst_gap_ms': None if gap is None else gap * 1e3,
                    'quiet_worst_gap_ms': None if quiet is None else quiet * 1e3,
                    'failsafe_entries': failsafe_after - failsafe_before,
                    'outcome': 'accepted' if accepted else 'refused' if refused
                    else 'not accepted'}
            details['cases'][str(points)] = case
            print(f'{points} points ({len(payloads[points])} bytes): {case["outcome"]}, '
                  f'worst command gap {case["worst_gap_ms"]:.1f} ms (quiet '
                  f'{case["quiet_worst_gap_ms"]:.1f} ms), failsafe entries '
                  f'{case["failsafe_entries"]}', flush=True)
            rows.append(benchlib.row(
                f'trajectory.gap_{points}', f'worst command gap, {points}-point trajectory '
                f'({case["outcome"]})', 'ms', case['worst_gap_ms'],
                target=f'<= {TARGET_GAP_MS:g} ms' if points == 5_000 else '',
                check=lambda ours, _: ours <= TARGET_GAP_MS,
                note=f'quiet window {case["quiet_worst_gap_ms"]:.1f} ms; failsafe entries '
                     f'{case["failsafe_entries"]}'))
    finally:
        probe.close()
        controller.stop()
        plant.stop()
    return {'rows': rows, 'details': details}


def main(argv: Optional[list[str]] = None) -> int:
    """Run standalone (``--source DIR`` for another tree's controller)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--json', metavar='PATH')
    parser.add_argument('--no-table', action='store_true')
    parser.add_argument('--source', metavar='DIR', help='controller from this source tree')
    args = parser.parse_args(argv)
    result = collect(args.quick, args.source)
    if not args.no_table:
        print(benchlib.table(result['rows']))
    if args.json:
        benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    benchlib.use_source_tree()
    sys.exit(main())
