"""
Our Mamdani systems in fuzzylite's FLL and MATLAB's FIS text formats, both ways.

One :class:`~quad_control.fuzzy.engine.FuzzySystem` (several inputs, one output) is one FLL
engine or one FIS file; a controller file's three systems are three files. The formats, as
followed here:

* **FLL**, the FuzzyLite Language of fuzzylite 6.0 and later, as read and written by
  pyfuzzylite 7.1 and 8.0 (``FllImporter``/``FllExporter``) and QtFuzzyLite 6: sections
  ``Engine:``, ``InputVariable:``, ``OutputVariable:``, ``RuleBlock:``, then indented
  ``key: value`` lines; ``#`` starts a comment. Terms ``term: <name> <Type> <parameters>
  [<height>]``.
* **FIS**, the text format of MATLAB's Fuzzy Logic Toolbox (``writeFIS``/``readfis``,
  ``Version=2.0``, unchanged from R2008 to R2024 apart from the optional
  ``DisableStructuralChecks`` line of newer writers), also read by Octave's
  fuzzy-logic-toolkit: ``[System]``, ``[Input<k>]``, ``[Output1]`` and ``[Rules]`` sections,
  ``MF<k>='<name>':'<type>',[<parameters>]`` and rule lines
  ``<input set indices>, <output set index> (<weight>) : <1 = and, 2 = or>``.

Mapping (ours -> FLL / FIS); these are the same functions (membership.py follows MATLAB's
definitions, and fuzzylite's Triangle, Trapezoid, Gaussian, ZShape and SShape are the same
formulas):

=========================  ==========================  ================================
ours                       FLL                         FIS
=========================  ==========================  ================================
``trimf a b c``            ``Triangle a b c``          ``'trimf',[a b c]``
``trapmf a b c d``         ``Trapezoid a b c d``       ``'trapmf',[a b c d]``
``gaussmf mean sigma``     ``Gaussian mean sigma``     ``'gaussmf',[sigma mean]``
``zmf a b``                ``ZShape a b``              ``'zmf',[a b]``
``smf a b``                ``SShape a b``              ``'smf',[a b]``
AND = min, OR = max        ``Minimum`` / ``Maximum``   ``'min'`` / ``'max'``
implication = min          ``Minimum``                 ``ImpMethod='min'``
aggregation = max          ``aggregation: Maximum``    ``AggMethod='max'``
exact centroid             ``Centroid <resolution>``   ``DefuzzMethod='centroid'``
inputs clipped             ``lock-range: true``        (MATLAB clips inputs too)
no rule fired: midpoint    ``default: <midpoint>``     (MATLAB's midpoint, too)
=========================  ==========================  ================================

Differences that stay: our centroid is exact, fuzzylite integrates with ``resolution``
rectangles (written on export, 1000 by default; not kept on import) and MATLAB with 101
points (``evalfis`` option, not part of the file). On import ``default: nan`` (fuzzylite's
and QtFuzzyLite's default) is accepted and read as our midpoint, and ``lock-range: false`` on
an input is accepted: our inputs are always clipped, which agrees with fuzzylite for every
input within the range. Everything else we cannot represent is refused with one line naming
it and its line: other term types, heights other than 1, hedges (``not``, ``very``, ...),
rule weights other than 1, mixed ``and``/``or`` in one rule, several outputs or rule blocks,
other operators (``AlgebraicProduct``, ``'prod'``, ``'probor'``, ...), other defuzzifiers,
Sugeno systems, ``lock-previous: true``, other defaults, names that are not identifiers.

Reading follows :mod:`quad_msgs_util.yaml_reader`: a regular file of at most ``MAX_BYTES``, read
with a cap (its ``read_text``); messages name the file and line and show at most the
offending token, shortened (its ``short_text``), never the file's text. Nothing is returned
unless the whole file is valid; the built system then goes through the same checks as a
YAML system file (:func:`quad_control.fuzzy.system_file.parse_fuzzy_systems`).
"""

from __future__ import annotations

import math
import os
import re
from typing import Any, Callable, Mapping, Optional

from quad_control.fuzzy.engine import FuzzySystem
from quad_control.fuzzy.errors import FuzzySystemError
from quad_control.fuzzy.membership import PARAMETERS
from quad_control.fuzzy.system_file import parse_fuzzy_systems
from quad_msgs_util.yaml_reader import read_text, short_text, shown_path, YamlFileError
import yaml

#: Largest FLL/FIS file read (the paper's roll system is about 1.5 KB in either format).
MAX_BYTES = 256 * 1024
#: fuzzylite's integral defuzzifiers' resolution written on export (fuzzylite 8's default).
DEFAULT_RESOLUTION = 1000
#: Bounds on what one file may hold, so that building its system stays fast (the YAML files
#: are bounded by their 2,000 nodes): inputs, sets per variable, rules.
MAX_INPUTS = 16
MAX_SETS = 100
MAX_RULES = 1000

#: our kind -> (FLL type, FIS type, order of our parameter names in that format's list).
KINDS: dict[str, tuple[str, str, tuple[str, ...], tuple[str, ...]]] = {
    'trimf': ('Triangle', 'trimf', ('a', 'b', 'c'), ('a', 'b', 'c')),
    'trapmf': ('Trapezoid', 'trapmf', ('a', 'b', 'c', 'd'), ('a', 'b', 'c', 'd')),
    'gaussmf': ('Gaussian', 'gaussmf', ('mean', 'sigma'), ('sigma', 'mean')),
    'zmf': ('ZShape', 'zmf', ('a', 'b'), ('a', 'b')),
    'smf': ('SShape', 'smf', ('a', 'b'), ('a', 'b')),
}
_FLL_KIND = {fll: kind for kind, (fll, _, _, _) in KINDS.items()}
_FIS_KIND = {fis: kind for kind, (_, fis, _, _) in KINDS.items()}
_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_SENTINEL = '@@interchange@@'  # source name marking errors of the YAML checks


def _num(value: float) -> str:
    """Shortest text that reads back as the same float ('-1', '0.75', '1e-05')."""
    text = repr(float(value))
    return text[:-2] if text.endswith('.0') else text


def _tok(text: str) -> str:
    return short_text(text)


# ---------------------------------------------------------------------------------------------
# Ours -> a plain description (the YAML file's structure), and YAML text.

def rule_text(system: FuzzySystem, index: int) -> str:
    """Canonical text of rule ``index``: lowercase keywords, single spaces."""
    rule = system.rules[index]
    head = f' {rule.connective} '.join(f'{a} is {s}' for a, s in rule.antecedents)
    return f'if {head} then {system.output_name} is {rule.consequent}'


def _sets_spec(sets: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    return {name: {'type': mf.kind, **{p: float(mf.params[p]) for p in PARAMETERS[mf.kind]}}
            for name, mf in sets.items()}


def system_spec(system: FuzzySystem) -> dict[str, Any]:
    """Return the system as the data of a YAML system file (``systems.<name>``)."""
    inputs = {v.name: {'universe': [float(v.universe[0]), float(v.universe[1])],
                       'sets': _sets_spec(v.sets)} for v in system.inputs}
    out = system.output
    return {'inputs': inputs,
            'output': {'name': out.name, 'universe': [float(out.universe[0]),
                                                      float(out.universe[1])],
                       'sets': _sets_spec(out.sets)},
            'rules': [rule_text(system, k) for k in range(len(system.rules))]}


def systems_to_yaml(systems: Mapping[str, FuzzySystem], description: str = '') -> str:
    """Return a YAML system file holding ``systems`` (read by ``load_fuzzy_systems``)."""
    data: dict[str, Any] = {'version': 1}
    if description:
        data['description'] = description
    data['systems'] = {name: system_spec(fs) for name, fs in systems.items()}
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


# ---------------------------------------------------------------------------------------------
# Export.

def to_fll(system: FuzzySystem, resolution: int = DEFAULT_RESOLUTION) -> str:
    """Return the system as an FLL engine named after it."""
    if not (isinstance(resolution, int) and 1 <= resolution <= 1_000_000):
        raise ValueError(f'resolution {resolution!r}: must be an integer in [1, 1000000]')
    lines = [f'Engine: {system.name}']

    def terms(sets: Mapping[str, Any]) -> None:
        for name, mf in sets.items():
            fll, _, order, _ = KINDS[mf.kind]
            values = ' '.join(_num(mf.params[p]) for p in order)
            lines.append(f'  term: {name} {fll} {values}')

    for v in system.inputs:
        lines += [f'InputVariable: {v.name}', '  enabled: true',
                  f'  range: {_num(v.universe[0])} {_num(v.universe[1])}',
                  '  lock-range: true']
        terms(v.sets)
    lo, hi = system.output_range
    lines += [f'OutputVariable: {system.output_name}', '  enabled: true',
              f'  range: {_num(lo)} {_num(hi)}', '  lock-range: true',
              '  aggregation: Maximum', f'  defuzzifier: Centroid {resolution}',
              f'  default: {_num(0.5 * (lo + hi))}', '  lock-previous: false']
    terms(system.output.sets)
    lines += ['RuleBlock: mamdani', '  enabled: true', '  conjunction: Minimum',
              '  disjunction: Maximum', '  implication: Minimum', '  activation: General']
    lines += [f'  rule: {rule_text(system, k)}' for k in range(len(system.rules))]
    return '\n'.join(lines) + '\n'


def to_fis(system: FuzzySystem) -> str:
    """Return the system as a MATLAB FIS text file (Version=2.0)."""
    lines = ['[System]', f"Name='{system.name}'", "Type='mamdani'", 'Version=2.0',
             f'NumInputs={len(system.inputs)}', 'NumOutputs=1',
             f'NumRules={len(system.rules)}', "AndMethod='min'", "OrMethod='max'",
             "ImpMethod='min'", "AggMethod='max'", "DefuzzMethod='centroid'"]

    def variable(section: str, name: str, universe: tuple[float, float],
                 sets: Mapping[str, Any]) -> None:
        lines.extend(['', f'[{section}]', f"Name='{name}'",
                      f'Range=[{_num(universe[0])} {_num(universe[1])}]',
                      f'NumMFs={len(sets)}'])
        for k, (set_name, mf) in enumerate(sets.items(), 1):
            _, fis, _, order = KINDS[mf.kind]
            values = ' '.join(_num(mf.params[p]) for p in order)
            lines.append(f"MF{k}='{set_name}':'{fis}',[{values}]")

    for i, v in enumerate(system.inputs, 1):
        variable(f'Input{i}', v.name, v.universe, v.sets)
    variable('Output1', system.output_name, system.output_range, system.output.sets)
    lines += ['', '[Rules]']
    set_index = [list(v.sets) for v in system.inputs]
    out_sets = list(system.output.sets)
    for rule in system.rules:
        clauses = dict(rule.antecedents)
        ants = [names.index(clauses[v.name]) + 1 if v.name in clauses else 0
                for v, names in zip(system.inputs, set_index)]
        connection = 2 if rule.connective == 'or' and len(rule.antecedents) > 1 else 1
        lines.append(f'{" ".join(map(str, ants))}, {out_sets.index(rule.consequent) + 1} '
                     f'(1) : {connection}')
    return '\n'.join(lines) + '\n'


# ---------------------------------------------------------------------------------------------
# Import: shared checks.

class _Reader:
    """Errors of one file: ``<file>: line <n>: <problem>``; key paths mapped back to lines."""

    def __init__(self, source: str, kind: str) -> None:
        self.source = source
        self.kind = kind
        self.lines: dict[str, int] = {}   # key path of the built description -> line

    def fail(self, line: Optional[int], problem: str) -> FuzzySystemError:
        where = f'line {line}' if line else '<file>'
        return FuzzySystemError(f'{shown_path(self.source)}: {self.kind} {where}: {problem}')

    def number(self, token: str, line: int, what: str) -> float:
        try:
            value = float(token)
        except ValueError:
            raise self.fail(line, f'{what}: {_tok(token)} is not a number') from None
        if not math.isfinite(value):
            raise self.fail(line, f'{what}: must be finite (got {_tok(token)})')
        return value

    def name(self, token: str, line: int, what: str) -> str:
        from quad_control.fuzzy.rules import KEYWORDS
        if not _NAME.match(token) or token.lower() in KEYWORDS or len(token) > 64:
            raise self.fail(line, f'{what} {_tok(token)}: must be an identifier (letters, '
                                  'digits, _; at most 64) and not a rule keyword')
        return token

    def build(self, name: str, spec: dict[str, Any]) -> FuzzySystem:
        """Build through the YAML file's checks; a problem names the line of its key."""
        try:
            return parse_fuzzy_systems({'version': 1, 'systems': {name: spec}},
                                       _SENTINEL)[name]
        except FuzzySystemError as error:
            text = str(error)
            if not text.startswith(_SENTINEL + ': '):
                raise
            path, _, problem = text[len(_SENTINEL) + 2:].partition(': ')
            line = None
            best = -1
            for key, number in self.lines.items():
                if (path == key or path.startswith(key + '.') or path.startswith(key + '[')) \
                        and len(key) > best:
                    line, best = number, len(key)
            where = path.split('.', 2)[2] if path.count('.') >= 2 else path
            raise self.fail(line, f'{where}: {problem}') from None


def _read(path: str | os.PathLike[str], kind: str) -> tuple[str, str]:
    source = os.fspath(path)
    try:
        return source, read_text(source, MAX_BYTES)
    except YamlFileError as error:
        raise FuzzySystemError(f'{shown_path(source)}: cannot read {kind} file: '
                               f'{error.unreadable or error.problem}') from None


def _check_text(reader: _Reader, text: str) -> list[str]:
    lines = text.splitlines()
    for number, line in enumerate(lines, 1):
        if not line.replace('\t', ' ').isprintable():
            raise reader.fail(number, 'has a control character: must be printable text')
    return lines


# ---------------------------------------------------------------------------------------------
# FLL import.

_FLL_SECTIONS = ('Engine', 'InputVariable', 'OutputVariable', 'RuleBlock')
_FLL_KEYS = {
    'Engine': ('description',),
    'InputVariable': ('description', 'enabled', 'range', 'lock-range', 'term'),
    'OutputVariable': ('description', 'enabled', 'range', 'lock-range', 'aggregation',
                       'defuzzifier', 'default', 'lock-previous', 'term'),
    'RuleBlock': ('description', 'enabled', 'conjunction', 'disjunction', 'implication',
                  'activation', 'rule'),
}
_HEDGES = ('not', 'any', 'very', 'somewhat', 'extremely', 'seldom')


def _fll_rule(reader: _Reader, text: str, line: int, out_name: str) -> str:
    words = text.split()
    low = [w.lower() for w in words]
    for word, lw in zip(words, low):
        if lw in _HEDGES:
            raise reader.fail(line, f'rule: hedge {_tok(word)} is not supported (no hedges '
                                    'in our engine)')
        if lw == 'with':
            raise reader.fail(line, "rule: a weight ('with') is not supported: weights "
                                    'are 1')
        if '(' in word or ')' in word:
            raise reader.fail(line, 'rule: parentheses are not supported: one connective '
                                    'per rule')
    if low.count('then') == 1 and 'and' in low[low.index('then'):]:
        raise reader.fail(line, f"rule: several consequents: allowed one, '{out_name} is "
                                "<set>'")
    return ' '.join(words)


def from_fll(text: str, source: str = '<fll>') -> FuzzySystem:
    """Build one system from FLL text; FuzzySystemError naming the line on any problem."""
    reader = _Reader(source, 'FLL')
    section: Optional[str] = None
    engine_name: Optional[str] = None
    inputs: dict[str, Any] = {}
    output: Optional[dict[str, Any]] = None
    out_extra: dict[str, tuple[str, int]] = {}
    block_seen = False
    block: dict[str, tuple[str, int]] = {}
    rules: list[tuple[str, int]] = []
    current: Optional[dict[str, Any]] = None
    current_path = ''
    seen: set[str] = set()
    for number, raw in enumerate(_check_text(reader, text), 1):
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        key, colon, value = line.partition(':')
        key, value = key.strip(), value.strip()
        if not colon:
            raise reader.fail(number, "must be '<key>: <value>'")
        if key in _FLL_SECTIONS:
            section = key
            seen = set()
            if key == 'Engine':
                if engine_name is not None:
                    raise reader.fail(number, 'a second Engine: allowed one per file')
                engine_name = reader.name(value, number, 'engine name')
                continue
            if key == 'RuleBlock':
                if block_seen:
                    raise reader.fail(number, 'a second RuleBlock: allowed one')
                block_seen = True
                continue
            name = reader.name(value, number, f'{key} name')
            if name in inputs or (output is not None and output['name'] == name):
                raise reader.fail(number, f'variable {_tok(name)} defined twice')
            current = {'universe': None, 'sets': {}}
            if key == 'InputVariable':
                if len(inputs) == MAX_INPUTS:
                    raise reader.fail(number, f'more than {MAX_INPUTS} inputs')
                if output is not None:
                    raise reader.fail(number, 'InputVariable after the OutputVariable: '
                                              'inputs come first')
                inputs[name] = current
                current_path = f'systems.S.inputs.{name}'
            else:
                if output is not None:
                    raise reader.fail(number, 'a second OutputVariable: allowed one output')
                output = current
                current['name'] = name
                current_path = 'systems.S.output'
            reader.lines[current_path] = number
            continue
        if section is None:
            raise reader.fail(number, f'{_tok(key)} before the first section (Engine:)')
        if key not in _FLL_KEYS[section]:
            raise reader.fail(number, f'unknown key {_tok(key)} in {section}; allowed: '
                                      f'{", ".join(_FLL_KEYS[section])}')
        if key not in ('term', 'rule'):
            if key in seen:
                raise reader.fail(number, f'{key} given twice in this {section}')
            seen.add(key)
        if key == 'description':
            continue
        if key == 'enabled':
            if value != 'true':
                raise reader.fail(number, f'enabled: must be true (got {_tok(value)}): '
                                          'remove what is disabled')
            continue
        if section == 'RuleBlock':
            if key == 'rule':
                if len(rules) == MAX_RULES:
                    raise reader.fail(number, f'more than {MAX_RULES} rules')
                rules.append((value, number))
            else:
                block[key] = (value, number)
            continue
        assert current is not None
        if key == 'range':
            parts = value.split()
            if len(parts) != 2:
                raise reader.fail(number, 'range: must be two numbers <min> <max>')
            current['universe'] = [reader.number(p, number, 'range') for p in parts]
            reader.lines[current_path + '.universe'] = number
        elif key == 'lock-range':
            if value not in ('true', 'false'):
                raise reader.fail(number, 'lock-range: must be true or false')
        elif key == 'term':
            parts = value.split()
            if len(parts) < 2:
                raise reader.fail(number, 'term: must be <name> <Type> <parameters>')
            set_name = reader.name(parts[0], number, 'term name')
            if parts[1] not in _FLL_KIND:
                raise reader.fail(number, f'term type {_tok(parts[1])} is not supported; '
                                          f'allowed: {", ".join(_FLL_KIND)}')
            kind = _FLL_KIND[parts[1]]
            order = KINDS[kind][2]
            values = [reader.number(p, number, f'term {set_name}') for p in parts[2:]]
            if len(values) == len(order) + 1:
                if values[-1] != 1.0:
                    raise reader.fail(number, f'term {set_name}: height must be 1 (our '
                                              'sets reach 1)')
                values.pop()
            if len(values) != len(order):
                raise reader.fail(number, f'term {set_name}: {parts[1]} takes '
                                          f'{len(order)} parameters ({" ".join(order)}) '
                                          'and an optional height 1')
            if set_name in current['sets']:
                raise reader.fail(number, f'term {_tok(set_name)} defined twice')
            if len(current['sets']) == MAX_SETS:
                raise reader.fail(number, f'more than {MAX_SETS} terms in one variable')
            current['sets'][set_name] = {'type': kind, **dict(zip(order, values))}
            reader.lines[f'{current_path}.sets.{set_name}'] = number
        else:
            out_extra[key] = (value, number)
    if engine_name is None:
        raise reader.fail(None, "no 'Engine: <name>' line")
    if not inputs:
        raise reader.fail(None, 'no InputVariable: at least one is needed')
    if output is None:
        raise reader.fail(None, 'no OutputVariable: exactly one is needed')
    if not block_seen or not rules:
        raise reader.fail(None, "no RuleBlock with 'rule:' lines")
    for var in (*inputs.values(), output):
        if var['universe'] is None:
            raise reader.fail(reader.lines[_path_of(var, inputs)],
                              "variable without 'range:'")
    lo, hi = output['universe']
    _expect(reader, out_extra, 'aggregation', ('Maximum',), required=True)
    defuzzifier = out_extra.get('defuzzifier')
    if defuzzifier is None:
        raise reader.fail(reader.lines['systems.S.output'],
                          "OutputVariable without 'defuzzifier: Centroid'")
    parts = defuzzifier[0].split()
    if not parts or parts[0] != 'Centroid' or len(parts) > 2 or (
            len(parts) == 2 and not parts[1].isdigit()):
        raise reader.fail(defuzzifier[1], f'defuzzifier {_tok(parts[0] if parts else "")}: '
                                          "allowed 'Centroid [<resolution>]' (ours is exact)")
    default = out_extra.get('default')
    if default is not None and default[0] != 'nan':
        value = reader.number(default[0], default[1], 'default')
        if value != 0.5 * (lo + hi):
            raise reader.fail(default[1], 'default: must be nan or the middle of the range '
                                          f'({_num(0.5 * (lo + hi))}): with no rule fired '
                                          'our engine outputs the middle')
    _expect(reader, out_extra, 'lock-previous', ('false',))
    connectives = {w.lower() for text, _ in rules for w in text.split()} & {'and', 'or'}
    _expect(reader, block, 'conjunction', ('Minimum',) if 'and' in connectives
            else ('Minimum', 'none', ''))
    _expect(reader, block, 'disjunction', ('Maximum',) if 'or' in connectives
            else ('Maximum', 'none', ''))
    _expect(reader, block, 'implication', ('Minimum',), required=True)
    _expect(reader, block, 'activation', ('General',))
    spec = {'inputs': inputs, 'output': output,
            'rules': [_fll_rule(reader, text, n, output['name']) for text, n in rules]}
    for k, (_, n) in enumerate(rules):
        reader.lines[f'systems.S.rules[{k}]'] = n
    return _build(reader, engine_name, spec)


def _path_of(var: dict[str, Any], inputs: dict[str, Any]) -> str:
    for name, spec in inputs.items():
        if spec is var:
            return f'systems.S.inputs.{name}'
    return 'systems.S.output'


def _expect(reader: _Reader, found: Mapping[str, tuple[str, int]], key: str,
            allowed: tuple[str, ...], required: bool = False) -> None:
    if key not in found:
        if required:
            raise reader.fail(None, f"no '{key}:' line; allowed: {', '.join(allowed)}")
        return
    value, number = found[key]
    if value not in allowed:
        shown = ', '.join(a for a in allowed if a) or 'none'
        raise reader.fail(number, f'{key}: {_tok(value)} is not supported; allowed: {shown}')


def _build(reader: _Reader, name: str, spec: dict[str, Any]) -> FuzzySystem:
    # The key paths were recorded under the placeholder system name S.
    reader.lines = {k.replace('systems.S', f'systems.{name}', 1): v
                    for k, v in reader.lines.items()}
    return reader.build(name, spec)


# ---------------------------------------------------------------------------------------------
# FIS import.

_FIS_SYSTEM_KEYS = ('Name', 'Type', 'Version', 'NumInputs', 'NumOutputs', 'NumRules',
                    'AndMethod', 'OrMethod', 'ImpMethod', 'AggMethod', 'DefuzzMethod',
                    'DisableStructuralChecks')
_FIS_METHODS = {'Type': 'mamdani', 'AndMethod': 'min', 'OrMethod': 'max', 'ImpMethod': 'min',
                'AggMethod': 'max', 'DefuzzMethod': 'centroid'}
_SECTION = re.compile(r'^\[(System|Input[1-9][0-9]*|Output[1-9][0-9]*|Rules)\]$')
_MF = re.compile(r"^MF([1-9][0-9]*)='([^']*)':'([^']*)',\[([^\]]*)\]$")
_RULE = re.compile(r'^([-0-9 ]+),([-0-9 ]+)\(([^)]*)\)\s*:\s*([0-9]+)$')


def _quoted(reader: _Reader, value: str, number: int, key: str) -> str:
    if len(value) < 2 or value[0] != "'" or value[-1] != "'":
        raise reader.fail(number, f"{key}: must be quoted, {key}='...'")
    return value[1:-1]


def _integer(reader: _Reader, value: str, number: int, key: str) -> int:
    if not value.isdigit() or len(value) > 6:
        raise reader.fail(number, f'{key}: must be a whole number (got {_tok(value)})')
    return int(value)


def from_fis(text: str, source: str = '<fis>') -> FuzzySystem:
    """Build one system from MATLAB FIS text; FuzzySystemError naming the line on any problem."""
    reader = _Reader(source, 'FIS')
    system: dict[str, tuple[str, int]] = {}
    variables: dict[str, dict[str, Any]] = {}   # section -> {Name, Range, NumMFs, MFs, line}
    rules: list[tuple[str, int]] = []
    section: Optional[str] = None
    sections: set[str] = set()
    for number, raw in enumerate(_check_text(reader, text), 1):
        line = raw.strip()
        if not line or line.startswith('%'):
            continue
        match = _SECTION.match(line)
        if match:
            section = match.group(1)
            if section in sections:
                raise reader.fail(number, f'section [{section}] given twice')
            sections.add(section)
            if section not in ('System', 'Rules'):
                variables[section] = {'line': number, 'MFs': {}}
            continue
        if line.startswith('['):
            raise reader.fail(number, 'unknown section; allowed: [System], [Input<k>], '
                                      '[Output1], [Rules]')
        if section is None:
            raise reader.fail(number, 'text before [System]')
        if section == 'Rules':
            rules.append((line, number))
            continue
        key, eq, value = line.partition('=')
        key, value = key.strip(), value.strip()
        if not eq:
            raise reader.fail(number, "must be '<key>=<value>'")
        if section == 'System':
            if key not in _FIS_SYSTEM_KEYS:
                raise reader.fail(number, f'unknown key {_tok(key)} in [System]; allowed: '
                                          f'{", ".join(_FIS_SYSTEM_KEYS)}')
            if key in system:
                raise reader.fail(number, f'{key} given twice')
            system[key] = (value, number)
            continue
        var = variables[section]
        mf = _MF.match(line)
        if mf:
            index = int(mf.group(1))
            if index in var['MFs']:
                raise reader.fail(number, f'MF{index} given twice')
            var['MFs'][index] = (mf.group(2), mf.group(3), mf.group(4), number)
            continue
        if key.startswith('MF'):
            raise reader.fail(number, "must read MF<k>='<name>':'<type>',[<parameters>]")
        if key not in ('Name', 'Range', 'NumMFs'):
            raise reader.fail(number, f'unknown key {_tok(key)} in [{section}]; allowed: '
                                      'Name, Range, NumMFs, MF<k>')
        if key in var:
            raise reader.fail(number, f'{key} given twice')
        var[key] = (value, number)
    if not system:
        raise reader.fail(None, 'no [System] section')
    for key in ('Name', 'Type', 'NumInputs', 'NumOutputs', 'NumRules'):
        if key not in system:
            raise reader.fail(None, f'[System] has no {key}')
    name = reader.name(_quoted(reader, *system['Name'], 'Name'), system['Name'][1],
                       'system name')
    for key, allowed in _FIS_METHODS.items():
        if key not in system:
            if key == 'Type':
                continue
            raise reader.fail(None, f"[System] has no {key}; allowed: {key}='{allowed}'")
        value, number = system[key]
        got = _quoted(reader, value, number, key)
        if got != allowed:
            raise reader.fail(number, f'{key}={_tok(got)} is not supported; allowed: '
                                      f"'{allowed}'")
    if 'Version' in system and system['Version'][0] not in ('2.0', '2'):
        raise reader.fail(system['Version'][1], 'Version: allowed 2.0')
    if 'DisableStructuralChecks' in system and system['DisableStructuralChecks'][0] not in (
            '0', 'false'):
        raise reader.fail(system['DisableStructuralChecks'][1],
                          'DisableStructuralChecks: allowed 0')
    n_in = _integer(reader, *system['NumInputs'], 'NumInputs')
    n_out = _integer(reader, *system['NumOutputs'], 'NumOutputs')
    n_rules = _integer(reader, *system['NumRules'], 'NumRules')
    for key, count, limit in (('NumInputs', n_in, MAX_INPUTS), ('NumRules', n_rules, MAX_RULES)):
        if count > limit:
            raise reader.fail(system[key][1], f'{key}={count}: at most {limit}')
    if n_out != 1:
        raise reader.fail(system['NumOutputs'][1], f'NumOutputs={n_out}: allowed 1 (one '
                                                   'output per system)')
    want = [f'Input{k}' for k in range(1, n_in + 1)] + ['Output1']
    for sec in variables:
        if sec not in want:
            raise reader.fail(variables[sec]['line'], f'section [{sec}] beyond NumInputs='
                                                      f'{n_in}, NumOutputs=1')
    for sec in want:
        if sec not in variables:
            raise reader.fail(None, f'no [{sec}] section (NumInputs={n_in})')
    specs: list[tuple[str, dict[str, Any], list[str]]] = []
    for sec in want:
        var = variables[sec]
        for key in ('Name', 'Range', 'NumMFs'):
            if key not in var:
                raise reader.fail(var['line'], f'[{sec}] has no {key}')
        vname = reader.name(_quoted(reader, *var['Name'], 'Name'), var['Name'][1],
                            'variable name')
        rng, rline = var['Range']
        bounds = rng[1:-1].replace(',', ' ').split()
        if not (rng.startswith('[') and rng.endswith(']')) or len(bounds) != 2:
            raise reader.fail(rline, 'Range: must be [<min> <max>]')
        universe = [reader.number(p, rline, 'Range') for p in bounds]
        count = _integer(reader, *var['NumMFs'], 'NumMFs')
        if count > MAX_SETS:
            raise reader.fail(var['NumMFs'][1], f'NumMFs={count}: at most {MAX_SETS}')
        if sorted(var['MFs']) != list(range(1, count + 1)):
            raise reader.fail(var['NumMFs'][1], f'NumMFs={count} but MF lines '
                                                f'{", ".join(map(str, sorted(var["MFs"])))}')
        path = 'systems.S.output' if sec == 'Output1' else f'systems.S.inputs.{vname}'
        reader.lines[path] = var['line']
        reader.lines[path + '.universe'] = rline
        sets: dict[str, Any] = {}
        order_names: list[str] = []
        for index in range(1, count + 1):
            set_name, fis_type, params, mline = var['MFs'][index]
            set_name = reader.name(set_name, mline, 'MF name')
            if set_name in sets:
                raise reader.fail(mline, f'MF name {_tok(set_name)} used twice')
            if fis_type not in _FIS_KIND:
                raise reader.fail(mline, f'MF type {_tok(fis_type)} is not supported; '
                                         f'allowed: {", ".join(_FIS_KIND)}')
            kind = _FIS_KIND[fis_type]
            order = KINDS[kind][3]
            values = [reader.number(p, mline, f'MF{index}')
                      for p in params.replace(',', ' ').split()]
            if len(values) != len(order):
                raise reader.fail(mline, f'MF{index}: {fis_type} takes {len(order)} '
                                         f'parameters [{" ".join(order)}]')
            sets[set_name] = {'type': kind, **dict(zip(order, values))}
            order_names.append(set_name)
            reader.lines[f'{path}.sets.{set_name}'] = mline
        specs.append((vname, {'universe': universe, 'sets': sets}, order_names))
    names = [s[0] for s in specs]
    if len(set(names)) != len(names):
        raise reader.fail(None, 'variable names must be unique')
    if len(rules) != n_rules:
        raise reader.fail(system['NumRules'][1], f'NumRules={n_rules} but {len(rules)} rule '
                                                 'lines')
    if not rules:
        raise reader.fail(None, 'no rules')
    out_name, out_spec, out_order = specs[-1]
    rule_texts = []
    for k, (line, number) in enumerate(rules):
        match = _RULE.match(line)
        if not match:
            raise reader.fail(number, "rule: must read '<input set indices>, <output set "
                                      "index> (<weight>) : <1|2>'")
        ants, outs = match.group(1).split(), match.group(2).split()
        if len(ants) != n_in or len(outs) != 1:
            raise reader.fail(number, f'rule: needs {n_in} input indices and 1 output index')
        weight = reader.number(match.group(3).strip(), number, 'rule weight')
        if weight != 1.0:
            raise reader.fail(number, 'rule weight: must be 1 (no weights in our engine)')
        connection = match.group(4)
        if connection not in ('1', '2'):
            raise reader.fail(number, 'rule connection: allowed 1 (and) or 2 (or)')
        clauses = []
        for (vname, _, order_names), token in zip(specs, ants):
            index = int(token) if token.lstrip('-').isdigit() else None
            if index is None or index < 0:
                raise reader.fail(number, 'rule: negated (NOT) or bad input index: allowed '
                                          '0 (unused) .. NumMFs')
            if index > len(order_names):
                raise reader.fail(number, f'rule: input index {index} beyond NumMFs of '
                                          f'{vname}')
            if index:
                clauses.append(f'{vname} is {order_names[index - 1]}')
        out_index = int(outs[0]) if outs[0].isdigit() else 0
        if not 1 <= out_index <= len(out_order):
            raise reader.fail(number, 'rule: output index must be 1 .. NumMFs of the output '
                                      '(no NOT, no empty consequent)')
        if not clauses:
            raise reader.fail(number, 'rule: uses no input')
        joiner = ' or ' if connection == '2' else ' and '
        rule_texts.append(f'if {joiner.join(clauses)} then {out_name} is '
                          f'{out_order[out_index - 1]}')
        reader.lines[f'systems.S.rules[{k}]'] = number
    spec = {'inputs': {n: s for n, s, _ in specs[:-1]},
            'output': {'name': out_name, **out_spec}, 'rules': rule_texts}
    return _build(reader, name, spec)


# ---------------------------------------------------------------------------------------------
# Files.

FORMATS: dict[str, tuple[str, Callable[[str, str], FuzzySystem]]] = {
    'fll': ('.fll', from_fll), 'fis': ('.fis', from_fis),
}


def format_of(path: str | os.PathLike[str]) -> str:
    """Format name from the file's extension: 'fll', 'fis' or 'yaml'; ValueError otherwise."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    for name, (suffix, _) in FORMATS.items():
        if ext == suffix:
            return name
    if ext in ('.yaml', '.yml'):
        return 'yaml'
    raise ValueError(f'{shown_path(os.fspath(path))}: unknown extension {_tok(ext)}; '
                     'allowed: .fll, .fis, .yaml, .yml')


def load_interchange_file(path: str | os.PathLike[str], kind: Optional[str] = None
                          ) -> FuzzySystem:
    """Read one FLL or FIS file (``kind`` or from the extension) into a system."""
    kind = kind or format_of(path)
    if kind not in FORMATS:
        raise ValueError(f'format {_tok(kind)}: allowed fll, fis')
    source, text = _read(path, kind.upper())
    return FORMATS[kind][1](text, source)


def export_text(system: FuzzySystem, kind: str, resolution: int = DEFAULT_RESOLUTION) -> str:
    """Return the system as text of ``kind`` ('fll' or 'fis')."""
    if kind == 'fll':
        return to_fll(system, resolution)
    if kind == 'fis':
        return to_fis(system)
    raise ValueError(f'format {_tok(kind)}: allowed fll, fis')
