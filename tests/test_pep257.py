"""ament_pep257 (docstring conventions) over the package, tests and benchmarks."""

from ament_pep257.main import main
from layout import LINTED
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(path) for path in LINTED if path.suffix != '.py' or path.is_dir()])
    assert rc == 0, 'Found code style errors / warnings'
