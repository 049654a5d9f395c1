"""
ament_flake8 over the package, its tests, benchmarks and launch file, as ROS 2 packages do.

ament_flake8 brings its own configuration: 99 columns, single quotes, Google import order.
"""

from ament_flake8.main import main_with_errors
from layout import LINTED
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[str(path) for path in LINTED])
    assert rc == 0, f'{len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
