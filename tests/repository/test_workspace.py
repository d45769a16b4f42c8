"""
Workspace scaffold and package metadata.

Colcon package types, install layout, ament index, DDS isolation; and each package's metadata
as a ROS developer expects it (package.xml format 3, its dependencies, LICENSE, maintainer,
CHANGELOG.rst).

What is validated of package.xml: catkin_pkg's own parse and validate (what colcon and bloom
run: required tags, names, version form, maintainer e-mails, known dependency tags), plus a
structural check of what the format 3 XSD (package_format3.xsd, not shipped by any wheel here,
so not run) prescribes: the root, its format attribute, the xml-model line, the order of the
top-level elements and their attributes. Not checked: what only the XSD would catch beyond
that (e.g. attribute value patterns of version_* constraints).
"""

import ast
import glob
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import conftest
from conftest import install_exe, PACKAGES, REPO_ROOT
import pytest

EXECUTABLES = {
    'quad_plant': ['plant_node', 'lockstep_coordinator'],
    'quad_control': ['controller_node', 'attitude_sim', 'setpoint', 'trajectory',
                     'run_scenario', 'certify', 'fuzzy_convert'],
    'quad_msgs_util': ['record', 'analyze'],
}


def test_domain_ids_are_distinct_and_in_range():
    ids = [conftest._next_domain_id() for _ in range(100)]
    assert len(set(ids)) == 100
    assert all(1 <= i <= 101 for i in ids)
    assert int(os.environ['ROS_DOMAIN_ID']) not in ids


def test_ros_env_isolates(ros_env):
    assert ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert ros_env['ROS_DOMAIN_ID'] != os.environ['ROS_DOMAIN_ID']
    assert 1 <= int(ros_env['ROS_DOMAIN_ID']) <= 101
    assert os.path.join(REPO_ROOT, 'install', 'quad_plant') in \
        ros_env['AMENT_PREFIX_PATH'].split(os.pathsep)


@pytest.mark.integration
def test_colcon_identifies_ament_python_packages():
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    out = subprocess.run(
        [colcon, 'list', '--base-paths'] + list(PACKAGES), cwd=REPO_ROOT,
        capture_output=True, text=True, check=True, timeout=60).stdout
    types = {line.split()[0]: line.split()[-1] for line in out.splitlines() if line}
    assert types == dict.fromkeys(PACKAGES, '(ros.ament_python)')


@pytest.mark.integration
@pytest.mark.parametrize('pkg', PACKAGES)
def test_executables_installed(pkg):
    for exe in EXECUTABLES[pkg]:
        assert os.access(install_exe(pkg, exe), os.X_OK)


@pytest.mark.integration
def test_share_files_installed(ros_env):
    script = (
        'import json, sys\n'
        'from ament_index_python.packages import get_package_share_directory as g\n'
        'print(json.dumps({p: g(p) for p in sys.argv[1:]}))\n')
    out = subprocess.run(
        [sys.executable, '-c', script] + list(PACKAGES), env=ros_env,
        capture_output=True, text=True, check=True, timeout=60).stdout
    shares = json.loads(out)
    for pkg in PACKAGES:
        share = shares[pkg]
        assert os.path.isfile(os.path.join(share, 'package.xml'))
        src = os.path.join(REPO_ROOT, pkg)
        wanted = ['LICENSE', 'CHANGELOG.rst']
        # Every data directory of the package (config/, launch/, layouts/, ...): all but the
        # Python package itself, resource/ (the ament index marker), test/ and hidden ones
        # (.pytest_cache of a pytest run in the package).
        data_dirs = [d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d))
                     and d not in (pkg, 'resource', 'test', '__pycache__')
                     and not d.startswith('.')]
        for directory in data_dirs:
            wanted += [os.path.relpath(path, src) for path in
                       glob.glob(os.path.join(src, directory, '**', '*'), recursive=True)
                       if os.path.isfile(path) and '__pycache__' not in path]
        for rel in wanted:
            assert os.path.isfile(os.path.join(share, rel)), (
                '%s of %s not installed: a data_files line missing in its setup.py, or run '
                '`make setup` to rebuild' % (rel, pkg))
        assert 'config' in data_dirs, data_dirs
    sources = glob.glob(os.path.join(REPO_ROOT, 'scenarios', '*.yaml'))
    scenarios = sorted(os.path.basename(path) for path in sources)
    installed = os.path.join(shares['quad_control'], 'scenarios')
    assert scenarios and all(os.path.isfile(os.path.join(installed, name)) for name in scenarios)


def test_paper_scenarios_do_not_depend_on_the_working_directory(ros_env, tmp_path):
    # `run_scenario --paper` in an empty directory finds and loads the installed scenarios,
    # with the rule base they name (a name, resolved in the installed config/).
    script = (
        'from quad_control.cli.run_scenario import parse_arguments, scenario_paths\n'
        'from quad_control.simulation.scenario import load_scenario\n'
        'for path in scenario_paths(parse_arguments(["--all"])):\n'
        '    print(path, load_scenario(path).fuzzy_file)\n')
    out = subprocess.run([sys.executable, '-c', script], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == len(glob.glob(os.path.join(REPO_ROOT, 'scenarios', '*.yaml')))
    assert all('/share/quad_control/scenarios/' in line for line in lines), lines
    from_rest = [line for line in lines if 'from_rest.yaml' in line.split()[0]]
    assert from_rest and all(line.split()[1].endswith('fuzzy_lyapunov_from_rest.yaml')
                             and os.path.isfile(line.split()[1]) for line in from_rest)


_SUB = """
import sys
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('scaffold_sub')
got = []
node.create_subscription(String, 'scaffold_probe', lambda m: got.append(m.data), 10)
end = node.get_clock().now().nanoseconds + int(float(sys.argv[1]) * 1e9)
while not got and node.get_clock().now().nanoseconds < end:
    rclpy.spin_once(node, timeout_sec=0.1)
print(got[0] if got else 'NOTHING', flush=True)
"""

_PUB = """
import time
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('scaffold_pub')
pub = node.create_publisher(String, 'scaffold_probe', 10)
for _ in range(200):
    pub.publish(String(data='hello'))
    time.sleep(0.05)
"""


@pytest.mark.integration
def test_dds_pubsub_within_domain_only(ros_env, ros_domain_id):
    other_env = dict(ros_env)
    other_env['ROS_DOMAIN_ID'] = str(conftest._next_domain_id())
    same = subprocess.Popen([sys.executable, '-c', _SUB, '8'], env=ros_env,
                            stdout=subprocess.PIPE, text=True)
    other = subprocess.Popen([sys.executable, '-c', _SUB, '4'], env=other_env,
                             stdout=subprocess.PIPE, text=True)
    pub = subprocess.Popen([sys.executable, '-c', _PUB], env=ros_env)
    try:
        assert same.communicate(timeout=30)[0].strip() == 'hello'
        assert other.communicate(timeout=30)[0].strip() == 'NOTHING'
    finally:
        for proc in (pub, same, other):
            proc.kill()
            proc.wait()


# -- package metadata --------------------------------------------------------------------------
#: Top-level elements of package.xml in the order package_format3.xsd gives them, with the
#: attributes it allows; every dependency tag may appear any number of times between author
#: and export.
_DEPENDENCY_TAGS = ('build_depend', 'build_export_depend', 'buildtool_depend',
                    'buildtool_export_depend', 'exec_depend', 'depend', 'doc_depend',
                    'test_depend', 'conflict', 'replace', 'group_depend', 'member_of_group')
_DEPENDENCY_ATTRIBUTES = {'version_lt', 'version_lte', 'version_eq', 'version_gte',
                          'version_gt', 'condition'}
_FORMAT3_ORDER = [('name', set()), ('version', {'compatibility'}), ('description', set()),
                  ('maintainer', {'email'}), ('license', {'file'}), ('url', {'type'}),
                  ('author', {'email'})] + \
    [(tag, _DEPENDENCY_ATTRIBUTES) for tag in _DEPENDENCY_TAGS] + [('export', set())]
_REQUIRED = ('name', 'version', 'description', 'maintainer', 'license')

#: Imported modules that are Python (not ROS) packages, and their rosdep keys; None: from
#: PyPI only (requirements/runtime.txt), no rosdep key to declare.
_PYTHON_KEYS = {'yaml': 'python3-yaml', 'numpy': 'python3-numpy', 'scipy': 'python3-scipy',
                'matplotlib': 'python3-matplotlib', 'ruamel': 'python3-ruamel.yaml',
                'rosbags': None, 'mcap': None, 'zstandard': None, 'lz4': None,
                'distributed': None}  # distributed: the optional Dask extra (studies)
#: ROS packages that this workspace's venv does not install (not on PyPI), so the ament
#: index cannot tell that they are ROS packages.
_ROS_NOT_INSTALLED = ('launch', 'launch_ros', 'ros2cli', 'rosbag2_py', 'tf2_msgs')


def _package_xml(pkg):
    return os.path.join(REPO_ROOT, pkg, 'package.xml')


def _ament_packages():
    names = set()
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        index = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages')
        if os.path.isdir(index):
            names.update(os.listdir(index))
    return names


def _imports(pkg):
    """Top-level module names imported anywhere in the package's modules and launch files."""
    found = {}
    files = glob.glob(os.path.join(REPO_ROOT, pkg, pkg, '**', '*.py'), recursive=True)
    files += glob.glob(os.path.join(REPO_ROOT, pkg, 'launch', '*.py'))
    for path in files:
        with open(path, encoding='utf-8') as stream:
            tree = ast.parse(stream.read(), path)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split('.')[0], os.path.relpath(path, REPO_ROOT))
    return found


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_is_valid_format_3(pkg):
    from catkin_pkg.package import parse_package
    warnings = []
    package = parse_package(_package_xml(pkg), warnings=warnings)  # validates, raises
    assert package.package_format == 3 and package.name == pkg
    assert warnings == [], warnings
    with open(_package_xml(pkg), encoding='utf-8') as stream:
        text = stream.read()
    assert re.search(r'<\?xml-model href="http://download\.ros\.org/schema/package_format3\.xsd" '
                     r'schematypens="http://www\.w3\.org/2001/XMLSchema"\?>', text)
    root = ElementTree.fromstring(text)
    assert root.tag == 'package' and root.attrib == {'format': '3'}
    order = [tag for tag, _ in _FORMAT3_ORDER]
    allowed = dict(_FORMAT3_ORDER)
    rank = {tag: (i if tag not in _DEPENDENCY_TAGS else order.index(_DEPENDENCY_TAGS[0]))
            for i, tag in enumerate(order)}
    seen = [child.tag for child in root]
    assert set(seen) <= set(order), f'unknown elements {set(seen) - set(order)}'
    ranks = [rank[tag] for tag in seen]
    assert ranks == sorted(ranks), f'{pkg}/package.xml: elements out of the XSD order: {seen}'
    for tag in _REQUIRED:
        assert tag in seen, f'{pkg}/package.xml: no <{tag}>'
    for tag in ('name', 'version', 'description'):
        assert seen.count(tag) == 1, f'{pkg}/package.xml: <{tag}> more than once'
    for child in root:
        assert set(child.attrib) <= allowed[child.tag], (child.tag, child.attrib)
    assert re.fullmatch(r'\d+\.\d+\.\d+', root.findtext('version'))


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_declares_what_the_package_imports(pkg):
    """Every ROS package (and Python package with a rosdep key) imported is an exec/depend."""
    from catkin_pkg.package import parse_package
    package = parse_package(_package_xml(pkg))
    declared = {d.name for d in package.exec_depends}  # <depend> counts as exec_depend too
    ros_packages = _ament_packages() | set(_ROS_NOT_INSTALLED)
    missing, unknown = [], []
    for module, where in sorted(_imports(pkg).items()):
        if module == pkg or module in sys.stdlib_module_names or module == '__future__':
            continue
        if module in _PYTHON_KEYS:
            key = _PYTHON_KEYS[module]
        elif module in ros_packages:
            key = module
        else:
            unknown.append(f'{module} ({where})')
            continue
        if key is not None and key not in declared:
            missing.append(f'{key} (import {module} in {where})')
    assert not unknown, (f'{pkg} imports {", ".join(unknown)}: neither a ROS package nor in '
                         '_PYTHON_KEYS of tests/repository/test_workspace.py (add it with its '
                         'rosdep key, '
                         'or None when it comes from PyPI only)')
    assert not missing, f'{pkg}/package.xml lacks <exec_depend> on: {", ".join(missing)}'


def test_license_is_the_apache_2_text_at_the_root_and_in_every_package():
    with open(os.path.join(REPO_ROOT, 'LICENSE'), encoding='utf-8') as stream:
        text = stream.read()
    assert 'Apache License\n                           Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text and len(text.splitlines()) == 202
    for pkg in PACKAGES:
        # Each package is released on its own (bloom), so it carries its own copy.
        with open(os.path.join(REPO_ROOT, pkg, 'LICENSE'), encoding='utf-8') as stream:
            assert stream.read() == text, f'{pkg}/LICENSE differs from LICENSE'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_metadata_agrees_between_package_xml_and_setup_py(pkg):
    from catkin_pkg.package import parse_package
    package = parse_package(_package_xml(pkg))
    assert [(str(lic), lic.file) for lic in package.licenses] == [('Apache-2.0', 'LICENSE')]
    (maintainer,) = package.maintainers
    assert not maintainer.email.endswith('quad-attitude.dev'), 'the old placeholder'
    with open(os.path.join(REPO_ROOT, pkg, 'setup.py'), encoding='utf-8') as stream:
        setup_py = stream.read()
    assert f"maintainer='{maintainer.name}'" in setup_py
    assert f"maintainer_email='{maintainer.email}'" in setup_py
    assert f"version='{package.version}'" in setup_py
    assert "license='Apache-2.0'" in setup_py
    assert 'def share_files' not in setup_py, 'the copied data-files helper is back'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_changelog_is_in_the_ros_format(pkg):
    """CHANGELOG.rst as catkin_generate_changelog writes it; newest release = package.xml's."""
    from catkin_pkg.changelog import get_changelog_from_path
    from catkin_pkg.package import parse_package
    path = os.path.join(REPO_ROOT, pkg, 'CHANGELOG.rst')
    with open(path, encoding='utf-8') as stream:
        lines = stream.read().splitlines()
    title = f'Changelog for package {pkg}'
    assert lines[:3] == ['^' * len(title), title, '^' * len(title)]
    changelog = get_changelog_from_path(path, pkg)
    versions = [version for version, _date, _content in changelog.foreach_version()]
    assert versions, f'{path}: no "X.Y.Z (YYYY-MM-DD)" section'
    assert versions[0] == parse_package(_package_xml(pkg)).version
