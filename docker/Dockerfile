# holefill on ROS 2 Jazzy: builds ros2_ws with colcon; runs the node graph against a PX4 SITL.
FROM ros:jazzy

ENV DEBIAN_FRONTEND=noninteractive PIP_BREAK_SYSTEM_PACKAGES=1
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-yaml python3-colcon-common-extensions \
        ros-jazzy-sensor-msgs ros-jazzy-nav-msgs ros-jazzy-geometry-msgs ros-jazzy-std-srvs \
        ros-jazzy-visualization-msgs ros-jazzy-rosbag2-storage-mcap libusb-1.0-0 \
        python3-matplotlib python3-numba python3-trimesh python3-plotly \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /holefill
# Python libraries that rosdep cannot provide (the ROS wheels of requirements.txt are not used
# here: the image has ROS itself).
RUN pip3 install --no-cache-dir open3d-cpu==0.20.0 numba==0.68.1 toppra==0.6.10 pyvrp==0.14.1 \
        rosbags==0.11.9 mcap==1.6.0 mcap-ros2-support pymavlink trimesh pycollada pye57 laspy lazrs \
        psutil

COPY src ros2_ws/src
COPY ros2_ws/launch ros2_ws/launch
COPY ros2_ws/params ros2_ws/params
RUN . /opt/ros/jazzy/setup.sh && cd ros2_ws && colcon build --symlink-install

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "/holefill/ros2_ws/launch/holefill.launch.py"]
