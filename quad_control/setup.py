"""Packaging for quad_control (ament_python)."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'quad_control'


def share_files(*patterns):
    """
    Map files matching the globs to share/<pkg>/<their directory>.

    Paths are relative to this file's directory (setup.py runs from there). Evaluated at
    build time, so files added later under config/ or launch/ are picked up by the next
    colcon build; subdirectories are kept (config/fuzzy/x.yaml -> share/<pkg>/config/fuzzy).
    """
    by_dir = {}
    for pattern in patterns:
        for path in sorted(glob(pattern, recursive=True)):
            if os.path.isfile(path):
                by_dir.setdefault(os.path.dirname(path), []).append(path)
    return [(os.path.join('share', package_name, d), files)
            for d, files in sorted(by_dir.items())]


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages',
            ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + share_files('config/**/*.yaml', 'launch/**/*.py'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Quad Attitude Maintainers',
    maintainer_email='maintainers@quad-attitude.dev',
    description='Quadrotor attitude control: Lyapunov and fuzzy-Lyapunov laws',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'controller_node = quad_control.controller_node:main',
            'attitude_sim = quad_control.attitude_sim:main',
            'setpoint = quad_control.setpoint_cli:main',
            'trajectory = quad_control.trajectory_cli:main',
            'run_scenario = quad_control.run_scenario_cli:main',
        ],
    },
)
