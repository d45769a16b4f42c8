"""
``run_scenario --compare``: one scenario flown by several laws, one table, overlay figures.

Unit tests of the chattering definition (torque total variation per second) against signals
computed by hand, of the table's n/a rules (PID has no V; the geometric law's V is a total),
of the law override; then two short in-process comparisons through ``main`` (2 s of the
paper's step and tracking tasks) whose table, JSON, figures and summary report are checked
for every law and metric.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np
import pytest
from quad_control.cli import run_scenario as run_scenario_cli
from quad_control.simulation.scenario import load_scenario
from quad_msgs_util.analysis.comparison import comparison_markdown, comparison_table
from quad_msgs_util.analysis.effort_metrics import effort_metrics, total_variation_rate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIOS = os.path.join(ROOT, 'scenarios')


# -- chattering: one definition ------------------------------------------------------------------
def test_total_variation_rate_by_hand() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    u = np.array([0.0, 1.0, -1.0, 2.0, 2.0])
    # |1| + |-2| + |3| + |0| = 6 over 4 s
    assert total_variation_rate(t, u)[0] == pytest.approx(1.5, abs=1e-15)
    both = total_variation_rate(t, np.column_stack([u, -2.0 * u]))
    assert both == pytest.approx([1.5, 3.0], abs=1e-15)
    # from t = 2 on: |3| + |0| over 2 s
    assert total_variation_rate(t, u, t_start=2.0)[0] == pytest.approx(1.5, abs=1e-15)
    # a non-finite sample is left out: 0, 1, 2, 2 over 4 s -> (1 + 1 + 0) / 4
    gap = u.copy()
    gap[2] = np.nan
    assert total_variation_rate(t, gap)[0] == pytest.approx(0.5, abs=1e-15)
    assert math.isnan(total_variation_rate(t[:1], u[:1])[0])


def test_total_variation_rate_of_a_switching_torque() -> None:
    rate, amplitude = 500.0, 0.0313
    t = np.arange(1001) / rate
    flip = amplitude * np.where(np.arange(1001) % 2 == 0, 1.0, -1.0)
    assert total_variation_rate(t, flip)[0] == pytest.approx(2 * amplitude * rate, rel=1e-12)
    smooth = amplitude * np.sin(2 * np.pi * 1.0 * t)  # 2 periods: 4 A per period
    assert total_variation_rate(t, smooth)[0] == pytest.approx(4 * amplitude, rel=1e-4)
    force = np.zeros((len(t), 3))
    effort = effort_metrics(t, force, np.column_stack([smooth, 0 * t, flip]))
    assert effort['tau_z'].total_variation_rate == pytest.approx(2 * amplitude * rate)
    assert effort['tau_z'].rms == pytest.approx(amplitude)
    assert effort['thrust'].total_variation_rate == 0.0


# -- table rules ----------------------------------------------------------------------------------
def _run(fraction: float) -> dict[str, Any]:
    return {'step': {'roll': {'rise_time': 1.0, 'settling_time': 2.0, 'overshoot_pct': 3.0}},
            'tracking': {}, 'regulation': {'pitch': {'peak_error': 1e-6}},
            'effort': {a: {'rms': 0.1, 'peak': 0.2, 'total_variation_rate': 0.3}
                       for a in ('tau_x', 'tau_y', 'tau_z')},
            'saturation': {'time_saturated': 0.0},
            'lyapunov': {a: {'fraction_positive_rate': fraction}
                         for a in ('roll', 'pitch', 'yaw')}}


def test_table_says_n_a_where_a_law_has_no_v() -> None:
    runs = {'lqr': _run(0.1), 'pid': _run(0.0), 'geometric': _run(0.2)}
    table = comparison_table(runs, {'lqr': 'per_axis', 'pid': 'none', 'geometric': 'total'})
    rows = {row['key']: row for row in table['rows']}
    roll = rows['lyapunov.roll.fraction_positive_rate']
    assert roll['values'] == {'lqr': 0.1, 'pid': None, 'geometric': 0.2}
    assert set(roll['na']) == {'pid'}
    assert set(rows['lyapunov.yaw.fraction_positive_rate']['na']) == {'pid', 'geometric'}
    assert 'regulation.pitch.peak_error' not in rows  # moved by less than REGULATION_MIN
    text = comparison_markdown(table)
    assert '| dV/dt > 0, yaw [fraction of updates] | 0.1 | n/a | n/a |' in text
    assert '| roll settling time 2 % [s] | 2 | 2 | 2 |' in text
    with pytest.raises(ValueError, match='lyapunov layout'):
        comparison_table(runs, {'lqr': 'sideways'})


def test_law_override_drops_other_laws_parameters() -> None:
    scenario = load_scenario(os.path.join(SCENARIOS, 'large_step_60deg_geometric.yaml'))
    scenario = run_scenario_cli.dataclasses.replace(
        scenario, law_parameters={'geometric.k_r': 25.0, 'pid.roll_rate_p': 0.07})
    pid = run_scenario_cli.law_variant(scenario, 'pid')
    assert (pid.controller, pid.name) == ('pid', 'large_step_60deg_geometric__pid')
    assert dict(pid.law_parameters) == {'pid.roll_rate_p': 0.07}
    rest = run_scenario_cli.law_variant(scenario, 'fuzzy_from_rest')
    assert rest.controller == 'fuzzy' and dict(rest.law_parameters) == {}
    assert os.path.basename(rest.fuzzy_file) == 'fuzzy_lyapunov_from_rest.yaml'
    assert os.path.isfile(rest.fuzzy_file)
    assert run_scenario_cli.law_variant(scenario, 'fuzzy').fuzzy_file is None  # the paper's


def test_unknown_law_is_one_line_error(capsys: Any) -> None:
    with pytest.raises(SystemExit) as exit_info:
        run_scenario_cli.main(['--compare', 'lyapunov,bangbang', 'x.yaml'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'bangbang' is not a law" in err, err


# -- end to end, in-process -----------------------------------------------------------------------
def _compare(tmp_path: Any, scenario: str, laws: str) -> tuple[dict[str, Any], str]:
    out = tmp_path / 'out'
    code = run_scenario_cli.main(['--compare', laws, '--in-process', '--duration', '2',
                                  os.path.join(SCENARIOS, scenario), '--out', str(out)])
    assert code == 0
    name = scenario[:-len('.yaml')]
    root = out / f'compare_{name}'
    table = json.loads((root / 'comparison.json').read_text('utf8'))
    for figure in ('compare_attitude.png', 'compare_torque.png'):
        assert (root / figure).stat().st_size > 10_000, figure
    report = (out / 'report.md').read_text('utf8')
    assert '## Controller comparison' in report
    summary = json.loads((out / 'summary.json').read_text('utf8'))
    assert summary['comparisons'][name]['laws'] == laws.split(',')
    return table, report


def test_compare_step_in_process(tmp_path: Any) -> None:
    table, report = _compare(tmp_path, 'paper_roll_step_lyapunov.yaml', 'lyapunov,pid,lqr')
    assert table['laws'] == ['lyapunov', 'pid', 'lqr']
    rows = {row['key']: row for row in table['rows']}
    for key in ('step.roll.rise_time', 'step.roll.overshoot_pct', 'effort.tau_x.rms',
                'effort.tau_x.total_variation_rate', 'saturation.time_saturated'):
        assert all(rows[key]['values'][law] is not None for law in table['laws']), key
    assert 'step.roll.settling_time' in rows
    dvdt = rows['lyapunov.roll.fraction_positive_rate']
    assert dvdt['values']['lyapunov'] is not None and dvdt['values']['lqr'] is not None
    assert 'pid' in dvdt['na']
    assert '| metric | lyapunov | pid | lqr |' in report
    for label in ('roll rise time', 'roll overshoot', 'tau_x RMS', 'chattering',
                  'time in motor saturation', 'dV/dt > 0'):
        assert label in report, label


def test_compare_tracking_shows_the_fuzzy_yaw_chattering(tmp_path: Any) -> None:
    table, report = _compare(tmp_path, 'paper_tracking_lyapunov.yaml', 'fuzzy,geometric')
    rows = {row['key']: row for row in table['rows']}
    for axis in ('roll', 'yaw'):
        assert all(rows[f'tracking.{axis}.rms_error']['values'][law] is not None
                   for law in table['laws'])
    fuzzy_tv = rows['effort.tau_z.total_variation_rate']['values']['fuzzy']
    geometric_tv = rows['effort.tau_z.total_variation_rate']['values']['geometric']
    assert fuzzy_tv > 100 * geometric_tv
    assert any(note.startswith('fuzzy: tau_z chatters') for note in table['notes'])
    assert 'fuzzy: tau_z chatters' in report
    assert set(rows['lyapunov.pitch.fraction_positive_rate']['na']) == {'geometric'}
