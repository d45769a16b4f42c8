"""
``run_scenario``, the main job's runner, end to end on a short scenario.

The installed executable runs one 3 s roll step three ways: over DDS with the recorder, the
controller and the plant as three processes; over DDS with plant and controller composed in
one ``attitude_sim`` process; and in-process. Each records a bag and analyses it; the step
metrics of the three agree exactly (lockstep is deterministic), and the DDS bags hold every
control step.
"""

from __future__ import annotations

import json
import os
from typing import Any

import ros_processes

launcher = ros_processes.launcher  # fixture

SCENARIO = """\
name: short_roll_step
description: 3 s roll step to 10 deg, Lyapunov law (test)
controller: lyapunov
gains: [0.05, 0.05, 0.5]
duration: 3.0
setpoint_deg: [10.0, 0.0, 0.0]
analysis: {kind: step}
"""
STEPS = 1500  # 3 s at 500 Hz


def test_run_scenario_three_ways_gives_one_result(launcher: Any, install_exe: Any,
                                                  tmp_path: Any) -> None:
    scenario = tmp_path / 'short_roll_step.yaml'
    scenario.write_text(SCENARIO, encoding='utf-8')
    metrics = {}
    for how, options in (('processes', []), ('composed', ['--composed']),
                         ('in_process', ['--in-process'])):
        out = tmp_path / how
        process = launcher.run(f'run_scenario {how}', [
            install_exe('quad_control', 'run_scenario'), str(scenario), '--out', str(out),
            *options], timeout=180.0)
        assert process.proc.returncode == 0, process.describe()
        with open(os.path.join(out, 'short_roll_step', 'metrics.json'), encoding='utf-8') as f:
            run = json.load(f)['runs']['short_roll_step']
        metrics[how] = run['step']['roll']
        if how != 'in_process':
            assert run['topics']['imu'] == STEPS and run['topics']['motor_command'] == STEPS, \
                (how, run['topics'])
        print(f'{how}: overshoot {metrics[how]["overshoot_pct"]:.4f} %, rise '
              f'{metrics[how]["rise_time"]:.4f} s')
    for key in ('overshoot_pct', 'rise_time', 'peak_time', 'peak_value', 'final_value'):
        values = {how: m[key] for how, m in metrics.items()}
        assert len(set(values.values())) == 1, (key, values)
    assert metrics['processes']['overshoot_pct'] > 0.0
