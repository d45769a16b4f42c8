"""Read a YAML data file (vehicle, scenario) with a one-line error on failure."""

from __future__ import annotations

from typing import Any

import yaml


def read_yaml(path: str, kind: str, error: type[Exception]) -> Any:
    """
    Parse the YAML file at ``path``; raise ``error`` with one line on any failure.

    ``kind`` names the file in the message ("vehicle", "scenario").
    """
    try:
        with open(path, encoding='utf-8') as stream:
            return yaml.safe_load(stream)
    except OSError as failure:
        raise error(f'{path}: cannot read {kind} file: {failure.strerror}') from None
    except yaml.YAMLError as failure:
        mark = getattr(failure, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise error(f'{path}: not valid YAML{where}') from None
