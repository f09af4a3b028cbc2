from setuptools import find_packages, setup

package_name = 'hole_detector'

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
    description='Hole detection in unstructured point clouds (Bendels, Schnabel, Klein 2006): angle, half-disc and shape criteria, coherence filtering, minimum spanning graph and boundary loop extraction.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'hole_detector_node = hole_detector.node:main',
        ],
        'holefill.commands': [
            'detect = hole_detector.cli:DetectCommand',
        ],
    },
)
