"""Static checks of the ROS 2 packaging that can run without colcon (docs/architecture.md §2).

colcon build / colcon test only run on a ROS 2 Jazzy machine (or the Docker image); what can be
checked here is that package.xml, setup.py and setup.cfg agree with the tree.
"""

from __future__ import annotations

import ast
import configparser
import importlib.util
import xml.etree.ElementTree as ET
from glob import glob
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

REQUIRED_EXEC_DEPENDS = {
    'rclpy', 'tf2_ros_py', 'tf2_msgs', 'sensor_msgs', 'geometry_msgs', 'visualization_msgs',
    'diagnostic_msgs', 'std_srvs', 'launch', 'launch_ros', 'rviz2', 'rosbag2', 'python3-numpy',
    'python3-scipy', 'python3-serial', 'python3-matplotlib', 'python3-rosbags-pip',
}  # fmt: skip
REQUIRED_TEST_DEPENDS = {'ament_flake8', 'ament_pep257', 'python3-pytest', 'python3-hypothesis'}


def _setup_call() -> ast.Call:
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'setup':
            return node
    raise AssertionError('setup.py has no setup(...) call')


def _setup_keyword(name: str) -> ast.expr:
    for kw in _setup_call().keywords:
        if kw.arg == name:
            return kw.value
    raise AssertionError(f'setup.py: setup() has no {name}=')


def _console_scripts() -> dict[str, str]:
    entry_points = ast.literal_eval(_setup_keyword('entry_points'))
    scripts = {}
    for line in entry_points['console_scripts']:
        name, target = (part.strip() for part in line.split('='))
        scripts[name] = target
    return scripts


def _data_files() -> list[tuple[str, list[str]]]:
    """Evaluates the data_files expression with only `glob` and `package_name` available."""
    expr = ast.Expression(_setup_keyword('data_files'))
    code = compile(expr, 'setup.py', 'eval')
    old = Path.cwd()
    try:
        import os

        os.chdir(ROOT)
        return list(eval(code, {'glob': glob, 'package_name': 'arm_tracking'}))
    finally:
        os.chdir(old)


def test_package_xml_is_format_3_with_every_dependency() -> None:
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == 'arm_tracking'
    assert root.findtext('export/build_type') == 'ament_python'
    depends = {e.text for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    assert depends >= REQUIRED_EXEC_DEPENDS, REQUIRED_EXEC_DEPENDS - depends
    test_depends = {e.text for e in root.iter('test_depend')}
    assert test_depends >= REQUIRED_TEST_DEPENDS, REQUIRED_TEST_DEPENDS - test_depends


# Every module the tests import (or run, or import by name) -> its rosdep key; None: pip only,
# named in the README's ROS install steps.
TEST_MODULE_KEYS = {
    'diagnostic_msgs': 'diagnostic_msgs', 'geometry_msgs': 'geometry_msgs',
    'hypothesis': 'python3-hypothesis', 'modern_robotics': None, 'numpy': 'python3-numpy',
    'pytest': 'python3-pytest', 'rclpy': 'rclpy', 'rosbags': 'python3-rosbags-pip',
    'rosgraph_msgs': 'rosgraph_msgs', 'scipy': 'python3-scipy', 'sensor_msgs': 'sensor_msgs',
    'serial': 'python3-serial', 'std_srvs': 'std_srvs', 'tf2_msgs': 'tf2_msgs',
    'tf2_ros': 'tf2_ros_py', 'visualization_msgs': 'visualization_msgs', 'yaml': 'python3-yaml',
    'ament_flake8': 'ament_flake8', 'ament_pep257': 'ament_pep257', 'launch': 'launch',
    'launch_ros': 'launch_ros', 'ros2launch': 'ros2launch', 'ros2run': 'ros2run',
    'ros2param': 'ros2param', 'ros2service': 'ros2service', 'ros2node': 'ros2node',
    'ruff': 'python3-ruff-pip', 'mypy': 'python3-mypy',
    'colcon_core': 'python3-colcon-common-extensions',
}  # fmt: skip
# run as commands or imported by name rather than by an import statement
TEST_MODULES_BY_NAME = {
    'ament_flake8', 'ament_pep257', 'launch', 'launch_ros', 'ros2launch', 'ros2run', 'ros2param',
    'ros2service', 'ros2node', 'ruff', 'mypy', 'colcon_core', 'modern_robotics',
}  # fmt: skip


def _test_imports() -> dict[str, str]:
    """Top-level third-party modules imported in test/ -> a file that imports it."""
    import sys

    tests = ROOT / 'test'
    local = {p.stem for p in tests.rglob('*.py')} | {
        p.name for p in tests.rglob('*') if p.is_dir()
    }
    found: dict[str, str] = {}
    for path in sorted(tests.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in local | {'arm_tracking'}:
                    found.setdefault(top, path.name)
    return found


def test_every_test_dependency_is_declared() -> None:
    """What the tests need is in package.xml (rosdep installs it), or documented as pip only."""
    root = ET.parse(ROOT / 'package.xml').getroot()
    declared = {e.text for tag in ('depend', 'exec_depend', 'test_depend') for e in root.iter(tag)}
    needed = {**_test_imports(), **dict.fromkeys(TEST_MODULES_BY_NAME, 'run by name')}
    unknown = {m: f for m, f in needed.items() if m not in TEST_MODULE_KEYS}
    assert not unknown, f'tests import {unknown}: add them to TEST_MODULE_KEYS and package.xml'
    keys = {TEST_MODULE_KEYS[m] for m in needed}
    assert keys - {None} <= declared, sorted(keys - {None} - declared)
    readme = (ROOT / 'README.md').read_text()
    pip_only = [m for m in needed if TEST_MODULE_KEYS[m] is None and m not in readme]
    assert not pip_only, f'pip-only test dependencies {pip_only} are not in the README'


def test_package_versions_agree() -> None:
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert ast.literal_eval(_setup_keyword('version')) == root.findtext('version')


@pytest.mark.parametrize('name', sorted(_console_scripts()))
def test_console_script_target_exists(name: str) -> None:
    module_name, _, func = _console_scripts()[name].partition(':')
    spec = importlib.util.find_spec(module_name)
    assert spec is not None and spec.origin is not None, f'{name}: no module {module_name}'
    tree = ast.parse(Path(spec.origin).read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert func in functions, f'{name}: {module_name} defines no {func}()'


def test_every_node_has_an_executable() -> None:
    scripts = _console_scripts()
    for node in ('imu_driver', 'arm_kinematics', 'natnet_bridge', 'evaluator'):
        assert scripts.get(node) == f'arm_tracking.nodes.{node}:main'
    assert scripts['arm-tracking'] == 'arm_tracking.cli:run_program'


def test_data_files_install_marker_manifest_launch_and_config() -> None:
    data_files = _data_files()
    installed = dict(data_files)
    assert installed['share/ament_index/resource_index/packages'] == ['resource/arm_tracking']
    assert installed['share/arm_tracking'] == ['package.xml']
    for dest, files in data_files:
        for f in files:
            assert (ROOT / f).is_file(), f'data_files entry {f} (to {dest}) does not exist'
    for folder, pattern in (('launch', '*.launch.py'), ('config', '*.yaml')):
        on_disk = sorted(str(p.relative_to(ROOT)) for p in (ROOT / folder).glob(pattern))
        assert on_disk, f'no {folder}/{pattern} files'
        assert set(on_disk) <= set(installed[f'share/arm_tracking/{folder}'])


def test_setup_cfg_puts_scripts_where_ros2_run_looks() -> None:
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/arm_tracking'
    assert cfg['install']['install_scripts'] == '$base/lib/arm_tracking'


def test_src_layout_and_resource_marker() -> None:
    assert ast.literal_eval(_setup_keyword('package_dir')) == {'': 'src'}
    assert (ROOT / 'resource' / 'arm_tracking').is_file()
    assert (ROOT / 'src' / 'arm_tracking' / '__init__.py').is_file()


def test_pure_logic_never_imports_rclpy() -> None:
    """Everything outside nodes/ must import without ROS (docs/architecture.md §2)."""
    offenders = []
    src = ROOT / 'src' / 'arm_tracking'
    ros_modules = ('rclpy', 'tf2_ros', 'launch', 'launch_ros')
    for path in src.rglob('*.py'):
        rel = path.relative_to(src)
        if rel.parts[0] == 'nodes' or (rel.parts[0] == 'commands' and rel.name == 'demo.py'):
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                top = name.split('.')[0]
                if top in ros_modules or top.endswith('_msgs') or top == 'std_srvs':
                    offenders.append(f'{rel}: imports {name}')
    assert not offenders, offenders
