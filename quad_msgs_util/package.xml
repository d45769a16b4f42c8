<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quad_msgs_util</name>
  <version>0.1.0</version>
  <description>What plant and controller share: the vehicle model (vehicle files, propeller and motor models), attitude math, the safe YAML reader, the interface and parameter tables; the ROS runtime (node start/stop, executor, CDR codec, QoS), the rosbag2 writer and recorder, bag analysis, and the record and analyze tools.</description>
  <maintainer email="quad-attitude-maintainers@users.noreply.github.com">Quad Attitude Maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- rosbags and mcap (Foxglove's MCAP library, writes the bags) have no rosdep key:
       both come from PyPI (requirements/runtime.txt, versions in constraints.txt) -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
