# Parameters of the holefill node graph, one section per node name.
# Read by `ros2 launch holefill.launch.py` (ros2_ws/launch) and by `holefill launch` /
# `holefill demo` (uav_sim_bridge.evaluation.launcher), which start every node with
# `--ros-args -r __node:=<section> --params-file <this file>`, so both run the same graph.
# Per-run values (cloud file, mesh, spawn point, recording path, MAVLink URL) are given on the
# command line of either tool and override what is here.
cloud_publisher:
  ros__parameters:
    frame_id: map
hole_detector:
  ros__parameters: {}
scan_area_planner:
  ros__parameters:
    clearance_m: 0.5
    # Viewpoints within the simulated LiDAR's range (uav_sitl --lidar-range-m 4 in
    # `holefill demo`/`launch`): every rectangle point is at most d_max_m away.
    d_max_m: 3.0
    # A dozen candidates per cluster keep the trajectory node's all-pairs cost matrix small.
    max_samples_per_cluster: 12
gtsp_solver:
  ros__parameters: {}
trajectory:
  # Flight and planner share one clearance model (holefill.occupancy): the trajectory grid's
  # default clearance_m 0.5 equals scan_area_planner clearance_m, so every accepted viewpoint
  # lies in a free flight cell and the cost matrix holds the flown leg lengths.
  ros__parameters: {}
mavlink_bridge:
  ros__parameters:
    connection: "udpin:0.0.0.0:14540"
scan_recorder:
  ros__parameters: {}
uav_sitl:
  ros__parameters: {}
