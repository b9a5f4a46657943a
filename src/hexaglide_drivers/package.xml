<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexaglide_drivers</name>
  <version>0.1.0</version>
  <description>CANopen CiA 402 master for the six belt-drive servo drives of the Hexaglide, unit scaling, bus-load budget, the canopen_driver lifecycle node and the mock_drives plant.</description>
  <maintainer email="hexaglide@example.com">Hexaglide HIL team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hexaglide_kinematics</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>canopen-pip</exec_depend>
  <exec_depend>python3-can-remote-pip</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>canopen_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
