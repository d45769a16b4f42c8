"""
A stack built on ours: plant (free flight), controller and the position-controller example.

ros2 launch quad_control position_example.launch.py
ros2 launch quad_control position_example.launch.py time_mode:=lockstep namespace:=uav1 \
    waypoints:='[0.0, 0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 1.57]'

Three processes in one namespace: ``plant_node`` in free flight, ``controller_node`` (law
``controller``, pid by default: the fastest attitude loop of ours, and the outer loop's gains
are tuned for it) and ``example_position_controller``, which reads ``odom`` and sends only
``attitude_setpoint_quaternion`` and ``thrust_setpoint``. ``waypoints`` is one flat list
x, y, z [m] (world ENU), yaw [rad] per waypoint. ``time_mode:=lockstep`` runs faster than real
time and gives the controller and the example ``use_sim_time``. When a node exits, the launch
shuts the others down. Parameters: the package files (plant.yaml, controller.yaml), then this
launch's own, then what an including launch sets (quad_control.simulation.launch_overrides),
as attitude_sim.launch.py. tests/integration/test_position_example.py starts the same three
processes directly (tests cannot use launch).
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from quad_control.examples.position_law import waypoints_from_flat
from quad_control.simulation.launch_overrides import includer_parameters
import yaml

#: Three waypoints: up to 1 m and 1 m east, 1 m north and up to 1.5 m turning, back home.
DEFAULT_WAYPOINTS = '[1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.5, 0.5, 0.0, 0.0, 1.0, 0.0]'
TIME_MODES = ('realtime', 'lockstep')


def launch_waypoints(text: str) -> list:
    """Return the ``waypoints`` argument as floats; a one-line ValueError when it is invalid."""
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError:
        values = None
    if not isinstance(values, list) or any(isinstance(v, bool) for v in values):
        raise ValueError(f'launch argument waypoints = {text[:60]!r}: must be a list '
                         '[x, y, z, yaw, ...] of numbers')
    try:
        waypoints_from_flat(values, 'launch argument waypoints')
    except (TypeError, ValueError) as error:
        raise ValueError(str(error)) from None
    return [float(v) for v in values]


def _nodes(context: LaunchContext) -> list:
    """Return the three node actions (at launch time: the includer's parameters win)."""
    value = context.perform_substitution
    time_mode = value(LaunchConfiguration('time_mode'))
    if time_mode not in TIME_MODES:
        raise ValueError(f'launch argument time_mode = {time_mode[:40]!r}: must be one of '
                         f'{", ".join(TIME_MODES)}')
    waypoints = launch_waypoints(value(LaunchConfiguration('waypoints')))
    sim_time = time_mode == 'lockstep'
    includer = includer_parameters(context.launch_configurations.get('global_params', []))
    namespace = LaunchConfiguration('namespace')
    plant_defaults = PathJoinSubstitution([FindPackageShare('quad_plant'), 'config',
                                           'plant.yaml'])
    controller_defaults = PathJoinSubstitution([FindPackageShare('quad_control'), 'config',
                                                'controller.yaml'])
    return [
        Node(package='quad_plant', executable='plant_node', name='plant', namespace=namespace,
             on_exit=Shutdown(), parameters=[
                 plant_defaults, {'mode': 'free_flight', 'time_mode': time_mode}, *includer]),
        Node(package='quad_control', executable='controller_node', name='controller',
             namespace=namespace, on_exit=Shutdown(), parameters=[
                 controller_defaults, {'controller': LaunchConfiguration('controller'),
                                       'use_sim_time': sim_time}, *includer]),
        Node(package='quad_control', executable='example_position_controller',
             name='position_controller', namespace=namespace, on_exit=Shutdown(),
             parameters=[{'waypoints': waypoints, 'use_sim_time': sim_time}, *includer]),
    ]


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; the nodes at launch time."""
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='vehicle namespace'),
        DeclareLaunchArgument('time_mode', default_value='realtime',
                              description='realtime or lockstep (controller and example then '
                                          'use_sim_time)'),
        DeclareLaunchArgument('controller', default_value='pid',
                              description='attitude law; the example is tuned for pid (the '
                                          'slower laws need lower outer-loop gains)'),
        DeclareLaunchArgument('waypoints', default_value=DEFAULT_WAYPOINTS,
                              description='x, y, z [m] (ENU), yaw [rad] per waypoint, flat'),
        OpaqueFunction(function=_nodes),
    ])
