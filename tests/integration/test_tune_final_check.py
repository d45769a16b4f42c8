"""
``tune`` end to end over DDS: the tuned gains flown once in lockstep equal the batched run.

A tiny study (a 3 s roll step, two gains, two DE generations, no landscape) through the
installed ``tune`` executable: the final check flies the tuned scenario file with the real
recorder, controller and plant processes and compares every metric with the batched core's
(time metrics to the sample, the others to 1e-9). The tuned ROS 2 parameters file is then
given to ``controller_node --ros-args --params-file``, which must start with those gains.
"""

from __future__ import annotations

import json
import re
from typing import Any

import ros_processes

launcher = ros_processes.launcher  # fixture

SCENARIO = """\
name: short_roll_step
controller: lyapunov
duration: 3.0
setpoint_deg: [10.0, 0.0, 0.0]
analysis: {kind: step}
"""
STUDY = """\
name: tiny_tune
scenarios: [short_roll_step.yaml]
parameters: {k1: [0.02, 0.5], k3: [0.1, 2.0]}
cost: {step.roll.overshoot_pct: 1.0, errors.roll.ise: 100.0}
optimizer: {popsize: 2, maxiter: 1}
seed: 7
"""


def test_tuned_gains_over_dds_equal_the_batched_prediction(launcher: Any, install_exe: Any,
                                                           tmp_path: Any) -> None:
    (tmp_path / 'short_roll_step.yaml').write_text(SCENARIO, encoding='utf-8')
    (tmp_path / 'study.yaml').write_text(STUDY, encoding='utf-8')
    out = tmp_path / 'out'
    process = launcher.run('tune', [install_exe('quad_control', 'tune'),
                                    str(tmp_path / 'study.yaml'), '--out', str(out),
                                    '--landscape', '0', '--quiet'], timeout=240.0)
    assert process.proc.returncode == 0, process.describe()
    result = json.loads((out / 'result.json').read_text(encoding='utf-8'))
    check = result['final_check'][0]
    print(f'final check: {check["compared"]} metrics, largest gaps '
          f'{check["largest_value_gap"]:.3g} (values), {check["largest_time_gap"]:.3g} s, '
          f'{check["dds_runs"]} DDS run(s)')
    assert check['ok'], [r for r in check['rows'] if not r['ok']]
    compared = {r['metric'] for r in check['rows']}
    assert {'step.roll.rise_time', 'step.roll.overshoot_pct', 'errors.roll.ise',
            'errors.roll.itae', 'effort.tau_x.total_variation_rate',
            'saturation.time_saturated'} <= compared
    assert check['largest_value_gap'] <= 1e-9
    gains = result['parameters']
    node = launcher.start('controller', [install_exe('quad_control', 'controller_node'),
                                         '--ros-args', '--params-file',
                                         str(out / 'tuned_parameters.yaml')])
    line = node.wait_for_line(r'gains k1=', 60.0)
    found = dict(re.findall(r'(k[123])=([0-9.e+-]+)', line))
    for name in ('k1', 'k3'):  # the node logs its gains with %g
        assert found[name] == f'{gains[name]:g}', (line, gains)
