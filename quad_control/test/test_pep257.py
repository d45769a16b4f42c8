"""ament_pep257 over this package, as ``colcon test --packages-select quad_control`` runs it."""

from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1]


@pytest.mark.pep257
def test_pep257():
    assert main(argv=[str(PACKAGE_DIR)]) == 0, 'docstring style errors (see above)'
