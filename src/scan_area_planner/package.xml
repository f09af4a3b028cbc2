<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scan_area_planner</name>
  <version>0.1.0</version>
  <description>Scan area planning: per hole a RANSAC plane, bounding rectangle split to the sensor footprint, the region satisfying d_min, d_max and incidence, sampled into visible, reachable viewpoint clusters.</description>
  <maintainer email="dev@holefill.org">holefill developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>holefill</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
