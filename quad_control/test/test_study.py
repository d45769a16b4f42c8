"""
Tuning and Monte Carlo studies (issue #15): study-file errors, DE, resumability, worst cases.

Pure: the batched core and the analysis, no DDS (the DDS final check is
tests/integration/test_tune_final_check.py). Scenarios are 0.3-0.5 s so each test flies
a few dozen vehicles in well under a second of CPU.
"""

from dataclasses import replace
import json
import math
import os

import numpy as np
import pytest
from quad_control.simulation.scenario import load_scenario
from quad_control.study import evaluation
from quad_control.study.final_check import compare_metrics, predicted_metrics
from quad_control.study.monte_carlo import monte_carlo, write_worst_cases
from quad_control.study.results_file import candidate_key, ResultsFile, ResultsFileError
from quad_control.study.scenario_files import exact_degrees, parameters_mapping
from quad_control.study.study_file import load_study, METRICS, StudyError
from quad_control.study.tuner import tune
from quad_msgs_util.yaml_reader import load_yaml_file

STEP = """name: short_step
controller: lyapunov
duration: {duration}
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {{kind: step}}
"""
STUDY = """scenarios: [short_step.yaml]
parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}
cost: {step.roll.overshoot_pct: 1.0, errors.roll.ise: 100.0}
optimizer: {popsize: 3, maxiter: 3}
seed: 3
"""


def write_study(tmp_path, text=STUDY, duration=0.3, name='study.yaml'):
    """Write the short step scenario and a study file beside it; return the study path."""
    (tmp_path / 'short_step.yaml').write_text(STEP.format(duration=duration))
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD = [
    ('parameters: {k9: [0.1, 1]}', 'parameters.k9: unknown parameter of the lyapunov law; '
     'allowed: k1, k2, k3'),
    ('parameters: {k1: [0.5, 0.1]}', 'parameters.k1: [0.5, 0.1]: empty or inverted bound'),
    ('parameters: {k1: [0.1, 0.1]}', 'parameters.k1: [0.1, 0.1]: empty or inverted bound'),
    ('parameters: {k1: [0.1]}', 'parameters.k1: [0.1]: must be [low, high]'),
    ('parameters: {k1: [0.0, 1.0]}', 'parameters.k1: [0.0, 1.0]: must lie within [1e-06, '
     '100.0]'),
    ('cost: {step.roll.settle: 1.0}', 'cost.step.roll.settle: unknown metric'),
    ('cost: {errors.roll.ise: -1}', 'cost.errors.roll.ise: -1: must be a finite number in'),
    ('robustness: {draws: 0, inertia: {range: [0.7, 1.3]}}', 'robustness.draws: 0: must be '
     'an integer in [1, 1000000]'),
    ('robustness: {draws: 4}', 'robustness: names no member to draw'),
    ('robustness: {draws: 4, mass: {range: [0.9, 1.1]}}', 'robustness.mass: unknown key'),
    ('robustness: {draws: 4, inertia: {range: [1.3, 0.7]}}', 'robustness.inertia.range: '
     '[1.3, 0.7]: inverted'),
    ('robustness: {draws: 4, inertia: {range: [-0.1, 1.3]}}', 'robustness.inertia: a factor '
     'must stay > 0'),
    ('robustness: {draws: 4, aggregate: quantile, inertia: {normal: [1, 0.1]}}',
     'robustness.quantile: missing'),
    ('robustness: {draws: 4, inertia: {uniform: [0.7, 1.3]}}', 'robustness.inertia: '),
    ('success: {step.roll.overshoot_pct: {below: 3}}', 'success.step.roll.overshoot_pct: '),
    ('law: mpc', "law: 'mpc': must be one of lyapunov, fuzzy, lqr, pid, geometric"),
    ('seed: -1', 'seed: -1: must be an integer'),
    ('optimizer: {popsize: 0}', 'optimizer.popsize: 0: must be an integer in [1, 1000]'),
    ('optimizer: {strategy: best2bin}', 'optimizer.strategy: unknown key'),
    ('scenarios: [missing.yaml]', 'scenarios[0]: missing.yaml: no such scenario file'),
    ('colour: blue', 'colour: unknown key; allowed: name'),
]


@pytest.mark.parametrize('change,expected', BAD, ids=[b[1].split(':')[0] for b in BAD])
def test_bad_study_is_one_line_naming_the_key(tmp_path, change, expected):
    """Each mistake is refused at load time with one line: file, key, what is allowed."""
    lines = [line for line in STUDY.splitlines()
             if line.split(':')[0] != change.split(':')[0]]
    path = write_study(tmp_path, '\n'.join(lines + [change]) + '\n')
    with pytest.raises(StudyError) as caught:
        load_study(path)
    message = str(caught.value)
    assert '\n' not in message
    assert message.startswith(f'{path}: ')
    assert expected in message, message


def test_fuzzy_and_table_law_parameters(tmp_path):
    """The fuzzy law tunes <axis>.<e|e_dot|u> scales; lqr its table names."""
    study = load_study(write_study(tmp_path, STUDY.replace(
        'parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}',
        'law: fuzzy\nparameters: {roll.e: [0.5, 2.0], yaw.u: [0.5, 2.0]}')))
    assert study.law == 'fuzzy' and study.names == ('roll.e', 'yaw.u')
    with pytest.raises(StudyError, match=r'parameters.roll.k1: unknown parameter of the '
                       r'fuzzy law; allowed: roll.e, roll.e_dot, roll.u'):
        load_study(write_study(tmp_path, STUDY.replace(
            'parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}',
            'law: fuzzy\nparameters: {roll.k1: [0.5, 2.0]}'), name='f.yaml'))
    lqr = load_study(write_study(tmp_path, STUDY.replace(
        'parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}',
        'law: lqr\nparameters: {lqr.roll_q_angle: [1.0, 100.0]}'), name='l.yaml'))
    assert lqr.names == ('lqr.roll_q_angle',)


def test_every_catalogue_metric_is_what_the_batched_analysis_produces(tmp_path):
    """The metric names a study accepts are keys of the per-run analysis of a batched run."""
    study = load_study(write_study(tmp_path, duration=0.5))
    metrics = predicted_metrics(replace(study.scenarios[0], setpoint=(0.3, 0.2, 0.1)))
    groups = {m.split('.')[0] for m in METRICS}
    produced = {k for k in metrics if k.split('.')[0] in groups}
    step = {m for m in METRICS if m.split('.')[0] not in ('tracking', 'regulation')}
    assert step <= produced, sorted(step - produced)


def test_de_is_seeded_and_beats_the_paper_gains(tmp_path):
    """Two runs with one seed give one answer; it is below the paper's gains' cost."""
    study = load_study(write_study(tmp_path))
    first = tune(study, str(tmp_path / 'a.jsonl'), progress=False)
    second = tune(study, str(tmp_path / 'b.jsonl'), progress=False)
    assert first.x.tolist() == second.x.tolist() and first.cost == second.cost
    assert first.evaluations == 3 * 2 * (3 + 1)  # popsize x parameters x (1 + maxiter)
    costs = [c for _, c in first.evaluated]
    assert first.cost == min(costs)
    paper, _ = evaluation.evaluate(study, np.array([[0.05, 0.5]]))
    assert first.cost < paper[0]
    lo, hi = np.array(study.bounds).T
    assert np.all(first.x >= lo) and np.all(first.x <= hi)


class Killed(Exception):
    """Stands for a SIGKILL in the middle of a study."""


def test_killed_study_resumes_to_the_uninterrupted_result(tmp_path):
    """A study stopped after two generations resumes from its file to the same result."""
    study = load_study(write_study(tmp_path))
    whole = tune(study, str(tmp_path / 'whole.jsonl'), progress=False)
    path = str(tmp_path / 'cut.jsonl')

    def kill(batch):
        if batch == 3:
            raise Killed()
    with pytest.raises(Killed):
        tune(study, path, progress=False, on_batch=kill)
    with open(path, 'a') as stream:  # a line cut by the kill
        stream.write('{"key": "abc", "x": [0.1')
    resumed = tune(study, path, progress=False)
    assert resumed.x.tolist() == whole.x.tolist() and resumed.cost == whole.cost
    assert resumed.history == whole.history
    assert resumed.flown < whole.flown  # the first generations came from the file
    lines = open(path).read().splitlines()
    assert all(json.loads(line) for line in lines if not line.startswith('{"key": "abc"'))


def test_results_file_of_another_study_is_refused(tmp_path):
    """A results file keeps its study's digest: an edited study does not reuse it."""
    study = load_study(write_study(tmp_path))
    path = str(tmp_path / 'r.jsonl')
    ResultsFile(path, study.digest, study.names).add(
        [{'key': candidate_key(study.digest, [0.1, 1.0]), 'x': [0.1, 1.0], 'cost': 1.0}])
    assert ResultsFile(path, study.digest, study.names).get(
        candidate_key(study.digest, [0.1, 1.0]))['cost'] == 1.0
    edited = load_study(write_study(tmp_path, STUDY.replace('100.0', '10.0'), name='e.yaml'))
    assert edited.digest != study.digest
    with pytest.raises(ResultsFileError, match='results of another study'):
        ResultsFile(path, edited.digest, edited.names)


ROBUST = STUDY + """robustness:
  draws: 12
  aggregate: quantile
  quantile: 0.75
  inertia: {range: [0.7, 1.3]}
  resistance: {normal: [1.0, 0.05]}
  b: {range: [0.9, 1.1]}
  initial_roll_deg: {range: [-5.0, 5.0]}
  disturbance_x: {range: [-0.01, 0.01]}
  disturbance_window: [0.1, 0.05]
success: {step.roll.overshoot_pct: {max: 12.0}}
"""


def test_robust_cost_is_the_quantile_of_common_draws(tmp_path):
    """Every candidate meets the same seeded draws; the cost is their 0.75 quantile."""
    study = load_study(write_study(tmp_path, ROBUST))
    draws = evaluation.draw_set(study)
    assert draws == evaluation.draw_set(study) and len(draws) == 12
    assert len({d['inertia'] for d in draws}) == 12
    x = np.array([[0.05, 0.5], [0.2, 1.0]])
    costs, details = evaluation.evaluate(study, x)
    for i in range(2):
        per_draw = [evaluation.cost_of(m, study.cost, study.missing_penalty)
                    for m in details[i]]
        assert costs[i] == np.quantile(per_draw, 0.75)
    alone, _ = evaluation.evaluate(study, x[1:])
    assert alone[0] == costs[1]  # a vehicle's numbers do not depend on its batch


def test_worst_cases_reload_to_the_batch_numbers(tmp_path):
    """Written worst cases (scenario + drawn vehicle) fly, alone, to the batch's metrics."""
    study = load_study(write_study(tmp_path, ROBUST))
    result = monte_carlo(study, {'k1': 0.05, 'k3': 0.5})
    assert 0.0 <= result.success_rate <= 1.0 and len(result.costs) == 12
    assert all(s == (not f) for s, f in zip(result.success, result.failures))
    worst = write_worst_cases(study, result, 2, str(tmp_path / 'worst'))
    assert [w['cost'] for w in worst] == sorted(result.costs, reverse=True)[:2]
    for case in worst:
        scenario = load_scenario(case['file'])
        rows = compare_metrics(case['metrics'], predicted_metrics(scenario),
                               scenario.control_period)
        assert rows and all(r['gap'] == 0.0 for r in rows), [r for r in rows if r['gap']]


def test_parameters_file_and_exact_degrees():
    """The parameters file is /**: ros__parameters with nested table names; degrees exact."""
    mapping = parameters_mapping('lqr', {'lqr.roll_q_angle': 3.0})
    assert mapping == {'/**': {'ros__parameters': {'controller': 'lqr',
                                                   'lqr': {'roll_q_angle': 3.0}}}}
    rng = np.random.default_rng(1)
    for value in rng.uniform(-3.0, 3.0, 2000):
        radians = math.radians(float(value))
        assert math.radians(exact_degrees(radians)) == radians


def test_written_parameters_file_loads_as_ros_parameters(tmp_path):
    """The tuned file is read by the bounded YAML reader into the node's parameter names."""
    from quad_control.study.scenario_files import write_yaml
    path = write_yaml(str(tmp_path / 'p.yaml'),
                      parameters_mapping('lyapunov', {'k1': 0.123456789012345}), 'c')
    params = load_yaml_file(path)['/**']['ros__parameters']
    assert params == {'controller': 'lyapunov', 'k1': 0.123456789012345}
    assert os.path.getsize(path) < 500


def test_shared_reference_frequency_gives_the_plain_analysis(tmp_path):
    """The per-reference memo of the dominant frequency changes no metric of a run."""
    from quad_control.study.evaluation import ALL_RECORDS, vehicle_series
    from quad_control.simulation.batched_closed_loop import closed_loop_from_scenarios
    from quad_msgs_util.analysis.report import analyze_series, flatten
    from quad_msgs_util.vehicle_parameters import load_vehicle
    (tmp_path / 'track.yaml').write_text(
        'controller: lyapunov\nduration: 4.0\n'
        'trajectory: {amplitude_deg: [20.0, 0.0, 10.0], frequency: [0.5, 0.1, 0.3]}\n'
        'analysis: {kind: tracking, transient: 1.0}\n')
    scenario = load_scenario(str(tmp_path / 'track.yaml'))
    vehicle = load_vehicle(scenario.vehicle_file)
    loop = closed_loop_from_scenarios([scenario, replace(scenario, gains=(0.2, 0.2, 1.0))])
    log = loop.run(scenario.duration, record=ALL_RECORDS)
    for j in range(2):
        plain = analyze_series(vehicle_series(log, j), mode='tracking', transient=1.0,
                               voltage_limits=(vehicle.motor.voltage_min,
                                               vehicle.motor.voltage_max))
        fast = evaluation.scenario_metrics(vehicle_series(log, j), scenario, vehicle)
        expected = flatten({k: plain[k] for k in ('tracking', 'errors', 'effort',
                                                  'saturation') if plain.get(k)})
        assert fast == expected
        assert fast['tracking.roll.lag_phase'] is not None


def test_fuzzy_scales_are_written_back_as_a_fuzzy_file(tmp_path):
    """Tuned fuzzy scales become a rule-base file the controller loads: the scaled systems."""
    from quad_control.batched.fuzzy_lyapunov import scaled_controller_systems
    from quad_control.cli.tune import write_outputs
    from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
    study = load_study(write_study(tmp_path, STUDY.replace(
        'parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}',
        'law: fuzzy\nparameters: {roll.e: [0.5, 2.0], yaw.u: [0.5, 2.0]}')))
    files = write_outputs(study, {'roll.e': 1.5, 'yaw.u': 0.8}, str(tmp_path / 'out'))
    written = load_fuzzy_controller_file(files['tuned fuzzy rule base'])
    expected = scaled_controller_systems(load_fuzzy_controller_file(default_fuzzy_file()),
                                         {'roll': {'e': 1.5}, 'yaw': {'u': 0.8}})
    for axis in ('roll', 'pitch', 'yaw'):
        assert written[axis].inputs[0].universe == expected[axis].inputs[0].universe
        for e, e_dot in ((0.1, 0.2), (-0.3, 0.05), (0.02, -0.4)):
            assert written[axis].evaluate(e, e_dot) == expected[axis].evaluate(e, e_dot)
    assert written['roll'].inputs[0].universe != load_fuzzy_controller_file(
        default_fuzzy_file())['roll'].inputs[0].universe
    params = load_yaml_file(files['ROS 2 parameters file'])['/**']['ros__parameters']
    assert params == {'controller': 'fuzzy', 'fuzzy_file': files['tuned fuzzy rule base']}
    tuned = load_scenario(files['tuned scenario short_step'])
    assert tuned.controller == 'fuzzy' and tuned.fuzzy_file == files['tuned fuzzy rule base']


def test_final_check_takes_only_a_whole_bag(tmp_path):
    """Re-published lockstep samples are left out; a lost or a foreign sample is a problem."""
    from quad_control.study.final_check import bag_problems, drop_republished
    from quad_control.study.evaluation import ALL_RECORDS, vehicle_series
    from quad_control.simulation.batched_closed_loop import closed_loop_from_scenarios
    study = load_study(write_study(tmp_path))
    scenario = study.scenarios[0]
    log = closed_loop_from_scenarios([scenario]).run(scenario.duration, record=ALL_RECORDS)

    def bag(repeat=None, change=False, drop=None):
        series = vehicle_series(log, 0)
        for found in series.series.values():
            index = np.arange(len(found.t))
            if repeat is not None:
                index = np.insert(index, repeat + 1, repeat)
            if drop is not None:
                index = np.delete(index, drop)
            found.t, found.t_recv = found.t[index], found.t_recv[index]
            found.data = {k: v[index].copy() for k, v in found.data.items()}
            if change:
                for values in found.data.values():
                    values[repeat + 1] += 1.0
        return series

    assert bag_problems(bag(), scenario) == {}
    repeated = bag(repeat=70)
    assert bag_problems(repeated, scenario) and drop_republished(repeated) == 4
    assert bag_problems(repeated, scenario) == {}
    other = bag(repeat=70, change=True)
    assert drop_republished(other) == 0
    assert 'samples more than 150' in bag_problems(other, scenario)['attitude']
    assert bag_problems(bag(drop=10), scenario)['attitude'] == '1 of 150 samples missing'


def test_table_law_parameters_reach_the_batched_law(tmp_path):
    """An lqr study flies its table parameters: the cost is that of the scenario with them."""
    study = load_study(write_study(tmp_path, STUDY.replace(
        'parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}',
        'law: lqr\nparameters: {lqr.roll_q_angle: [1.0, 1000.0]}')))
    costs, details = evaluation.evaluate(study, np.array([[2.0], [500.0]]))
    assert costs[0] != costs[1]
    scenario = replace(study.scenarios[0], controller='lqr',
                       law_parameters={'lqr.roll_q_angle': 500.0})
    alone = predicted_metrics(scenario)
    assert details[1][0]['errors.roll.ise'] == alone['errors.roll.ise']


def test_killed_monte_carlo_resumes_to_the_same_numbers(tmp_path):
    """Draws are saved group by group; a run killed after one group resumes to the result."""
    study = load_study(write_study(tmp_path, ROBUST + 'batch_size: 5\n'))
    values = {'k1': 0.05, 'k3': 0.5}
    whole = monte_carlo(study, values)
    path = str(tmp_path / 'draws.jsonl')

    def kill(done, total):
        assert total == 3  # 12 draws in groups of 5
        if done == 1:
            raise Killed()
    with pytest.raises(Killed):
        monte_carlo(study, values, on_chunk=kill, results_path=path)
    groups = []
    resumed = monte_carlo(study, values, results_path=path,
                          on_chunk=lambda done, total: groups.append(total))
    assert groups == [2, 2]  # the 7 draws not saved, in groups of 5
    assert resumed.metrics == whole.metrics
    assert resumed.costs.tolist() == whole.costs.tolist()
    assert resumed.failures == whole.failures
    again = monte_carlo(study, values, results_path=path, on_chunk=lambda d, t: groups.append(t))
    assert groups == [2, 2] and again.metrics == whole.metrics  # all 12 from the file
    with pytest.raises(ResultsFileError):  # the draws of another study: refused
        monte_carlo(replace(study, seed=4, digest='other'), values, results_path=path)
