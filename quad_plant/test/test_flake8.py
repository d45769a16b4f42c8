"""ament_flake8 over this package, as ``colcon test --packages-select quad_plant`` runs it."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
def test_flake8():
    rc, errors = main_with_errors(argv=[str(PACKAGE_DIR)])
    assert rc == 0, f'{len(errors)} code style errors:\n' + '\n'.join(errors)
