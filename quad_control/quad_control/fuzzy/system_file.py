"""
Fuzzy systems as data: load, validate and build them from a YAML file.

File layout (see ``quad_control/config/fuzzy_lyapunov.yaml``)::

    version: 1                       # optional, must be 1
    systems:
      roll:
        inputs:                      # mapping order = positional order of evaluate()
          e:
            universe: [-1.0, 1.0]
            sets:
              negative: {type: trapmf, a: -1.0, b: -1.0, c: -0.75, d: 0.0}
              zero: {type: gaussmf, mean: 0.0, sigma: 0.025}
        output:
          name: u
          universe: [-0.1, 0.1]
          sets:
            negative: {type: zmf, a: -0.1, b: 0.0}
        rules:
          - if e is negative then u is negative

Every problem raises :class:`FuzzySystemError` with a one-line message
``<file>: <key path>: <what is allowed>``, e.g.
``fuzzy.yaml: systems.roll.inputs.e.sets.zero.sigma: must be > 0 (got 0.0)``.
Duplicate mapping keys are refused (plain YAML would silently keep the last one). Messages
name the file, the key path and what is allowed, never a value of the file (a peer may point
``fuzzy_file`` at any file on the host): "got a string of 12 characters", not the string.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
from typing import Any, Mapping, Optional, Sequence

from quad_control.fuzzy.engine import FuzzySystem, Variable
from quad_control.fuzzy.envelope import pieces_on
from quad_control.fuzzy.errors import FuzzySystemError
from quad_control.fuzzy.membership import (check_parameters, make_membership,
                                           MembershipFunction, PARAMETERS)
from quad_control.fuzzy.rules import KEYWORDS, parse_rule
from quad_msgs_util.yaml_reader import load_yaml_file, shown_path, YamlFileError

#: The systems and inputs a controller file must have (the fuzzy-Lyapunov law feeds (e, e_dot)).
CONTROLLER_SYSTEMS = ('roll', 'pitch', 'yaw')
CONTROLLER_INPUTS = ('e', 'e_dot')

DEFAULT_FILE_NAME = 'fuzzy_lyapunov.yaml'

_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')


MAX_REASON = 300  # characters of one rejection reason (they reach logs and parameter replies)


def _one_line(text: str) -> str:
    line = ' '.join(str(text).split())
    return line if len(line) <= MAX_REASON else line[:MAX_REASON - 3] + '...'


def _short(value: Any) -> str:
    """
    Say what kind of value the file has, never the value (issue #12.5).

    The file may be any file on the host that a DDS peer named in ``fuzzy_file``; its
    text must not come back in the reason.
    """
    if isinstance(value, bool):
        return 'a boolean'
    if isinstance(value, (int, float)):
        return 'a number'
    if isinstance(value, str):
        return f'a string of {len(value)} characters'
    if isinstance(value, Mapping):
        return f'a mapping of {len(value)} keys'
    if isinstance(value, (list, tuple)):
        return f'a list of {len(value)} items'
    return 'null' if value is None else f'a {type(value).__name__}'


def _key(key: Any) -> str:
    """Return a key as it may appear in a key path: an identifier of the file, or its kind."""
    if isinstance(key, str) and len(key) <= 40 and _NAME.match(key):
        return key
    return f'<{_short(key)}>'


class _Checker:
    """Carries the source name so every error names file and key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> FuzzySystemError:
        return FuzzySystemError(f'{shown_path(self.source)}: {path}: {_one_line(message)}')

    def mapping(self, value: Any, path: str, required: Sequence[str],
                optional: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path or '<document>', f'must be a mapping with keys '
                                                  f'{", ".join(required)} (got {_short(value)})')
        allowed = [*required, *optional]
        prefix = f'{path}.' if path else ''
        for key in value:
            if key not in allowed:
                raise self.fail(f'{prefix}{_key(key)}', f'unknown key; allowed: '
                                                        f'{", ".join(allowed)}')
        for key in required:
            if key not in value:
                raise self.fail(f'{prefix}{key}', 'is required')
        return value

    def name(self, value: Any, path: str) -> str:
        if not isinstance(value, str) or not _NAME.match(value) or value.lower() in KEYWORDS:
            raise self.fail(path, 'must be an identifier (letters, digits, _) and not one of '
                                  f'{", ".join(sorted(KEYWORDS))} (got {_short(value)})')
        return value

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.fail(path, f'must be a finite number (got {_short(value)})')
        return float(value)

    def universe(self, value: Any, path: str) -> tuple[float, float]:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(path, f'must be a list [lo, hi] of two finite numbers '
                                  f'(got {_short(value)})')
        lo = self.number(value[0], f'{path}[0]')
        hi = self.number(value[1], f'{path}[1]')
        if not lo < hi:
            raise self.fail(path, 'must have lo < hi')
        return lo, hi

    def membership(self, value: Any, path: str) -> MembershipFunction:
        if not isinstance(value, Mapping) or 'type' not in value:
            raise self.fail(path, 'must be a mapping with a type (one of '
                                  f'{", ".join(PARAMETERS)}) and its parameters')
        kind = value['type']
        if kind not in PARAMETERS:
            raise self.fail(f'{path}.type', f'must be one of {", ".join(PARAMETERS)} '
                                            f'(got {_short(kind)})')
        names = PARAMETERS[kind]
        self.mapping(value, path, ('type', *names))
        params = {n: self.number(value[n], f'{path}.{n}') for n in names}
        problem = check_parameters(kind, params)
        if problem is not None:
            raise self.fail(f'{path}.{problem[0]}', problem[1])
        return make_membership(kind, params)

    def variable(self, name: str, value: Any, path: str, output: bool) -> Variable:
        keys = ('name', 'universe', 'sets') if output else ('universe', 'sets')
        self.mapping(value, path, keys, ('unit', 'description'))
        lo, hi = self.universe(value['universe'], f'{path}.universe')
        raw_sets = value['sets']
        if not isinstance(raw_sets, Mapping) or not raw_sets:
            raise self.fail(f'{path}.sets', 'must be a non-empty mapping set name -> '
                                            '{type: ..., parameters}')
        sets = {}
        for set_name, spec in raw_sets.items():
            set_path = f'{path}.sets.{_key(set_name)}'
            self.name(set_name, set_path)
            mf = self.membership(spec, set_path)
            pieces = pieces_on(mf, lo, hi)
            ends = [seg.primitives(y) for y0, y1, seg in pieces for y in (y0, y1)]
            area = sum(ends[k + 1][0] - ends[k][0] for k in range(0, len(ends), 2))
            peak = max(seg.value(y) for y0, y1, seg in pieces for y in (y0, y1))
            if (output and not area > 0.0) or not peak > 0.0:
                raise self.fail(set_path, 'must be non-zero somewhere inside the universe of '
                                          f'{path}')
            sets[set_name] = mf
        if output and len(sets) > 16:
            raise self.fail(f'{path}.sets', 'at most 16 output sets are supported')
        return Variable(name, (lo, hi), sets)

    def system(self, name: str, value: Any, path: str) -> FuzzySystem:
        self.mapping(value, path, ('inputs', 'output', 'rules'), ('description',))
        raw_inputs = value['inputs']
        if not isinstance(raw_inputs, Mapping) or not raw_inputs:
            raise self.fail(f'{path}.inputs', 'must be a non-empty mapping input name -> '
                                              '{universe, sets}')
        inputs = [self.variable(self.name(k, f'{path}.inputs.{_key(k)}'), v,
                                f'{path}.inputs.{k}', False) for k, v in raw_inputs.items()]
        out_raw = self.mapping(value['output'], f'{path}.output', ('name', 'universe', 'sets'),
                               ('unit', 'description'))
        out_name = self.name(out_raw['name'], f'{path}.output.name')
        if out_name in raw_inputs:
            raise self.fail(f'{path}.output.name', 'must differ from the input names')
        output = self.variable(out_name, out_raw, f'{path}.output', True)
        raw_rules = value['rules']
        if not isinstance(raw_rules, list) or not raw_rules:
            raise self.fail(f'{path}.rules', 'must be a non-empty list of rule strings')
        input_sets = {v.name: list(v.sets) for v in inputs}
        rules = []
        for k, text in enumerate(raw_rules):
            try:
                rules.append(parse_rule(text, input_sets, out_name, list(output.sets)))
            except ValueError as exc:
                raise self.fail(f'{path}.rules[{k}]', str(exc)) from None
        return FuzzySystem(name, inputs, output, rules)


def parse_fuzzy_systems(data: Any, source: str = '<data>') -> dict[str, FuzzySystem]:
    """Validate an already-parsed document and build its systems (keyed by system name)."""
    check = _Checker(source)
    check.mapping(data, '', ('systems',), ('version', 'description'))
    if 'version' in data and (data['version'] != 1 or isinstance(data['version'], bool)):
        raise check.fail('version', f'must be 1 (got {_short(data["version"])})')
    systems = data['systems']
    if not isinstance(systems, Mapping) or not systems:
        raise check.fail('systems', 'must be a non-empty mapping system name -> system')
    return {check.name(name, f'systems.{_key(name)}'):
            check.system(name, spec, f'systems.{name}') for name, spec in systems.items()}


def load_fuzzy_systems(path: str | os.PathLike[str]) -> dict[str, FuzzySystem]:
    """
    Load every system of a fuzzy-system YAML file.

    The file is read by :func:`quad_msgs_util.yaml_reader.load_yaml_file`: a regular file of at
    most 256 KiB, nesting and size (aliases expanded) bounded, duplicate keys refused; a
    problem is a FuzzySystemError that names the file and never quotes it.
    """
    source = os.fspath(path)
    try:
        data = load_yaml_file(source, unique_keys=True)
    except YamlFileError as exc:
        raise FuzzySystemError(str(exc)) from None
    return parse_fuzzy_systems(data, source)


def check_controller_systems(systems: Mapping[str, FuzzySystem], source: str) -> None:
    """Require exactly roll, pitch and yaw, each with inputs (e, e_dot)."""
    check = _Checker(source)
    missing = [n for n in CONTROLLER_SYSTEMS if n not in systems]
    extra = [n for n in systems if n not in CONTROLLER_SYSTEMS]
    if missing or extra:
        detail = (f'missing {", ".join(missing)}' if missing else
                  f'unexpected {", ".join(extra)}')
        raise check.fail('systems', f'must have exactly the systems '
                                    f'{", ".join(CONTROLLER_SYSTEMS)} ({detail})')
    for name in CONTROLLER_SYSTEMS:
        if systems[name].input_names != CONTROLLER_INPUTS:
            raise check.fail(f'systems.{name}.inputs',
                             f'must be exactly {", ".join(CONTROLLER_INPUTS)} in this order '
                             f'(got {", ".join(systems[name].input_names)})')


def load_fuzzy_controller_file(path: str | os.PathLike[str]) -> dict[str, FuzzySystem]:
    """Load the attitude controller's systems: keys 'roll', 'pitch', 'yaw'; inputs (e, e_dot)."""
    systems = load_fuzzy_systems(path)
    check_controller_systems(systems, os.fspath(path))
    return systems


def _share_candidate(file_name: str) -> Optional[Path]:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        share = get_package_share_directory('quad_control')
    except (LookupError, OSError):  # PackageNotFoundError (a KeyError), no AMENT_PREFIX_PATH
        return None
    return Path(share) / 'config' / file_name


def default_fuzzy_file(name: str = DEFAULT_FILE_NAME[:-len('.yaml')]) -> str:
    """
    Path of a rule base shipped with quad_control by name (default: the paper's system).

    The source tree's config/ first, else the installed share: the source-tree copy wins so
    that edits show up without a rebuild (also under ``colcon build --symlink-install``).
    Scenario files name rule bases this way (``fuzzy_file: fuzzy_lyapunov_from_rest``), so an
    installed scenario finds the installed file. Raises FileNotFoundError naming the places
    tried (ValueError for a name that is not a plain file stem).
    """
    if not _NAME.match(name):
        raise ValueError(f'{name!r}: a rule-base name is a file stem of quad_control/config '
                         '(letters, digits, _)')
    file_name = f'{name}.yaml'
    source_tree = Path(__file__).resolve().parents[2] / 'config' / file_name
    if source_tree.is_file():
        return str(source_tree)
    tried = [str(source_tree)]
    share = _share_candidate(file_name)
    if share is not None:
        if share.is_file():
            return str(share)
        tried.append(str(share))
    else:
        tried.append('share/quad_control/config (ament_index_python: package not found)')
    raise FileNotFoundError(f'{file_name} not found; tried: ' + ', '.join(tried))
