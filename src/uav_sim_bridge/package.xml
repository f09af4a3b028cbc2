<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_sim_bridge</name>
  <version>0.1.0</version>
  <description>Simulation and flight: procedural building scenes, the TLS survey simulator and ground truth, a PX4-style SITL with onboard LiDAR, collision-free trajectories, the MAVLink bridge, MCAP recording and hole-filling evaluation.</description>
  <maintainer email="dev@holefill.org">holefill developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>holefill</exec_depend>
  <exec_depend>hole_detector</exec_depend>
  <exec_depend>scan_area_planner</exec_depend>
  <exec_depend>gtsp_solver</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>
  <exec_depend>python3-plotly</exec_depend>
  <!-- From PyPI (no rosdep key), pinned in requirements.txt: open3d-cpu, toppra, pymavlink, rosbags, mcap, pycollada (ray casting, time parametrization, MAVLink, MCAP recording, COLLADA meshes). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
