"""
FLL (fuzzylite) and FIS (MATLAB) export and import of our Mamdani systems.

pyfuzzylite is the independent reference for FLL (GPL-3: a test-only dependency, never
imported by the packages; checked below). It integrates the centroid with ``resolution``
rectangles, so outputs are compared to within one rectangle of the output range.
"""

import os
import random
import subprocess
import sys

import fuzzylite as fl   # pyfuzzylite (requirements/test.txt): GPL-3, tests only
import numpy as np
import pytest
from quad_control.fuzzy import default_fuzzy_file, FuzzySystemError, load_fuzzy_controller_file
from quad_control.fuzzy import interchange
from quad_control.fuzzy.interchange import (from_fis, from_fll, load_interchange_file,
                                            systems_to_yaml, to_fis, to_fll)
from quad_control.fuzzy.system_file import parse_fuzzy_systems
import yaml


RESOLUTION = 200   # fuzzylite's rectangles; pure-Python fuzzylite costs ~6 ms per evaluation


@pytest.fixture(scope='module')
def paper():
    return load_fuzzy_controller_file(default_fuzzy_file())


@pytest.fixture
def exact_fuzzylite(monkeypatch):
    """Return pyfuzzylite without its comparison tolerance (7.x drops strengths < 1e-5)."""
    lib = getattr(fl, 'lib', None)
    if lib is not None and hasattr(lib, 'abs_tolerance'):
        monkeypatch.setattr(lib, 'abs_tolerance', 0.0)
    settings = getattr(fl, 'settings', None)
    if settings is not None and hasattr(settings, 'atol'):
        monkeypatch.setattr(settings, 'atol', 0.0)
    return fl


def _fl_output(engine, name, e, e_dot):
    engine.input_variable('e').value = e
    engine.input_variable('e_dot').value = e_dot
    engine.process()
    return float(np.asarray(engine.output_variable(name).value).reshape(-1)[0])


def _points(rng, n):
    """Random points within and beyond the universes, a tenth of them on e_dot = 0."""
    out = []
    for _ in range(n):
        e, d = rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3)
        out.append((e, 0.0 if rng.random() < 0.1 else d))
    return out


@pytest.mark.parametrize('axis', ['roll', 'yaw'])   # pitch is roll (a YAML alias)
def test_exported_fll_agrees_with_pyfuzzylite(paper, exact_fuzzylite, axis):
    system = paper[axis]
    engine = exact_fuzzylite.FllImporter().from_string(to_fll(system, RESOLUTION))
    lo, hi = system.output_range
    step = (hi - lo) / RESOLUTION
    worst = 0.0
    for e, d in _points(random.Random(13), 120):
        ours, fired = system.evaluate_detailed(e, d)
        theirs = _fl_output(engine, 'u', e, d)
        assert fired or ours == 0.5 * (lo + hi)   # exported 'default:' is our midpoint
        worst = max(worst, abs(theirs - ours))
        assert abs(theirs - ours) <= step, (e, d, ours, theirs)
    assert worst > 0.0   # a real, independent integration


def test_fuzzylite_nan_where_no_rule_fires(paper, exact_fuzzylite):
    """With fuzzylite's 'default: nan': NaN exactly where our engine reports fired=False."""
    system = paper['roll']
    text = to_fll(system, RESOLUTION).replace('  default: 0\n', '  default: nan\n')
    assert 'default: nan' in text
    engine = exact_fuzzylite.FllImporter().from_string(text)
    points = _points(random.Random(5), 60) + [(0.3, 0.0), (-0.7, 0.0), (1.5, 0.0)]
    nan_seen = 0
    for e, d in points:
        ours, fired = system.evaluate_detailed(e, d)
        theirs = _fl_output(engine, 'u', e, d)
        if np.isnan(theirs):
            nan_seen += 1
            assert not fired and ours == 0.0, (e, d)   # documented: the midpoint
        else:
            assert fired and abs(theirs - ours) <= 0.2 / RESOLUTION
    assert nan_seen >= 3
    # and our importer reads fuzzylite's default 'nan' back as the same system
    assert from_fll(text, 'x.fll').evaluate(0.3, 0.2) == system.evaluate(0.3, 0.2)


def test_reads_fll_written_by_fuzzylite(paper, monkeypatch):
    """The FllExporter of fuzzylite (full precision) gives back a bit-identical system."""
    lib = getattr(fl, 'lib', None)
    if lib is not None and hasattr(lib, 'decimals'):
        monkeypatch.setattr(lib, 'decimals', 17)
    settings = getattr(fl, 'settings', None)
    if settings is not None and hasattr(settings, 'decimals'):
        monkeypatch.setattr(settings, 'decimals', 17)
    for axis in ('roll', 'yaw'):
        text = fl.FllExporter().to_string(fl.FllImporter().from_string(to_fll(paper[axis])))
        back = from_fll(text, 'fuzzylite.fll')
        for e, d in _points(random.Random(3), 200):
            assert back.evaluate(e, d) == paper[axis].evaluate(e, d)


@pytest.mark.parametrize('axis', ['roll', 'pitch', 'yaw'])
def test_round_trips(paper, axis):
    system = paper[axis]
    fll, fis = to_fll(system), to_fis(system)
    from_l, from_s = from_fll(fll, 'a.fll'), from_fis(fis, 'a.fis')
    assert to_fll(from_l) == fll                       # FLL -> ours -> FLL
    assert to_fis(from_s) == fis                       # FIS -> ours -> FIS
    assert to_fis(from_l) == fis    # FIS keeps no clause order: FIS -> FLL lists inputs in order
    for e, d in _points(random.Random(7), 300):        # ours -> X -> ours: same numbers
        y = system.evaluate(e, d)
        assert from_l.evaluate(e, d) == y and from_s.evaluate(e, d) == y
    # ... and the YAML written from an imported system loads as the same system
    data = yaml.safe_load(systems_to_yaml({axis: from_s}))
    again = parse_fuzzy_systems(data, 'x.yaml')[axis]
    assert to_fis(again) == fis


def test_paper_yaw_fis_text(paper):
    """Follow the layout of MATLAB: gaussmf parameters [sigma mean], rules by set index."""
    text = to_fis(paper['yaw'])
    assert "MF2='zero':'gaussmf',[0.025 0]" in text
    assert "MF2='negative_small':'gaussmf',[0.01 -0.03125]" in text
    assert '\n[Rules]\n3 2, 5 (1) : 1\n2 2, 4 (1) : 1\n' in text
    assert "DefuzzMethod='centroid'" in text and "Type='mamdani'" in text


MATLAB_STYLE = """\
[System]
Name='tipper'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='service'
Range=[0 10]
NumMFs=3
MF1='poor':'gaussmf',[1.5 0]
MF2='good':'gaussmf',[1.5 5]
MF3='excellent':'gaussmf',[1.5 10]

[Input2]
Name='food'
Range=[0 10]
NumMFs=2
MF1='rancid':'trapmf',[0 0 1 3]
MF2='delicious':'trapmf',[7 9 10 10]

[Output1]
Name='tip'
Range=[0 30]
NumMFs=3
MF1='cheap':'trimf',[0 5 10]
MF2='average':'trimf',[10 15 20]
MF3='generous':'trimf',[20 25 30]

[Rules]
1 1, 1 (1) : 2
2 0, 2 (1) : 1
3 2, 3 (1) : 2
"""

TIPPER_YAML = """
systems:
  tipper:
    inputs:
      service:
        universe: [0, 10]
        sets:
          poor: {type: gaussmf, mean: 0, sigma: 1.5}
          good: {type: gaussmf, mean: 5, sigma: 1.5}
          excellent: {type: gaussmf, mean: 10, sigma: 1.5}
      food:
        universe: [0, 10]
        sets:
          rancid: {type: trapmf, a: 0, b: 0, c: 1, d: 3}
          delicious: {type: trapmf, a: 7, b: 9, c: 10, d: 10}
    output:
      name: tip
      universe: [0, 30]
      sets:
        cheap: {type: trimf, a: 0, b: 5, c: 10}
        average: {type: trimf, a: 10, b: 15, c: 20}
        generous: {type: trimf, a: 20, b: 25, c: 30}
    rules:
      - if service is poor or food is rancid then tip is cheap
      - if service is good then tip is average
      - if service is excellent or food is delicious then tip is generous
"""


def test_matlab_tipper_reads_as_the_same_system_and_round_trips():
    """Read the tipper example (or-rules, an unused input '0', trimf) as MATLAB writes it."""
    system = from_fis(MATLAB_STYLE, 'tipper.fis')
    reference = parse_fuzzy_systems(yaml.safe_load(TIPPER_YAML), 'tipper.yaml')['tipper']
    rng = random.Random(11)
    for _ in range(300):
        x = (rng.uniform(-1, 11), rng.uniform(-1, 11))
        assert system.evaluate(*x) == reference.evaluate(*x)
    assert to_fis(system) == MATLAB_STYLE
    assert to_fis(from_fll(to_fll(system), 't.fll')) == MATLAB_STYLE
    # Windows line ends and comma-separated parameters read the same
    odd = MATLAB_STYLE.replace('[1.5 5]', '[1.5, 5]').replace('\n', '\r\n')
    assert to_fis(from_fis(odd, 'tipper.fis')) == MATLAB_STYLE


def _fail(text, kind='fll'):
    with pytest.raises(FuzzySystemError) as info:
        (from_fll if kind == 'fll' else from_fis)(text, f'bad.{kind}')
    message = str(info.value)
    assert '\n' not in message
    return message


def _line_of(text, needle):
    return next(k for k, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize('old, new, expected', [
    ('term: zero Gaussian 0 0.025', 'term: zero Bell 0 0.025 2', "term type 'Bell' is not"),
    ('term: zero Gaussian 0 0.025', 'term: zero Gaussian 0 0.025 0.5', 'height must be 1'),
    ('term: zero Gaussian 0 0.025', 'term: zero Gaussian 0 -0.025', 'sigma: must be > 0'),
    ('term: zero Gaussian 0 0.025', 'term: zero Gaussian 0 x', "'x' is not a number"),
    ('term: zero Gaussian 0 0.025', 'term: zero Gaussian 0 inf', 'must be finite'),
    ('implication: Minimum', 'implication: AlgebraicProduct', "'AlgebraicProduct' is not"),
    ('conjunction: Minimum', 'conjunction: AlgebraicProduct', 'allowed: Minimum'),
    ('aggregation: Maximum', 'aggregation: AlgebraicSum', 'allowed: Maximum'),
    ('defuzzifier: Centroid 1000', 'defuzzifier: Bisector 1000', "'Centroid"),
    ('default: 0', 'default: 0.05', 'must be nan or the middle'),
    ('lock-previous: false', 'lock-previous: true', 'allowed: false'),
    ('  enabled: true\n  range: -1 1\n  lock-range: true\n  term: negative Trapezoid',
     '  enabled: false\n  range: -1 1\n  lock-range: true\n  term: negative Trapezoid',
     'enabled: must be true'),
    ('rule: if e_dot is positive and e is zero then u is negative',
     'rule: if e_dot is positive and e is very zero then u is negative', "hedge 'very'"),
    ('rule: if e_dot is positive and e is zero then u is negative',
     'rule: if e_dot is positive and e is zero then u is negative with 0.5', 'weight'),
    ('rule: if e_dot is positive and e is zero then u is negative',
     'rule: if e_dot is positive and e is zero then u is negative and u is zero',
     'several consequents'),
    ('rule: if e_dot is positive and e is zero then u is negative',
     'rule: if e_dot is positive and e is tiny then u is negative', "unknown set 'tiny'"),
    ('  lock-range: true\n  aggregation', '  colour: blue\n  aggregation', "unknown key 'colour'"),
])
def test_bad_fll_names_the_line(paper, old, new, expected):
    good = to_fll(paper['roll'])
    assert old in good
    bad = good.replace(old, new, 1)
    message = _fail(bad)
    assert expected in message, message
    needle = new.split('\n')[0].strip() if 'enabled' not in new else 'enabled: false'
    assert f'line {_line_of(bad, needle)}:' in message, message
    assert message.startswith('bad.fll: FLL line ')


@pytest.mark.parametrize('old, new, expected', [
    ("MF2='zero':'gaussmf',[0.025 0]", "MF2='zero':'gbellmf',[1 2 0]", "'gbellmf' is not"),
    ("MF2='zero':'gaussmf',[0.025 0]", "MF2='zero':'gaussmf',[0.025]", 'takes 2 parameters'),
    ("AndMethod='min'", "AndMethod='prod'", "AndMethod='prod' is not supported"),
    ("AggMethod='max'", "AggMethod='probor'", 'is not supported'),
    ("DefuzzMethod='centroid'", "DefuzzMethod='bisector'", 'is not supported'),
    ("Type='mamdani'", "Type='sugeno'", "Type='sugeno'"),
    ('NumOutputs=1', 'NumOutputs=2', 'allowed 1'),
    ('3 2, 1 (1) : 1', '-3 2, 1 (1) : 1', 'negated (NOT)'),
    ('3 2, 1 (1) : 1', '3 2, 1 (0.5) : 1', 'weight: must be 1'),
    ('3 2, 1 (1) : 1', '3 2, 7 (1) : 1', 'output index'),
    ('3 2, 1 (1) : 1', '3 2 1 (1) : 1', 'rule: must read'),
    ("Name='e_dot'", "Name='e dot'", 'must be an identifier'),
    ('Range=[-0.1 0.1]', 'Range=[0.1 -0.1]', 'must have lo < hi'),
    ('NumRules=6', 'NumRules=7', 'but 6 rule lines'),
])
def test_bad_fis_names_the_line(paper, old, new, expected):
    good = to_fis(paper['roll'])
    assert old in good
    bad = good.replace(old, new, 1)
    message = _fail(bad, 'fis')
    assert expected in message, message
    assert f'line {_line_of(bad, new)}:' in message, message


def test_messages_do_not_echo_the_file(paper, tmp_path):
    """A long or odd offending token is named by kind, never quoted; the rest never appears."""
    secret = 'S3cr3t' * 12
    good = to_fll(paper['roll'])
    message = _fail(good.replace('Gaussian 0 0.025', f'{secret} 0 0.025'))
    assert secret not in message and '<str>' in message
    message = _fail(good + f'  # {secret}\n  bogus: {secret}\n')
    assert secret not in message and 'S3cr3t' not in message
    fis = to_fis(paper['roll']).replace("Name='e'", f"Name='{secret}'")
    message = _fail(fis, 'fis')
    assert secret not in message


def test_files_are_checked_like_yaml_files(paper, tmp_path):
    path = tmp_path / 'roll.fll'
    path.write_text(to_fll(paper['roll']))
    assert load_interchange_file(path).evaluate(0.2, 0.3) == paper['roll'].evaluate(0.2, 0.3)
    big = tmp_path / 'big.fll'
    big.write_text('#' * (interchange.MAX_BYTES + 1))
    with pytest.raises(FuzzySystemError, match='must be at most'):
        load_interchange_file(big)
    os.mkdir(tmp_path / 'dir.fis')
    with pytest.raises(FuzzySystemError, match='a directory: must be a regular file'):
        load_interchange_file(tmp_path / 'dir.fis')
    fifo = tmp_path / 'pipe.fll'
    os.mkfifo(fifo)
    with pytest.raises(FuzzySystemError, match='a FIFO: must be a regular file'):
        load_interchange_file(fifo)
    binary = tmp_path / 'bin.fis'
    binary.write_bytes(b'[System]\n\xff\xfe')
    with pytest.raises(FuzzySystemError, match='not UTF-8'):
        load_interchange_file(binary)
    with pytest.raises(ValueError, match='unknown extension'):
        load_interchange_file(tmp_path / 'x.txt')


def test_pyfuzzylite_is_not_imported_at_run_time():
    """GPL-3 pyfuzzylite stays a test-only reference: the package never imports it."""
    code = ('import sys, quad_control.fuzzy.interchange, quad_control.cli.fuzzy_convert, '
            'quad_control.laws.fuzzy_lyapunov; '
            "print(any(m.split('.')[0] in ('fuzzylite', 'pyfuzzylite') for m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == 'False'


def test_size_bounds(paper):
    """A file may not make the engine compile without bound (the YAML files hold 2,000 nodes)."""
    fll = to_fll(paper['roll'])
    rule = '  rule: if e_dot is positive and e is zero then u is negative\n'
    message = _fail(fll + rule * interchange.MAX_RULES)
    assert f'more than {interchange.MAX_RULES} rules' in message
    terms = ''.join(f'  term: t{k} Triangle -1 0 1\n' for k in range(interchange.MAX_SETS))
    message = _fail(fll.replace('  lock-range: true\n', '  lock-range: true\n' + terms, 1))
    assert f'more than {interchange.MAX_SETS} terms' in message
    fis = to_fis(paper['roll'])
    assert 'NumRules=1001: at most 1000' in _fail(fis.replace('NumRules=6', 'NumRules=1001'),
                                                  'fis')
    assert 'NumMFs=101: at most 100' in _fail(fis.replace('NumMFs=3', 'NumMFs=101', 1), 'fis')
