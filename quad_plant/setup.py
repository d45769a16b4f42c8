"""Packaging for quad_plant (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'quad_plant'
share = 'share/' + package_name


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    # Installed data: one line per directory, globbed at build time (setup.py runs in
    # its package's directory). tests/repository/test_workspace.py fails when a file of a data
    # directory
    # (config/, launch/, ...) is not installed, e.g. one in a new subdirectory without a line.
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (share, ['package.xml', 'LICENSE', 'CHANGELOG.rst']),
        (share + '/config', glob('config/*.yaml')),
        (share + '/rviz', glob('rviz/*.rviz')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Quad Attitude Maintainers',
    maintainer_email='quad-attitude-maintainers@users.noreply.github.com',
    description='Quadrotor plant: rigid body, RK4, simulation loop, supervision, realism models',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'plant_node = quad_plant.entry_points:plant_node',
            'lockstep_coordinator = quad_plant.entry_points:lockstep_coordinator',
        ],
    },
)
