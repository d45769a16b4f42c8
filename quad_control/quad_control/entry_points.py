"""
Console-script entry points of quad_control's nodes: the stop-signal handler first, then imports.

As quad_plant.entry_points: the node runtime's handler (quad_msgs_util.ros.stop_signals) is in
before the seconds of imports, so a signal during them is a clean stop (exit 0, no traceback).
"""

from quad_msgs_util.ros.stop_signals import install_early_stop_signals


def controller_node() -> int:
    """``ros2 run quad_control controller_node``."""
    install_early_stop_signals()
    from quad_control.controller_node import main
    return main()


def attitude_sim() -> int:
    """``ros2 run quad_control attitude_sim``: plant and controller in one process."""
    install_early_stop_signals()
    from quad_control.simulation.attitude_sim import main
    return main()


def example_position_controller() -> int:
    """``ros2 run quad_control example_position_controller``."""
    install_early_stop_signals()
    from quad_control.examples.position_controller_node import main
    return main()
