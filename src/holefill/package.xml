<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>holefill</name>
  <version>0.1.0</version>
  <description>holefill umbrella: the holefill CLI, cloud file I/O, PointCloud2 conversion, QoS profiles, parameter tables and the ROS test harness shared by every node.</description>
  <maintainer email="dev@holefill.org">holefill developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- From PyPI (no rosdep key), pinned in requirements.txt: pye57, laspy and lazrs (E57, LAS/LAZ reading). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
