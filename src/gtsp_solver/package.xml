<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gtsp_solver</name>
  <version>0.1.0</version>
  <description>Generalized travelling salesman solver (GTSP-LIB reader/writer, a memetic/ALNS heuristic with numba hot loops) that orders one viewpoint per cluster.</description>
  <maintainer email="dev@holefill.org">holefill developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>holefill</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
