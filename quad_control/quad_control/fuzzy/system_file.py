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
Duplicate mapping keys are refused (plain YAML would silently keep the last one).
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
import yaml

#: The systems and inputs a controller file must have (the fuzzy-Lyapunov law feeds (e, e_dot)).
CONTROLLER_SYSTEMS = ('roll', 'pitch', 'yaw')
CONTROLLER_INPUTS = ('e', 'e_dot')

DEFAULT_FILE_NAME = 'fuzzy_lyapunov.yaml'

_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys in a mapping."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode,
                       deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f'duplicate key {key!r} (line {mark.line + 1})', mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())


def _short(value: Any) -> str:
    text = _one_line(repr(value))
    return text if len(text) <= 60 else text[:57] + '...'


class _Checker:
    """Carries the source name so every error names file and key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> FuzzySystemError:
        return FuzzySystemError(f'{self.source}: {path}: {_one_line(message)}')

    def mapping(self, value: Any, path: str, required: Sequence[str],
                optional: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path or '<document>', f'must be a mapping with keys '
                                                  f'{", ".join(required)} (got {_short(value)})')
        allowed = [*required, *optional]
        prefix = f'{path}.' if path else ''
        for key in value:
            if key not in allowed:
                raise self.fail(f'{prefix}{key}', f'unknown key; allowed: {", ".join(allowed)}')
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
            raise self.fail(path, f'must have lo < hi (got [{lo!r}, {hi!r}])')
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
            raise self.fail(f'{path}.{problem[0]}', f'{problem[1]} '
                                                    f'(got {params[problem[0]]!r})')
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
            set_path = f'{path}.sets.{set_name}'
            self.name(set_name, set_path)
            mf = self.membership(spec, set_path)
            pieces = pieces_on(mf, lo, hi)
            ends = [seg.primitives(y) for y0, y1, seg in pieces for y in (y0, y1)]
            area = sum(ends[k + 1][0] - ends[k][0] for k in range(0, len(ends), 2))
            peak = max(seg.value(y) for y0, y1, seg in pieces for y in (y0, y1))
            if (output and not area > 0.0) or not peak > 0.0:
                raise self.fail(set_path, f'must be non-zero somewhere inside the universe '
                                          f'[{lo!r}, {hi!r}]')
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
        inputs = [self.variable(self.name(k, f'{path}.inputs.{k}'), v, f'{path}.inputs.{k}',
                                False) for k, v in raw_inputs.items()]
        out_raw = self.mapping(value['output'], f'{path}.output', ('name', 'universe', 'sets'),
                               ('unit', 'description'))
        out_name = self.name(out_raw['name'], f'{path}.output.name')
        if out_name in raw_inputs:
            raise self.fail(f'{path}.output.name', f'must differ from the input names '
                                                   f'(got {out_name!r})')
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
    return {check.name(name, f'systems.{name}'): check.system(name, spec, f'systems.{name}')
            for name, spec in systems.items()}


def load_fuzzy_systems(path: str | os.PathLike[str]) -> dict[str, FuzzySystem]:
    """Load every system of a fuzzy-system YAML file."""
    source = os.fspath(path)
    try:
        with open(source, encoding='utf-8') as stream:
            data = yaml.load(stream, Loader=_UniqueKeyLoader)  # noqa: S506 (safe subclass)
    except OSError as exc:
        raise FuzzySystemError(f'{source}: <file>: cannot be read ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'line {mark.line + 1} column {mark.column + 1}' if mark else '<file>'
        problem = getattr(exc, 'problem', None) or str(exc)
        raise FuzzySystemError(f'{source}: {where}: invalid YAML ({_one_line(problem)})'
                               ) from None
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


def _share_candidate() -> Optional[Path]:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        share = get_package_share_directory('quad_control')
    except (LookupError, OSError):  # PackageNotFoundError (a KeyError), no AMENT_PREFIX_PATH
        return None
    return Path(share) / 'config' / DEFAULT_FILE_NAME


def default_fuzzy_file() -> str:
    """
    Path of the paper's system: the source tree's config/ first, else the installed share.

    The source-tree copy wins so that edits show up without a rebuild (also under
    ``colcon build --symlink-install``). Raises FileNotFoundError naming the places tried.
    """
    source_tree = Path(__file__).resolve().parents[2] / 'config' / DEFAULT_FILE_NAME
    if source_tree.is_file():
        return str(source_tree)
    tried = [str(source_tree)]
    share = _share_candidate()
    if share is not None:
        if share.is_file():
            return str(share)
        tried.append(str(share))
    else:
        tried.append('share/quad_control/config (ament_index_python: package not found)')
    raise FileNotFoundError(f'{DEFAULT_FILE_NAME} not found; tried: ' + ', '.join(tried))
