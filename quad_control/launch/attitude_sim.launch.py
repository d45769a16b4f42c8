"""
Plant + attitude controller, optionally in a namespace (needs a full ROS 2 install).

ros2 launch quad_control attitude_sim.launch.py controller:=fuzzy namespace:=uav1
ros2 launch quad_control attitude_sim.launch.py composed:=true   # both nodes in one process

``composed:=true`` starts the ``attitude_sim`` executable (the same two nodes, ``plant`` and
``controller``, in one process: lower command latency); otherwise ``plant_node`` and
``controller_node`` run as two processes. When a node exits (a bad parameter, say), the
launch shuts the others down instead of leaving a plant in failsafe.
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.conditions import IfCondition, UnlessCondition
from launch.logging import launch_config
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from quad_control.launch_overrides import attitude_sim_overrides, write_overrides


def _composed(context: LaunchContext, plant_params: PathJoinSubstitution,
              controller_params: PathJoinSubstitution) -> list:
    """
    Return the attitude_sim process, its per-node overrides in a params file.

    The file (quad_control.launch_overrides) goes into this launch's log directory, one per
    namespace: nothing is left in /tmp.
    """
    value = context.perform_substitution
    overrides = attitude_sim_overrides(
        time_mode=value(LaunchConfiguration('time_mode')),
        controller=value(LaunchConfiguration('controller')),
        use_sim_time=value(LaunchConfiguration('use_sim_time')) == 'true')
    path = write_overrides(launch_config.log_dir, value(LaunchConfiguration('namespace')),
                           overrides)
    return [Node(package='quad_control', executable='attitude_sim',
                 namespace=LaunchConfiguration('namespace'), on_exit=Shutdown(),
                 parameters=[plant_params, controller_params, path])]


def generate_launch_description() -> LaunchDescription:
    """Describe the two nodes (two processes, or one when composed) and their parameters."""
    namespace = LaunchConfiguration('namespace')
    composed = LaunchConfiguration('composed')
    plant_params = PathJoinSubstitution([FindPackageShare('quad_plant'), 'config',
                                         'plant.yaml'])
    controller_params = PathJoinSubstitution([FindPackageShare('quad_control'), 'config',
                                              'controller.yaml'])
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
        Node(package='quad_plant', executable='plant_node', name='plant',
             namespace=namespace, condition=UnlessCondition(composed), on_exit=Shutdown(),
             parameters=[plant_params, {'time_mode': LaunchConfiguration('time_mode')}]),
        Node(package='quad_control', executable='controller_node', name='controller',
             namespace=namespace, condition=UnlessCondition(composed), on_exit=Shutdown(),
             parameters=[controller_params,
                         {'controller': LaunchConfiguration('controller'),
                          'use_sim_time': LaunchConfiguration('use_sim_time')}]),
        OpaqueFunction(function=_composed, args=[plant_params, controller_params],
                       condition=IfCondition(composed)),
    ])
