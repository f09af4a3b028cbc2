from setuptools import find_packages, setup

package_name = 'uav_sim_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='holefill developers',
    maintainer_email='dev@holefill.org',
    description='Simulation and flight: procedural building scenes, the TLS survey simulator and ground truth, a PX4-style SITL with onboard LiDAR, collision-free trajectories, the MAVLink bridge, MCAP recording and hole-filling evaluation.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'uav_sitl = uav_sim_bridge.sitl.__main__:main',
            'mavlink_bridge_node = uav_sim_bridge.flight.bridge_node:main',
            'trajectory_node = uav_sim_bridge.flight.trajectory_node:main',
            'scan_recorder_node = uav_sim_bridge.flight.recorder_node:main',
        ],
        'holefill.commands': [
            'scene = uav_sim_bridge.scene.cli:SceneCommand',
            'fly = uav_sim_bridge.flight.cli:FlyCommand',
            'replay = uav_sim_bridge.flight.cli:ReplayCommand',
            'evaluate = uav_sim_bridge.evaluation.cli:EvaluateCommand',
            'demo = uav_sim_bridge.evaluation.demo:DemoCommand',
            'launch = uav_sim_bridge.evaluation.launcher:LaunchCommand',
        ],
    },
)
