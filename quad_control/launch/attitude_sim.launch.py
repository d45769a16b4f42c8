"""
Plant + attitude controller, optionally in a namespace (needs a full ROS 2 install).

ros2 launch quad_control attitude_sim.launch.py controller:=fuzzy namespace:=uav1
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    """Describe the two nodes and their parameter files."""
    namespace = LaunchConfiguration('namespace')
    controller = LaunchConfiguration('controller')
    time_mode = LaunchConfiguration('time_mode')
    use_sim_time = LaunchConfiguration('use_sim_time')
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
                              description='true with time_mode:=lockstep'),
        Node(package='quad_plant', executable='plant_node', name='plant',
             namespace=namespace,
             parameters=[plant_params, {'time_mode': time_mode}]),
        Node(package='quad_control', executable='controller_node', name='controller',
             namespace=namespace,
             parameters=[controller_params, {'controller': controller,
                                             'use_sim_time': use_sim_time}]),
    ])
