"""
``ros2 run quad_control trajectory``: send an attitude trajectory to a controller.

``--preset paper`` is the seed paper's tracking task (roll 20 deg at 0.5 rad/s, yaw
10 deg at 0.1 rad/s); otherwise give per-axis sinusoids with --amplitude/--frequency.

Size: the controller refuses a trajectory of more than ``max_trajectory_points`` points
(default 5,000), so the tool refuses one too (exit code 2) unless ``--max-points`` says the
controller was given more. The controller subscribes best effort: a message of more than
about :data:`BEST_EFFORT_BYTES` may vanish on the way without a trace (Fast DDS sends larger
samples as UDP fragments that a best-effort reader does not ask again), so the tool warns
above that size.

Delivery: "sent" is printed only once the controller's reader has matched this publisher
both ways (quad_msgs_util.cli.one_shot_publisher.deliver), otherwise one error line and exit
code 1 after ``--wait`` seconds. It is sent once: a trajectory stamped 0 starts when it is
received and the controller does not deduplicate it, so a second copy would restart it.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Optional, Sequence

from quad_control.input_guard import GuardSettings
from quad_control.reference import AXES, PAPER_TRACKING, SampledTrajectory, sinusoid_trajectory
from quad_msgs_util.cli.one_shot_publisher import publish_once_cli
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.conversions import joint_trajectory
from rclpy.utilities import remove_ros_args
from trajectory_msgs.msg import JointTrajectory

#: Serialized size above which a best-effort delivery was seen to lose the message here
#: (5,000 points with rates, 440 KB, arrived; 10,000, 880 KB, did not: tests/benchmarks/
#: bench_trajectory.py).
BEST_EFFORT_BYTES = 450_000


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='trajectory', description=(
        'Publish a sampled roll/pitch/yaw sinusoid as trajectory_msgs/JointTrajectory on '
        'attitude_trajectory; it starts when the controller receives it.'))
    parser.add_argument('--preset', choices=('paper',), help='paper: roll 20 deg @ 0.5 rad/s, '
                        'yaw 10 deg @ 0.1 rad/s')
    parser.add_argument('--amplitude', type=float, nargs=3, metavar=('ROLL', 'PITCH', 'YAW'),
                        help='amplitudes (rad, or deg with --deg)')
    parser.add_argument('--frequency', type=float, nargs=3, metavar=('ROLL', 'PITCH', 'YAW'),
                        help='angular frequencies [rad/s]')
    parser.add_argument('--deg', action='store_true', help='amplitudes are in degrees')
    parser.add_argument('--duration', type=float, default=63.0, help='seconds (default 63)')
    parser.add_argument('--sample-period', type=float, default=0.05,
                        help='seconds between points (default 0.05)')
    parser.add_argument('--wait', type=float, default=10.0,
                        help='seconds to wait for a subscriber and the delivery (default 10)')
    parser.add_argument('--topic', default=topics.ATTITUDE_TRAJECTORY)
    parser.add_argument('--max-points', type=int, default=GuardSettings().max_trajectory_points,
                        help="the controller's max_trajectory_points (default %(default)s): "
                        'a longer trajectory is refused here, as it would be there')
    args = parser.parse_args(argv)
    if args.preset is None and (args.amplitude is None or args.frequency is None):
        parser.error('give --preset paper, or both --amplitude and --frequency')
    numbers = list(args.amplitude or []) + list(args.frequency or []) + [args.duration]
    if not all(math.isfinite(v) for v in numbers):
        parser.error(f'amplitudes, frequencies and duration {numbers}: must be finite')
    if args.max_points < 1:
        parser.error(f'--max-points {args.max_points}: must be >= 1')
    return args


def size_problems(trajectory: SampledTrajectory, message: JointTrajectory,
                  max_points: int) -> tuple[Optional[str], Optional[str]]:
    """Return (error, warning) about the trajectory's size; None where there is none."""
    from rclpy.serialization import serialize_message
    count = len(trajectory.times)
    if count > max_points:
        return (f'{count} points: more than the controller accepts (max_trajectory_points '
                f'{max_points}); use a longer --sample-period or a shorter --duration, or '
                f'raise max_trajectory_points on the controller and give --max-points'), None
    size = len(serialize_message(message))
    if size > BEST_EFFORT_BYTES:
        return None, (f'warning: {count} points are {size} bytes: the controller subscribes '
                      f'best effort and a message above about {BEST_EFFORT_BYTES} bytes may '
                      'be lost on the way without a trace; check its log for "trajectory '
                      'accepted"')
    return None, None


def build_trajectory(args: argparse.Namespace) -> SampledTrajectory:
    """Return the sampled trajectory the arguments describe (ValueError on bad values)."""
    if args.preset == 'paper':
        amplitudes, frequencies = PAPER_TRACKING['amplitudes'], PAPER_TRACKING['frequencies']
    else:
        scale = math.pi / 180.0 if args.deg else 1.0
        amplitudes = [a * scale for a in args.amplitude]
        frequencies = args.frequency
    return sinusoid_trajectory(amplitudes, frequencies, args.duration, args.sample_period)


def trajectory_message(trajectory: SampledTrajectory) -> JointTrajectory:
    """Return a JointTrajectory with stamp 0 (start on receipt)."""
    return joint_trajectory(trajectory.axes, trajectory.times, trajectory.positions,
                            trajectory.velocities)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    argv = list(sys.argv if argv is None else argv)
    args = parse_arguments(remove_ros_args(argv)[1:])
    try:
        trajectory = build_trajectory(args)
    except ValueError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    message = trajectory_message(trajectory)
    error, warning = size_problems(trajectory, message, args.max_points)
    if error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    if warning:
        print(warning, file=sys.stderr)
    return publish_once_cli(argv, 'trajectory', JointTrajectory, args.topic, message, args.wait,
                            lambda topic: f'sent {len(trajectory.times)} points over '
                                          f'{trajectory.duration:g} s ({", ".join(AXES)}) '
                                          f'to {topic}')


if __name__ == '__main__':
    raise SystemExit(main())
