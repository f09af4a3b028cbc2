from setuptools import find_packages, setup

package_name = 'scan_area_planner'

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
    description='Scan area planning: per hole a RANSAC plane, bounding rectangle split to the sensor footprint, the region satisfying d_min, d_max and incidence, sampled into visible, reachable viewpoint clusters.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'scan_area_planner_node = scan_area_planner.node:main',
        ],
        'holefill.commands': [
            'plan = scan_area_planner.cli:PlanCommand',
        ],
    },
)
