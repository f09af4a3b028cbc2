from setuptools import find_packages, setup

package_name = 'gtsp_solver'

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
    description='Generalized travelling salesman solver (GTSP-LIB reader/writer, a memetic/ALNS heuristic with numba hot loops) that orders one viewpoint per cluster.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'gtsp_solver_node = gtsp_solver.node:main',
        ],
        'holefill.commands': [
            'solve = gtsp_solver.cli:SolveCommand',
            'gtsp = gtsp_solver.cli:GtspCommand',
        ],
    },
)
