"""
Worst motor-command gap while the controller accepts (or refuses) a large trajectory.

Issue #12.2: a 20,000-point JointTrajectory stopped the motor commands for 0.5-0.6 s (the plant
went into its failsafe) because the controller deserialised and validated it point by point
in its control thread. This benchmark runs ``plant_node`` (realtime, 500 Hz) and
``controller_node`` as two processes, a probe in this process that takes ``motor_command``
raw (arrival time and stamp of each, a 2,000-deep queue so that a stall of the probe loses
nothing), and a sender process that publishes, sizes interleaved, five times each,
trajectories of 1,000 points, of the largest size the controller accepts
(``max_trajectory_points``, default 5,000) and of twice that (refused from its length before
it is decoded, when it arrives at all). For each send, from just before it to 1.5 s after:

* the worst gap between the *stamps* of two consecutive commands: each command carries the
  stamp of the state it answers and the plant stamps a state every 2 ms, so a gap of n
  periods means n - 1 states went unanswered;
* the worst gap between two command *arrivals* at the probe;
* the same for the quiet second before the send (the floor on this shared 2-core machine),
  and the plant's ``failsafe_entries`` from /diagnostics;
* what the controller logs it spent reading and checking the trajectory in its control
  thread ("read and checked in X ms", the code after the fix; the gaps include the load of
  the machine and the transport, this number does not).

Rows: the median over the five sends of the worst stamp gap (max and quiet floor in the note).
Target: the largest accepted size leaves no state unanswered beyond a few control periods
(median worst stamp gap <= 10 ms = 5 periods). The controller subscribes best effort: on this
host messages near 1 MB often never arrive ("not delivered"), see the README.

``--source DIR`` runs the controller from another source tree (its quad_control, quad_plant,
quad_msgs_util first on PYTHONPATH), e.g. ``git archive <commit> quad_control quad_plant
quad_msgs_util | tar -x -C DIR`` to measure the code before a change.

Usage: python tests/benchmarks/bench_trajectory.py [--quick] [--json PATH] [--source DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import re
import struct
import subprocess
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
REPEATS = 5
SENDER_READY = 'SENDER READY'


def trajectory_bytes(points: int) -> bytes:
    """Return a serialised roll/pitch/yaw sinusoid with rates, points 10 ms apart, stamp 0."""
    from quad_msgs_util.ros.conversions import joint_trajectory
    from rclpy.serialization import serialize_message
    times = [k * 0.01 for k in range(points)]
    positions = [(0.2 * math.sin(t), 0.1 * math.sin(0.5 * t), 0.1 * math.sin(0.1 * t))
                 for t in times]
    velocities = [(0.2 * math.cos(t), 0.05 * math.cos(0.5 * t), 0.01 * math.cos(0.1 * t))
                  for t in times]
    return serialize_message(joint_trajectory(('roll', 'pitch', 'yaw'), times, positions,
                                              velocities))


class Probe:
    """motor_command arrival times and stamps (read raw) and the plant's diagnostics."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from quad_msgs_util.ros import qos_profiles as topics
        from quad_msgs_util.ros.lean_executor import LeanExecutor
        from sensor_msgs.msg import JointState
        rclpy.init()
        self.node = rclpy.create_node('bench_trajectory_probe')
        self.arrivals: list[float] = []
        self.stamps: list[int] = []
        self.plant: dict[str, str] = {}
        stamp_of = struct.Struct('<iI').unpack_from  # header.stamp after the CDR header

        def on_command(data: bytes) -> None:
            sec, nanosec = stamp_of(data, 4)
            self.stamps.append(sec * 1_000_000_000 + nanosec)
            self.arrivals.append(time.monotonic())

        # Deep enough that a stall of the probe itself loses no command (which would look
        # like a stamp gap): depth 2000 = 4 s at 500 Hz.
        deep = topics.state_qos()
        deep.depth = 2000
        self.node.create_subscription(JointState, topics.MOTOR_COMMAND, on_command, deep,
                                      raw=True)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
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

    def worst_gaps(self, start: float, end: float) -> tuple[Optional[float], Optional[float]]:
        """Longest interval [s] between two commands arriving in [start, end]: stamps, arrivals."""
        pairs = [(t, s) for t, s in zip(list(self.arrivals), list(self.stamps))
                 if start <= t <= end]
        if len(pairs) < 2:
            return None, None
        stamps = sorted(s for _, s in pairs)
        return (max(b - a for a, b in zip(stamps, stamps[1:])) * 1e-9,
                max(b[0] - a[0] for a, b in zip(pairs, pairs[1:])))

    def close(self) -> None:
        import rclpy
        self.running = False
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown()


def role_sender(sizes: list[int]) -> int:
    """Child process: publish the trajectory of N points for each line 'N' read on stdin."""
    import rclpy
    from quad_msgs_util.ros import qos_profiles as topics
    from trajectory_msgs.msg import JointTrajectory
    payloads = {n: trajectory_bytes(n) for n in sizes}
    rclpy.init()
    node = rclpy.create_node('bench_trajectory_sender')
    publisher = node.create_publisher(JointTrajectory, topics.ATTITUDE_TRAJECTORY,
                                      topics.state_qos())
    print(SENDER_READY, flush=True)
    for line in sys.stdin:
        points = int(line)
        publisher.publish(payloads[points])
        print(f'sent {points} {len(payloads[points])}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _send(probe: Probe, controller: Any, sender: Any, points: int) -> dict[str, Any]:
    """Publish one trajectory; the gaps around it and in the quiet second before it."""
    failsafe_before = int(probe.plant.get('failsafe_entries', '0'))
    accepted_before = controller.text().count(f'trajectory accepted: {points} points')
    quiet_end = time.monotonic()
    time.sleep(0.05)
    sent = time.monotonic()
    sender.stdin.write(f'{points}\n')
    sender.stdin.flush()
    time.sleep(1.6)  # the window, and the plant's 1 Hz diagnostics
    quiet, _ = probe.worst_gaps(quiet_end - 1.0, quiet_end)
    gap, arrival = probe.worst_gaps(sent - 0.05, sent + 1.5)
    log = controller.text()
    accepted = log.count(f'trajectory accepted: {points} points') > accepted_before
    # What the controller logs it spent reading and checking it (the code after the fix).
    costs = re.findall(rf'trajectory accepted: {points} points .* \(read and checked in '
                       r'([0-9.]+) ms\)', log)
    return {'gap': gap, 'quiet': quiet, 'arrival': arrival,
            'cost': float(costs[-1]) * 1e-3 if accepted and costs else None,
            'failsafe': int(probe.plant.get('failsafe_entries', '0')) - failsafe_before,
            'accepted': accepted,
            'refused': bool(re.search(rf'rejected trajectory \(size\).*{points}', log))}


def _ms(value: Optional[float]) -> str:
    return 'n/a' if value is None else f'{value:.1f} ms'


def _summary(points: int, size: int, runs: list[dict[str, Any]]) -> dict[str, Any]:
    def ms(key: str, pick: Any = benchlib.median) -> Optional[float]:
        values = [r[key] for r in runs if r[key] is not None]
        return pick(values) * 1e3 if values else None
    accepted = sum(r['accepted'] for r in runs)
    return {'points': points, 'bytes': size, 'sends': len(runs),
            'worst_gap_ms': ms('gap'), 'max_gap_ms': ms('gap', max),
            'quiet_gap_ms': ms('quiet'), 'arrival_gap_ms': ms('arrival'),
            'controller_ms': ms('cost'), 'controller_max_ms': ms('cost', max),
            'failsafe_entries': sum(r['failsafe'] for r in runs),
            'outcome': (f'accepted {accepted} of {len(runs)}' if accepted else
                        'refused' if any(r['refused'] for r in runs) else 'not delivered')}


def collect(quick: bool = False, source: Optional[str] = None) -> dict[str, Any]:
    """Run the nodes, send the trajectories, return rows and details."""
    env = benchlib.ros_env(DOMAIN)
    os.environ.update({'ROS_DOMAIN_ID': env['ROS_DOMAIN_ID'],
                       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    controller_env = dict(env)
    if source:
        first = [os.path.join(source, p) for p in benchlib.PACKAGES]
        controller_env['PYTHONPATH'] = os.pathsep.join(first + [env['PYTHONPATH']])
    sizes = {n: len(trajectory_bytes(n)) for n in SIZES}
    # The sender is a process of its own: publishing a large message must not stall the
    # probe's process (that would show as a gap that is not the controller's).
    sender = subprocess.Popen([sys.executable, __file__, '--role-sender'], env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              bufsize=1, start_new_session=True)
    if sender.stdout.readline().strip() != SENDER_READY:
        raise RuntimeError('the trajectory sender did not start')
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
        repeats = 2 if quick else REPEATS
        runs: dict[int, list[dict[str, Any]]] = {n: [] for n in SIZES}
        for _ in range(repeats):  # sizes interleaved: a load burst hits all alike
            for points in SIZES:
                runs[points].append(_send(probe, controller, sender, points))
        for points in SIZES:
            case = _summary(points, sizes[points], runs[points])
            details['cases'][str(points)] = case
            print(f'{points} points ({case["bytes"]} bytes), {repeats} sends: '
                  f'{case["outcome"]}; worst command stamp gap median '
                  f'{case["worst_gap_ms"]:.1f} ms, max {case["max_gap_ms"]:.1f} ms (quiet '
                  f'windows: median {case["quiet_gap_ms"]:.1f} ms); arrival gap median '
                  f'{case["arrival_gap_ms"]:.1f} ms; failsafe entries '
                  f'{case["failsafe_entries"]}; controller read+check '
                  f'{_ms(case["controller_ms"])} (max {_ms(case["controller_max_ms"])})',
                  flush=True)
            rows.append(benchlib.row(
                f'trajectory.gap_{points}', f'worst command stamp gap, {points}-point '
                f'trajectory ({case["outcome"]}), median of {repeats}', 'ms',
                case['worst_gap_ms'],
                target=f'<= {TARGET_GAP_MS:g} ms' if points == 5_000 else '',
                check=lambda ours, _: ours <= TARGET_GAP_MS,
                note=f'max {case["max_gap_ms"]:.1f} ms; quiet median '
                     f'{case["quiet_gap_ms"]:.1f} ms; failsafe entries '
                     f'{case["failsafe_entries"]}; controller read+check median '
                     f'{_ms(case["controller_ms"])}'))
    finally:
        sender.stdin.close()
        try:
            sender.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            sender.kill()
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
    parser.add_argument('--role-sender', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role_sender:
        return role_sender(list(SIZES))
    result = collect(args.quick, args.source)
    if not args.no_table:
        print(benchlib.table(result['rows']))
    if args.json:
        benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    benchlib.use_source_tree()
    sys.exit(main())
