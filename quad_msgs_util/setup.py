"""Packaging for quad_msgs_util (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'quad_msgs_util'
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
        (share + '/config',
            glob('config/*.yaml') + glob('config/*.xml') + glob('config/*.json')),
        (share + '/layouts', glob('layouts/*.json') + glob('layouts/*.xml')),  # README: Bags
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Quad Attitude Maintainers',
    maintainer_email='quad-attitude-maintainers@users.noreply.github.com',
    description='Shared vehicle model, interface tables, ROS runtime, bags and analysis',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'record = quad_msgs_util.cli.record:main',
            'analyze = quad_msgs_util.cli.analyze:main',
        ],
    },
)
