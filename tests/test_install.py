"""
A colcon install of the package, as colcon's ament_python build does it (setup.py install).

``suspension`` lands in ``<prefix>/bin`` (on PATH once the install space is sourced), the
node executables in ``<prefix>/lib/active_suspension`` (where ``ros2 run`` looks), and the
configuration with its ROS parameter files and the launch file under ``share``.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ('setup.py', 'setup.cfg', 'package.xml', 'resource', 'config', 'launch', 'scripts',
           'suspension_sim', 'suspension_control', 'suspension_msgs_py')


@pytest.mark.slow
def test_a_colcon_style_install_puts_suspension_on_path_and_the_nodes_where_ros2_run_looks(
        tmp_path):
    source = tmp_path / 'src'
    source.mkdir()
    for name in SOURCES:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(ROOT / name, source / name)
    prefix = tmp_path / 'install'
    # The commands colcon-ros runs for an ament_python package (egg_info, build, install).
    subprocess.run([sys.executable, 'setup.py', '-q', 'egg_info', '--egg-base', str(tmp_path),
                    'build', '--build-base', str(tmp_path / 'build'), 'install', '--prefix',
                    str(prefix), '--record', str(tmp_path / 'record.txt'),
                    '--single-version-externally-managed'], cwd=source, check=True,
                   capture_output=True, timeout=120)
    assert (prefix / 'bin' / 'suspension').is_file()
    assert {p.name for p in (prefix / 'lib' / 'active_suspension').iterdir()} == {
        p.name for p in (ROOT / 'scripts').iterdir()}
    share = prefix / 'share' / 'active_suspension'
    assert (share / 'launch' / 'graph.launch.py').is_file()
    assert {p.name for p in (share / 'config' / 'ros').iterdir()} == {
        p.name for p in (ROOT / 'config' / 'ros').glob('*.yaml')}
    [site] = (prefix / 'lib').glob('python3*/site-packages')
    done = subprocess.run([str(prefix / 'bin' / 'suspension'), '--version'],
                          env={**os.environ, 'PYTHONPATH': str(site)}, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0 and '0.1.0' in done.stdout, done.stderr
