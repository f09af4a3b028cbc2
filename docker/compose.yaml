# holefill against a headless PX4 SITL (Gazebo) container: the bridge listens on 14540.
services:
  px4:
    image: jonasvautherin/px4-gazebo-headless:latest
    command: ["-v", "iris", "holefill"]
    network_mode: host
  holefill:
    build: {context: .., dockerfile: docker/Dockerfile}
    network_mode: host
    depends_on: [px4]
    volumes: ["../data:/data:ro", "../out:/out"]
    command:
      - ros2
      - launch
      - /holefill/ros2_ws/launch/holefill.launch.py
      - cloud:=/data/cloud.ply
      - mesh:=/data/mesh.ply
      - connection:=udpin:0.0.0.0:14540
      - sitl:=false
      - record:=/out/flight
