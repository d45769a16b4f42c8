"""
Code style: ament_flake8 and ament_pep257 (from PyPI) over tests/ and tools/.

The three packages are linted by their own test/test_flake8.py and test_pep257.py (as
``colcon test`` runs them, and make test runs each package's test/); linting them here again
cost about 20 s of CPU for nothing. ``make lint`` still lints everything with these rules.

ament_flake8 runs with the repo's .flake8 (the ament_flake8 rules: line length 99, google
import order, single quotes, builtins, comprehensions, docstrings). ament_pep257 runs with its
default 'ament' convention. Both must report zero errors.
"""

import logging
import os

from ament_flake8.main import main_with_errors as flake8_main
from ament_pep257.main import main as pep257_main
import pytest

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LINT_PATHS = [os.path.join(REPO_ROOT, p)
              for p in ('tests', 'tools')]
FLAKE8_CONFIG = os.path.join(REPO_ROOT, '.flake8')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(tmp_path, monkeypatch, capsys):
    # ament_flake8 walks the current directory looking for AMENT_IGNORE markers: give it an
    # empty one rather than the repo root with its .venv.
    monkeypatch.chdir(tmp_path)
    rc, errors = flake8_main(argv=['--config', FLAKE8_CONFIG] + LINT_PATHS)
    out = capsys.readouterr().out
    assert rc == 0, 'Found %d code style errors / warnings:\n%s\n%s' % (
        len(errors), '\n'.join(errors), out)


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257(tmp_path, monkeypatch, capsys, caplog):
    monkeypatch.chdir(tmp_path)
    caplog.set_level(logging.WARNING, logger='pydocstyle.utils')  # its INFO lists every file
    rc = pep257_main(argv=LINT_PATHS)
    captured = capsys.readouterr()
    assert rc == 0, 'Found docstring style errors:\n%s%s' % (captured.out, captured.err)
