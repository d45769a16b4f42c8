"""
N vehicles in one lockstep, on one /clock (needs a full ROS 2 install).

ros2 launch quad_control multi_vehicle_lockstep.launch.py vehicles:=4
ros2 launch quad_control multi_vehicle_lockstep.launch.py vehicles:=3 prefix:=uav controller:=fuzzy

Starts, per vehicle ``<prefix><i>`` (i = 0 .. vehicles-1, each in its own namespace), a lockstep
``plant_node`` whose own ``/clock`` is remapped to ``plant_clock`` and which waits for two imu
subscribers (``min_subscribers: 2``), and a ``controller_node`` (use_sim_time) whose
``motor_command`` is remapped to ``pending_motor_command``; and one ``lockstep_coordinator``
(quad_plant.lockstep_coordinator) that steps every vehicle when all of them have answered and
publishes the one ``/clock``. tests/integration/test_multi_vehicle_lockstep.py starts the same
processes with the same remappings directly (tests cannot use launch).

``max_sim_time:=5.0`` stops every plant at 5 s of simulated time (0: run on; the coordinator
is told too, so that it reports no stall once they have stopped). When the
coordinator exits, the launch shuts everything down; a vehicle's plant or controller that
exits leaves the lockstep and the others go on. Parameters: the package files (plant.yaml,
controller.yaml) or ``params_file:=`` instead of them, then this launch's own, then what an
including launch sets (quad_control.simulation.launch_overrides), as attitude_sim.launch.py.
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from quad_control.simulation.launch_overrides import includer_parameters, parameter_files

#: Most vehicles one launch starts (the coordinator takes up to 256).
MAX_VEHICLES = 64


def vehicle_names(count: str, prefix: str) -> list:
    """Return the namespaces ``<prefix>0`` .. ``<prefix><count-1>``; ValueError when invalid."""
    if not count.strip().isdigit() or not 1 <= int(count) <= MAX_VEHICLES:
        raise ValueError(f'launch argument vehicles = {count[:40]!r}: must be a whole number '
                         f'of vehicles, 1 to {MAX_VEHICLES}')
    if not prefix or not (prefix[0].isalpha() or prefix[0] == '_') \
            or not all(c.isalnum() or c == '_' for c in prefix):
        raise ValueError(f'launch argument prefix = {prefix[:40]!r}: must be a namespace '
                         'token (a letter or _, then letters, digits, _)')
    return [f'{prefix}{index}' for index in range(int(count))]


def _nodes(context: LaunchContext) -> list:
    """Return the coordinator and every vehicle's plant and controller (at launch time)."""
    value = context.perform_substitution
    names = vehicle_names(value(LaunchConfiguration('vehicles')),
                          value(LaunchConfiguration('prefix')))
    params_file = value(LaunchConfiguration('params_file'))
    includer = includer_parameters(context.launch_configurations.get('global_params', []))
    plant_files = parameter_files(params_file, [PathJoinSubstitution(
        [FindPackageShare('quad_plant'), 'config', 'plant.yaml'])])
    controller_files = parameter_files(params_file, [PathJoinSubstitution(
        [FindPackageShare('quad_control'), 'config', 'controller.yaml'])])
    max_sim_time = float(value(LaunchConfiguration('max_sim_time')))
    nodes = [Node(package='quad_plant', executable='lockstep_coordinator',
                  name='lockstep_coordinator', on_exit=Shutdown(),
                  parameters=[{'vehicles': names, 'max_sim_time': max_sim_time},
                              *includer])]
    for name in names:
        nodes.append(Node(
            package='quad_plant', executable='plant_node', name='plant', namespace=name,
            remappings=[('/clock', 'plant_clock')],
            parameters=[*plant_files, {'time_mode': 'lockstep', 'min_subscribers': 2,
                                       'max_sim_time': max_sim_time}, *includer]))
        nodes.append(Node(
            package='quad_control', executable='controller_node', name='controller',
            namespace=name, remappings=[('motor_command', 'pending_motor_command')],
            parameters=[*controller_files, {'controller': LaunchConfiguration('controller'),
                                            'use_sim_time': True}, *includer]))
    return nodes


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; the nodes at launch time (their number is an argument)."""
    return LaunchDescription([
        DeclareLaunchArgument('vehicles', default_value='2',
                              description=f'number of vehicles (1 to {MAX_VEHICLES})'),
        DeclareLaunchArgument('prefix', default_value='v',
                              description='vehicle namespaces: <prefix>0, <prefix>1, ...'),
        DeclareLaunchArgument('controller', default_value='lyapunov',
                              description='control law of every vehicle'),
        DeclareLaunchArgument('max_sim_time', default_value='0.0',
                              description='stop the plants at this simulated time [s]; 0: '
                                          'run on'),
        DeclareLaunchArgument('params_file', default_value='',
                              description='parameters file for every plant and controller, '
                                          "instead of the package's plant.yaml and "
                                          'controller.yaml'),
        OpaqueFunction(function=_nodes),
    ])
