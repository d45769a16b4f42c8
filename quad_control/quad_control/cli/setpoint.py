"""
``ros2 run quad_control setpoint``: send one attitude setpoint to a controller.

Example: ``ros2 run quad_control setpoint --roll 20 --deg`` (or, in a namespace,
``... --ros-args -r __ns:=/uav1``).

It prints "sent" only once the controller's reader has matched this publisher both ways
(quad_msgs_util.cli.one_shot_publisher.deliver), and sends :data:`COPIES` copies a few ms
apart to a best-effort reader: a setpoint is idempotent, so a copy lost on the way costs
nothing. Otherwise one error line and exit code 1 after ``--wait`` seconds.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Optional, Sequence

from geometry_msgs.msg import Vector3Stamped
from quad_msgs_util.cli.one_shot_publisher import publish_once_cli
from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.conversions import vector3_stamped
from rclpy.utilities import remove_ros_args

#: Copies of the setpoint sent to a best-effort reader (the same setpoint, taken again).
COPIES = 3


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='setpoint', description=(
        'Publish one roll/pitch/yaw setpoint on attitude_setpoint, like `ros2 topic pub '
        '--once -w 1`, but say "sent" only once the subscriber has matched this publisher '
        'both ways (exit 1 otherwise).'))
    parser.add_argument('--roll', type=float, default=0.0, help='roll (rad, or deg with --deg)')
    parser.add_argument('--pitch', type=float, default=0.0, help='pitch')
    parser.add_argument('--yaw', type=float, default=0.0, help='yaw')
    parser.add_argument('--deg', action='store_true', help='angles are in degrees')
    parser.add_argument('--wait', type=float, default=10.0,
                        help='seconds to wait for a subscriber and the delivery (default 10)')
    parser.add_argument('--topic', default=topics.ATTITUDE_SETPOINT,
                        help='topic (relative names follow the node namespace)')
    args = parser.parse_args(argv)
    values = (args.roll, args.pitch, args.yaw)
    if not all(math.isfinite(v) for v in values):
        parser.error(f'--roll/--pitch/--yaw {list(values)}: must be finite numbers')
    if args.wait <= 0:
        parser.error(f'--wait {args.wait}: must be > 0 seconds')
    return args


def setpoint_message(args: argparse.Namespace) -> Vector3Stamped:
    """Return the setpoint message in radians."""
    scale = math.pi / 180.0 if args.deg else 1.0
    return vector3_stamped(Vector3Stamped().header.stamp, '',
                           (args.roll * scale, args.pitch * scale, args.yaw * scale))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    argv = list(sys.argv if argv is None else argv)
    args = parse_arguments(remove_ros_args(argv)[1:])
    message = setpoint_message(args)
    v = message.vector
    return publish_once_cli(argv, 'setpoint', Vector3Stamped, args.topic, message, args.wait,
                            lambda topic: f'sent roll {v.x:.6f} pitch {v.y:.6f} yaw '
                                          f'{v.z:.6f} rad to {topic}', copies=COPIES)


if __name__ == '__main__':
    raise SystemExit(main())
