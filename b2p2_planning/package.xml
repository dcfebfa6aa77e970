<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>b2p2_planning</name>
  <version>0.1.0</version>
  <description>Constrained joint-space planner service for n-stage VGSTVs (interval analysis, box graph).</description>
  <maintainer email="dev@b2p2.invalid">B2P2 developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>b2p2_msgs</exec_depend>
  <exec_depend>b2p2_core</exec_depend>
  <exec_depend>b2p2_control</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
