<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quad_control</name>
  <version>0.1.0</version>
  <description>Attitude control: the Lyapunov and fuzzy-Lyapunov laws of the paper, PID, LQR and geometric laws, the Mamdani fuzzy engine, mixer, references and setpoint interfaces, the controller node; the batched controller, in-process and scenario runs, tuning and Monte Carlo studies, replay, and the setpoint, trajectory, run_scenario, certify and fuzzy_convert tools.</description>
  <maintainer email="quad-attitude-maintainers@users.noreply.github.com">Quad Attitude Maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>
  <!-- only quad_control.simulation (in-process runs, scenarios) and the run_scenario and certify
       CLIs import quad_plant; the controller core and controller_node do not. -->
  <exec_depend>quad_plant</exec_depend>
  <depend>quad_msgs_util</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- launch/attitude_sim.launch.py (ros2 launch); not on PyPI, so not in this venv -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
