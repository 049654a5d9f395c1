"""
Every package the code imports is declared: in package.xml (rosdep) and in setup.py (pip).

A ROS package (rclpy, the messages, launch) is an ``exec_depend`` of package.xml under its
own name. Every other import is a distribution of setup.py's ``install_requires`` (or of
an extra); package.xml declares it with its rosdep key where rosdistro has one, and the
ones without are in the pip line of docs/ros-conventions.md and package.xml's comment.
"""

import ast
import functools
import importlib.metadata
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ('suspension_sim', 'suspension_control', 'suspension_msgs_py', 'launch')
OWN = {'suspension_sim', 'suspension_control', 'suspension_msgs_py'}
ROS = {'rclpy', 'launch', 'launch_ros'}
#: The rosdep keys rosdistro's rosdep/python.yaml has for these distributions (checked
#: there: zstandard, lz4, mcap, pymoo, dask, distributed, osqp and foxglove-sdk have none).
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'PyYAML': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'scipy': 'python3-scipy',
               'control': 'python-control-pip', 'slycot': 'python-slycot-pip'}


def imported_top_levels():
    names = set()
    for folder in SOURCES:
        for path in (ROOT / folder).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names.update(a.name.split('.')[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - OWN - {'__future__'}


def is_ros(name):
    return name in ROS or name.endswith(('_msgs', '_interfaces'))


def exec_depends():
    return [e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')]


def setup_requirements():
    """Return setup.py's install_requires and the extras' requirements, as written."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    [call] = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
              and getattr(n.func, 'id', '') == 'setup']
    given = {k.arg: ast.literal_eval(k.value) for k in call.keywords
             if k.arg in ('install_requires', 'extras_require')}
    extras = [r for reqs in given.get('extras_require', {}).values() for r in reqs]
    return given['install_requires'], extras


@functools.lru_cache(maxsize=None)
def distributions():
    return importlib.metadata.packages_distributions()     # a scan of site-packages


def distribution(name):
    [dist] = distributions()[name]
    return dist


def test_every_ros_package_imported_is_an_exec_depend():
    ros = sorted(n for n in imported_top_levels() if is_ros(n))
    assert 'rclpy' in ros and 'launch_ros' in ros
    assert sorted(set(ros) - set(exec_depends())) == []


def test_every_other_import_is_required_by_setup_py():
    required, extras = setup_requirements()
    others = sorted(n for n in imported_top_levels() if not is_ros(n))
    dists = {name: distribution(name) for name in others}
    assert {dists['yaml'], dists['foxglove']} == {'PyYAML', 'foxglove-sdk'}
    assert sorted(set(dists.values()) - set(required) - set(extras)) == []


def test_a_required_package_has_its_rosdep_key_or_is_in_the_pip_line_of_the_docs():
    required, _ = setup_requirements()
    keys = exec_depends()
    docs = (ROOT / 'docs' / 'ros-conventions.md').read_text()
    [pip_line] = re.findall(r'^pip install -c \S+ ((?:[^\n\\]|\\\n)*)', docs, re.M)
    pip_named = set(pip_line.replace('\\', ' ').split())
    comment = ' '.join(re.findall(r'<!--(.*?)-->', (ROOT / 'package.xml').read_text(), re.S))
    for dist in required:
        if dist == 'setuptools':        # what installs the package: there before it
            continue
        if dist in ROSDEP_KEYS:
            assert ROSDEP_KEYS[dist] in keys, dist
            assert dist not in pip_named, f'{dist}: rosdep installs it'
        else:
            assert dist in pip_named, f'{dist}: not in the pip line of ros-conventions.md'
            assert dist in comment, f"{dist}: not in package.xml's list of pip packages"
    assert set(keys) - set(ROSDEP_KEYS.values()) - {k for k in keys if is_ros(k)} == set()
