"""
``ros2 run quad_control attitude_sim``: the plant and the controller nodes in one process.

This is ROS 2's manual composition (as in ros2/demos' ``composition`` package): the two stay
separate nodes, named ``plant`` and ``controller``, with their own parameters, topics and
services, visible to every other process; only the imu and motor_command messages between
them no longer wake another process. On this 2-core machine that takes the real-time
command latency p99 under 2 ms, which two processes do not reach (README, benchmarks).

Parameters are given as for the separate nodes; a parameter meant for one node only takes
its name as prefix, as ROS 2 arguments allow: ``--ros-args -p plant:time_mode:=lockstep
-p controller:use_sim_time:=true``. rcl matches that prefix only for a node outside any
namespace; inside one, put the overrides in a parameters file keyed ``/**/plant`` and
``/**/controller`` (the launch file does this for ``composed:=true``). A parameter without
prefix goes to both nodes (``-p vehicle_file:=...``).
"""

from __future__ import annotations

from typing import Optional

from quad_control.controller_node import make_controller
from quad_msgs_util.ros.node_runtime import run_nodes
from quad_plant.plant_node import make_plant, PlantNode
from rclpy.node import Node


def _summary(node: Node) -> str:
    """Return the plant's shutdown line (latency, commands), as plant_node logs it."""
    return node.summary() if isinstance(node, PlantNode) else ''


def main(args: Optional[list] = None) -> int:
    """Entry point of ``ros2 run quad_control attitude_sim``."""
    return run_nodes([make_controller, make_plant], args, farewell=_summary)


if __name__ == '__main__':
    raise SystemExit(main())
