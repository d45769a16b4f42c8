"""
docs/REALISM.md's table and the README's "Realism models" table name every realism parameter.

The plant's ``realism.*`` parameters (quad_plant.realism.parameters) are the one list: the
detailed table of docs/REALISM.md has a row for each (by its key without ``realism.``) with the
table's default, and every key it names is a parameter (or one of the scenario-only keys); the
README's short table names every model section.
"""

from __future__ import annotations

from pathlib import Path
import re

from quad_plant.realism.parameters import PREFIX, REALISM_PARAMETERS

ROOT = Path(__file__).resolve().parents[2]
#: Keys of a scenario's realism section that are no plant parameter of their own.
SCENARIO_ONLY = {'imu.update_rate'}


def table_rows(path: Path, heading: str) -> list[list[str]]:
    """Cells of the first Markdown table after ``heading``."""
    section = path.read_text(encoding='utf-8').split(heading, 1)[1]
    rows = []
    for line in section.splitlines():
        if line.startswith('|---'):
            continue
        if line.startswith('|'):
            rows.append([cell.strip() for cell in line.strip('|').split(' | ')])
        elif rows:
            break
    return rows[1:]


def _default_text(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '(' + ', '.join(f'{v:g}' for v in value) + ')'
    if isinstance(value, float):
        return f'{value:g}'
    return str(value)


def test_realism_doc_table_has_every_parameter_with_its_default() -> None:
    rows = table_rows(ROOT / 'docs' / 'REALISM.md', '## Every model, its parameters')
    keys = {}
    for cells in rows:
        for key in re.findall(r'`([a-z][a-z_.\[\]0-9]*)`', cells[1]):
            keys[key] = cells[3]
    for spec in REALISM_PARAMETERS:
        key = spec.name[len(PREFIX):]
        if key == 'faults':
            assert any(k.startswith('faults[i].') for k in keys), 'faults rows'
            continue
        assert key in keys, f'docs/REALISM.md: no row for {key}'
        default = keys[key]
        if len(spec.default if isinstance(spec.default, list) else []) > 3:
            continue  # the OCV tables: "21 points"
        assert default.strip('`').startswith(_default_text(spec.default)), (key, default)
    names = {spec.name[len(PREFIX):] for spec in REALISM_PARAMETERS}
    unknown = [k for k in keys if k not in names | SCENARIO_ONLY and not k.startswith('faults')]
    assert not unknown, f'docs/REALISM.md names keys that are no parameter: {unknown}'


def test_readme_table_names_every_model_section() -> None:
    rows = table_rows(ROOT / 'README.md', '## Realism models')
    text = ' '.join(cells[1] for cells in rows)
    sections = {spec.name[len(PREFIX):].split('.')[0] for spec in REALISM_PARAMETERS}
    for section in sections:
        assert f'`{section}' in text, f'README realism table: no {section} parameters'
