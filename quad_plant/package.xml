<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quad_plant</name>
  <version>0.1.0</version>
  <description>Quadrotor plant: rigid-body dynamics (quaternion or Euler attitude), RK4, the Simulation loop, supervision, realism models (IMU, battery, faults, wind), the batched plant, TF and robot model, lockstep coordination; plant_node and lockstep_coordinator. The vehicle model it shares with the controller is in quad_msgs_util.</description>
  <maintainer email="quad-attitude-maintainers@users.noreply.github.com">Quad Attitude Maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>
  <exec_depend>quad_msgs_util</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
