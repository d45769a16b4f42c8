"""
Console-script entry points of quad_plant's nodes: the stop-signal handler first, then imports.

Importing a node module pulls in rclpy and the message packages (0.4-3 s here); a launch that
stops early can signal the process meanwhile. Each function installs the node runtime's
handler (quad_msgs_util.ros.stop_signals, standard library only) before that import, so the
signal is a clean stop (exit 0, no traceback) instead of a KeyboardInterrupt traceback.
"""

from quad_msgs_util.ros.stop_signals import install_early_stop_signals


def plant_node() -> int:
    """``ros2 run quad_plant plant_node``."""
    install_early_stop_signals()
    from quad_plant.plant_node import main
    return main()


def lockstep_coordinator() -> int:
    """``ros2 run quad_plant lockstep_coordinator``."""
    install_early_stop_signals()
    from quad_plant.lockstep_coordinator import main
    return main()
