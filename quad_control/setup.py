"""Packaging for quad_control (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'quad_control'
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
        (share + '/launch', glob('launch/*.launch.py')),
        # The scenario files live at the repository's top level; installed so that
        # `run_scenario --paper` works from any directory.
        (share + '/scenarios', glob('../scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Quad Attitude Maintainers',
    maintainer_email='quad-attitude-maintainers@users.noreply.github.com',
    description='Quadrotor attitude control: five laws, controller node, studies and tools',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'controller_node = quad_control.entry_points:controller_node',
            'example_position_controller = quad_control.entry_points:example_position_controller',
            'attitude_sim = quad_control.entry_points:attitude_sim',
            'setpoint = quad_control.cli.setpoint:main',
            'trajectory = quad_control.cli.trajectory:main',
            'run_scenario = quad_control.cli.run_scenario:main',
            'certify = quad_control.cli.certify:main',
            'fuzzy_convert = quad_control.cli.fuzzy_convert:main',
            'tune = quad_control.cli.tune:main',
            'monte_carlo = quad_control.cli.monte_carlo:main',
            'replay = quad_control.cli.replay:main',
        ],
    },
)
