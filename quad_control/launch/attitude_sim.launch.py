"""
Plant + attitude controller, optionally in a namespace (needs a full ROS 2 install).

ros2 launch quad_control attitude_sim.launch.py controller:=fuzzy namespace:=uav1
ros2 launch quad_control attitude_sim.launch.py composed:=true   # both nodes in one process

``composed:=true`` starts the ``attitude_sim`` executable (the same two nodes, ``plant`` and
``controller``, in one process: lower command latency); otherwise ``plant_node`` and
``controller_node`` run as two processes. When a node exits (a bad parameter, say), the
launch shuts the others down instead of leaving a plant in failsafe.

``params_file:=my.yaml`` replaces the package config files (plant.yaml and controller.yaml;
one file for both nodes, keyed ``/**``, ``plant`` / ``controller`` or with the namespace).
Later wins: those files, then this launch's arguments, then the parameters an including
launch set with ``SetParameter`` / ``SetParametersFromFile``
(quad_control.simulation.launch_overrides).
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.logging import launch_config
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from quad_control.simulation.launch_overrides import (attitude_sim_overrides, includer_parameters,
                                                      parameter_files, write_overrides)


def _package_defaults() -> tuple:
    """Return the installed plant.yaml and controller.yaml (substitutions)."""
    return (PathJoinSubstitution([FindPackageShare('quad_plant'), 'config', 'plant.yaml']),
            PathJoinSubstitution([FindPackageShare('quad_control'), 'config',
                                  'controller.yaml']))


def _nodes(context: LaunchContext) -> list:
    """
    Return the node actions, their parameters ordered so that an includer's settings win.

    Runs at launch time: the including launch's global parameters are known only then
    (``context.launch_configurations['global_params']``).
    """
    value = context.perform_substitution
    params_file = value(LaunchConfiguration('params_file'))
    includer = includer_parameters(context.launch_configurations.get('global_params', []))
    namespace = LaunchConfiguration('namespace')
    plant_defaults, controller_defaults = _package_defaults()
    if value(LaunchConfiguration('composed')) == 'true':
        overrides = attitude_sim_overrides(
            time_mode=value(LaunchConfiguration('time_mode')),
            controller=value(LaunchConfiguration('controller')),
            use_sim_time=value(LaunchConfiguration('use_sim_time')) == 'true')
        # In the launch's log directory, one file per namespace: nothing is left in /tmp.
        path = write_overrides(launch_config.log_dir, value(namespace), overrides)
        files = parameter_files(params_file, [plant_defaults, controller_defaults])
        return [Node(package='quad_control', executable='attitude_sim', namespace=namespace,
                     on_exit=Shutdown(), parameters=[*files, path, *includer])]
    return [
        Node(package='quad_plant', executable='plant_node', name='plant',
             namespace=namespace, on_exit=Shutdown(),
             parameters=[*parameter_files(params_file, [plant_defaults]),
                         {'time_mode': LaunchConfiguration('time_mode')}, *includer]),
        Node(package='quad_control', executable='controller_node', name='controller',
             namespace=namespace, on_exit=Shutdown(),
             parameters=[*parameter_files(params_file, [controller_defaults]),
                         {'controller': LaunchConfiguration('controller'),
                          'use_sim_time': LaunchConfiguration('use_sim_time')}, *includer]),
    ]


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; the nodes (two processes, or one when composed) at launch time."""
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='vehicle namespace'),
        DeclareLaunchArgument('controller', default_value='lyapunov',
                              description='lyapunov or fuzzy'),
        DeclareLaunchArgument('time_mode', default_value='realtime',
                              description='realtime or lockstep'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='controller: true with time_mode:=lockstep'),
        DeclareLaunchArgument('composed', default_value='false',
                              description='true: both nodes in one attitude_sim process'),
        DeclareLaunchArgument('params_file', default_value='',
                              description='parameters file for both nodes, instead of the '
                                          "package's plant.yaml and controller.yaml"),
        OpaqueFunction(function=_nodes),
    ])
