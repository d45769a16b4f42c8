"""
docs/ARCHITECTURE.md and the README tests table list what exists, and nothing else.

Issue 11: "a newcomer can find where a behaviour lives from its name". The module tables are
the map; this test keeps them in step with the tree (a new module without its row, or a row
for a module renamed away, fails here with the path).
"""

from __future__ import annotations

from pathlib import Path
import re

REPO = Path(__file__).resolve().parents[2]
DOC = (REPO / 'docs' / 'ARCHITECTURE.md').read_text()
PACKAGES = ('quad_msgs_util', 'quad_plant', 'quad_control')


def _section(heading: str) -> str:
    start = DOC.index(heading)
    ends = [i for i in (DOC.find('\n### ', start + 1), DOC.find('\n## ', start + 1)) if i > 0]
    return DOC[start:min(ends) if ends else len(DOC)]


def _modules(package: str) -> set[str]:
    base = REPO / package / package
    return {str(path.relative_to(base)) for path in base.rglob('*.py')
            if '__pycache__' not in path.parts}


def test_every_module_has_one_row_and_every_row_a_module() -> None:
    problems = []
    for package in PACKAGES:
        rows = re.findall(r'^\| `([^`]+\.py)` \|', _section(f'### {package}/{package}/'), re.M)
        modules = _modules(package)
        assert len(modules) > 10, package  # the scan saw the package
        problems += [f'{package}/{package}/{m}: no row in docs/ARCHITECTURE.md'
                     for m in sorted(modules - set(rows))]
        problems += [f'{package}/{package}/{m}: a row for a module that does not exist'
                     for m in sorted(set(rows) - modules)]
        problems += [f'{package}/{package}/{m}: more than one row'
                     for m in sorted({r for r in rows if rows.count(r) > 1})]
    assert not problems, '\n'.join(problems)


def test_every_executable_is_listed() -> None:
    listed = _section('## Executables')
    for package in PACKAGES:
        setup = (REPO / package / 'setup.py').read_text()
        for name in re.findall(r"^\s*'(\w+) = [\w.]+:\w+',$", setup, re.M):
            assert f'`{name}`' in listed, f'{package} executable {name}: not in ## Executables'


def test_the_readme_tests_table_has_one_row_per_test_file() -> None:
    # The README's "Tests" section lists every test file under its folder, and only those.
    readme = (REPO / 'README.md').read_text()
    section = readme[readme.index('## Tests\n'):readme.index('## Layout\n')]
    problems = []
    folders = [f'{package}/test' for package in PACKAGES] + [
        'tests/integration', 'tests/reliability', 'tests/repository']
    linters = {'test_flake8.py', 'test_pep257.py', 'test_package_xml.py'}
    for folder in folders:
        start = section.index(f'`{folder}/`:')
        ends = [section.find(f'`{other}/`:') for other in folders]
        end = min([i for i in ends if i > start] or [len(section)])
        rows = set(re.findall(r'^\| `(test_\w+\.py)` \|', section[start:end], re.M))
        files = {path.name for path in (REPO / folder).glob('test_*.py')} - linters
        problems += [f'{folder}/{name}: no row in the README tests table'
                     for name in sorted(files - rows)]
        problems += [f'{folder}/{name}: a README row for a file that does not exist'
                     for name in sorted(rows - files)]
    assert not problems, '\n'.join(problems)
