"""The holefill node graph for ``ros2 launch`` on a real ROS 2 Jazzy install.

    ros2 launch ros2_ws/launch/holefill.launch.py cloud:=/path/cloud.ply mesh:=/path/mesh.ply \
        [spawn:=X,Y,Z] [connection:=udpin:0.0.0.0:14540] [record:=/path/out.mcap] [sitl:=true]

Same nodes, node names and parameter file (ros2_ws/params/holefill.yaml) as ``holefill launch``.
"""

from __future__ import annotations

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

PARAMS = str(Path(__file__).resolve().parents[1] / "params" / "holefill.yaml")


def generate_launch_description() -> LaunchDescription:
    cloud = LaunchConfiguration("cloud")
    mesh = LaunchConfiguration("mesh")
    spawn = LaunchConfiguration("spawn")
    speed = LaunchConfiguration("speed_factor")
    connection = LaunchConfiguration("connection")
    record = LaunchConfiguration("record")
    params = LaunchConfiguration("params_file")
    spawn_list = PythonExpression(["[float(v) for v in '", spawn, "'.split(',')]"])
    return LaunchDescription(
        [
            DeclareLaunchArgument("cloud", description="survey point cloud (PLY, PCD, E57, LAS, XYZ, NPY)"),
            DeclareLaunchArgument("mesh", description="building mesh the SITL flies in"),
            DeclareLaunchArgument("spawn", default_value="0,0,0", description="take-off point X,Y,Z in map ENU"),
            DeclareLaunchArgument("speed_factor", default_value="1.0"),
            DeclareLaunchArgument("lidar_range_m", default_value="4.0", description="SITL LiDAR range"),
            DeclareLaunchArgument("connection", default_value="udpin:0.0.0.0:14540", description="MAVLink URL"),
            DeclareLaunchArgument("record", default_value="holefill_flight.mcap", description="recording folder"),
            DeclareLaunchArgument("sitl", default_value="true", description="start the PX4-style SITL"),
            DeclareLaunchArgument("params_file", default_value=PARAMS),
            Node(package="holefill", executable="cloud_publisher", name="cloud_publisher",
                 parameters=[params, {"cloud_file": cloud}], output="screen"),
            Node(package="hole_detector", executable="hole_detector_node", name="hole_detector",
                 parameters=[params], output="screen"),
            Node(package="scan_area_planner", executable="scan_area_planner_node", name="scan_area_planner",
                 parameters=[params], output="screen"),
            Node(package="gtsp_solver", executable="gtsp_solver_node", name="gtsp_solver",
                 parameters=[params, {"start": spawn_list}], output="screen"),
            Node(package="uav_sim_bridge", executable="trajectory_node", name="trajectory",
                 parameters=[params, {"start_m": spawn_list}], output="screen"),
            Node(package="uav_sim_bridge", executable="uav_sitl", name="uav_sitl",
                 arguments=["--mesh", mesh, "--spawn", spawn, "--speed-factor", speed,
                            "--lidar-range-m", LaunchConfiguration("lidar_range_m")],
                 parameters=[params], output="screen", condition=IfCondition(LaunchConfiguration("sitl"))),
            Node(package="uav_sim_bridge", executable="mavlink_bridge_node", name="mavlink_bridge",
                 parameters=[params, {"connection": connection, "origin_map_m": spawn_list}], output="screen"),
            Node(package="uav_sim_bridge", executable="scan_recorder_node", name="scan_recorder",
                 parameters=[params, {"output": record}], output="screen"),
        ]
    )
