from setuptools import find_packages, setup

package_name = 'holefill'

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
    description='holefill umbrella: the holefill CLI, cloud file I/O, PointCloud2 conversion, QoS profiles, parameter tables and the ROS test harness shared by every node.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'holefill = holefill.cli:main',
            'cloud_publisher = holefill.cloud_publisher:main',
        ],
    },
)
