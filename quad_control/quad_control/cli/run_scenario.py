"""
``ros2 run quad_control run_scenario``: fly scenarios, record bags, analyse, report.

Examples::

    run_scenario scenarios/paper_roll_step_lyapunov.yaml        # over DDS, lockstep
    run_scenario --paper --out out                               # the paper's scenarios
    run_scenario --all --in-process                              # no DDS, same physics
    run_scenario --paper --composed --out out                    # plant + controller in one
                                                                 # attitude_sim process
    run_scenario --compare lyapunov,fuzzy,pid,lqr,geometric \
        scenarios/paper_roll_step_lyapunov.yaml --out out          # one scenario, five laws

With ``--compare LAWS`` every scenario file given on the command line is flown once per law
(the law replaces the scenario's ``controller``; law parameters of other laws are dropped;
``fuzzy`` is the paper's rule base, ``fuzzy_from_rest`` our rule base that moves from rest),
each run in ``<out>/compare_<scenario>/<scenario>__<law>/`` by the same paths as a single run
(over DDS, ``--composed`` or ``--in-process``), and compared in
``<out>/compare_<scenario>/comparison.md`` / ``comparison.json`` with overlay figures
(quad_msgs_util.analysis.comparison). ``--paper``/``--all`` scenarios still run once each.

Each scenario writes ``<out>/<name>/`` (bag/, logs/, figures, report.md, metrics.json);
several scenarios also write ``<out>/report.md`` with the reproduction table.
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import json
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any, Optional, Sequence

from quad_control.attitude_controller import AttitudeController, LAWS, TABLE_LAWS
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.laws.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.laws.lyapunov import LyapunovLaw
from quad_control.laws.lyapunov_step_prediction import lyapunov_roll_step
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import load_scenario, Scenario, ScenarioError
from quad_control.simulation.scenario_runner import progress_bar, RunnerError, ScenarioRun
from quad_msgs_util.cli.parser import OneLineErrorParser
from quad_msgs_util.vehicle_parameters import load_vehicle, VehicleFileError
from quad_plant.simulation import Simulation

#: The scenarios of the paper's two figures, and the same tasks with the other law.
PAPER_SCENARIOS = ('paper_roll_step_lyapunov', 'paper_tracking_fuzzy',
                   'paper_roll_step_fuzzy', 'paper_tracking_lyapunov')
MARKER = '.quad_scenario_output'
#: ``--compare`` names beyond LAWS: (controller, fuzzy file name in the fuzzy config dir).
PSEUDO_LAWS = {'fuzzy_from_rest': ('fuzzy', 'fuzzy_lyapunov_from_rest.yaml')}
#: The laws ``make demo`` compares (tools/demo.sh).
COMPARE_NAMES = (*LAWS, *PSEUDO_LAWS)


def installed_scenario_dir() -> str:
    """
    Where --paper/--all look by default: share/quad_control/scenarios, whatever the cwd.

    Without an install (a plain checkout on PYTHONPATH) the repository's scenarios/ instead.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('quad_control'), 'scenarios')
    except (ImportError, LookupError, OSError):
        return str(Path(__file__).resolve().parents[3] / 'scenarios')


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options."""
    parser = OneLineErrorParser(prog='run_scenario', description=(
        'Run scenarios with the plant and controller nodes over DDS (lockstep by default), '
        'record a bag of each, analyse it and write figures and reports.'))
    parser.add_argument('scenarios', nargs='*', help='scenario YAML files')
    parser.add_argument('--paper', action='store_true',
                        help=f'the paper scenarios: {", ".join(PAPER_SCENARIOS)}')
    parser.add_argument('--all', action='store_true', help='every scenario in --scenario-dir')
    parser.add_argument('--scenario-dir', default=None,
                        help='where --paper/--all look (default: the installed '
                             'share/quad_control/scenarios)')
    parser.add_argument('--out', default='out', help='output directory (default out)')
    parser.add_argument('--in-process', action='store_true',
                        help='run plant and controller in this process (no DDS)')
    parser.add_argument('--realtime', action='store_true',
                        help='over DDS in real time instead of the scenario time mode')
    parser.add_argument('--composed', action='store_true',
                        help='plant and controller in one attitude_sim process (faster)')
    parser.add_argument('--compare', metavar='LAWS', type=_law_list,
                        help='fly each scenario FILE once per law of the comma-separated list '
                        f'({", ".join(COMPARE_NAMES)}) and compare them')
    parser.add_argument('--compare-in-process', action='store_true',
                        help='run the --compare runs in-process even when the others go over '
                        'DDS (lockstep DDS runs give the same numbers; make demo uses it)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='shorten (or lengthen) every scenario to S seconds of sim time')
    args = parser.parse_args(argv)
    if not (args.scenarios or args.paper or args.all):
        parser.error('give scenario files, --paper or --all')
    if args.compare and not args.scenarios:
        parser.error('--compare needs scenario files to compare the laws on')
    if args.compare_in_process and not args.compare:
        parser.error('--compare-in-process needs --compare')
    if args.duration is not None and not 0.0 < args.duration <= 3600.0:
        parser.error(f'--duration {args.duration:g}: must be > 0 and <= 3600 s')
    return args


def _law_list(text: str) -> list[str]:
    """Parse ``--compare``: comma-separated law names, each known, no repeats."""
    names = [name.strip() for name in text.split(',') if name.strip()]
    bad = [name for name in names if name not in COMPARE_NAMES]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f'{bad[0] if bad else text!r} is not a law; allowed: {", ".join(COMPARE_NAMES)}')
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f'{text!r}: a law is named twice')
    return names


def law_variant(scenario: Scenario, law: str) -> Scenario:
    """
    Return ``scenario`` flown by ``law`` (a name of COMPARE_NAMES), renamed ``<name>__<law>``.

    The law replaces ``controller``; law parameters of other laws are dropped; ``fuzzy`` is
    the paper's rule base and ``fuzzy_from_rest`` ours, whatever file the scenario named;
    paper reference values stay only on the law the scenario was written for.
    """
    controller, fuzzy_name = PSEUDO_LAWS.get(law, (law, None))
    fuzzy_file = None
    if fuzzy_name is not None:
        fuzzy_file = os.path.join(os.path.dirname(default_fuzzy_file()), fuzzy_name)
    same = controller == scenario.controller and fuzzy_file == scenario.fuzzy_file
    return dataclasses.replace(
        scenario, name=f'{scenario.name}__{law}', controller=controller, fuzzy_file=fuzzy_file,
        description=f'{scenario.description} [compared: {law}]',
        law_parameters={key: value for key, value in scenario.law_parameters.items()
                        if key.startswith(f'{controller}.')},
        paper=scenario.paper if same else {})


def lyapunov_layout(controller: str) -> str:
    """How the law publishes V: 'per_axis', 'total' or 'none' (its class attribute)."""
    kinds = {'lyapunov': LyapunovLaw, 'fuzzy': FuzzyLyapunovLaw, **TABLE_LAWS}
    return str(kinds[controller].lyapunov_layout)


def with_duration(scenario: Scenario, duration: Optional[float]) -> Scenario:
    """Return ``scenario`` with another duration (``--duration``); transient clipped to it."""
    if duration is None:
        return scenario
    return dataclasses.replace(scenario, duration=duration,
                               transient=min(scenario.transient, duration / 2.0))


def scenario_paths(args: argparse.Namespace, positional: bool = True,
                   listed_only: bool = False) -> list[str]:
    """
    Scenario files named by the arguments, in order, without repeats.

    ``positional=False`` leaves out the files given as arguments (with --compare they are
    compared instead); ``listed_only`` returns only those.
    """
    paths = list(args.scenarios) if positional or listed_only else []
    if (args.paper or args.all) and not listed_only:
        scenario_dir = args.scenario_dir or installed_scenario_dir()
        if not os.path.isdir(scenario_dir):
            raise ScenarioError(f'{scenario_dir}: no scenario directory (use '
                                '--scenario-dir)')
        if args.paper:
            paths += [os.path.join(scenario_dir, f'{name}.yaml')
                      for name in PAPER_SCENARIOS]
        if args.all:
            paths += sorted(glob.glob(os.path.join(scenario_dir, '*.yaml')))
    unique: list[str] = []
    for path in paths:
        if os.path.normpath(path) not in map(os.path.normpath, unique):
            unique.append(path)
    return unique


def prepare_outdir(outdir: str) -> None:
    """Create ``outdir``; replace it only if it holds an earlier run of this tool."""
    if os.path.exists(outdir):
        if not os.path.exists(os.path.join(outdir, MARKER)):
            raise RunnerError(f'{outdir} exists and is not an earlier run_scenario output; '
                              'not overwriting it (choose another --out)')
        shutil.rmtree(outdir)
    os.makedirs(outdir)
    with open(os.path.join(outdir, MARKER), 'w', encoding='utf-8') as marker:
        marker.write('written by run_scenario; the directory is replaced on the next run\n')


def run_in_process(scenario: Scenario, bag_path: str) -> None:
    """Fly the scenario in this process and write the same topics to a bag."""
    from quad_control.simulation.closed_loop_bag import write_log_bag
    simulation = Simulation(load_vehicle(scenario.vehicle_file), scenario.mode,
                            scenario.physics_step, scenario.initial_attitude,
                            realism=scenario.realism, imu_rate=scenario.control_rate)
    if scenario.disturbance is not None:
        from quad_plant.disturbance import DisturbanceSchedule
        simulation.disturbances = DisturbanceSchedule([scenario.disturbance])
    controller = AttitudeController(load_vehicle(scenario.controller_vehicle_file),
                                    scenario.controller, scenario.gains,
                                    fuzzy_file=scenario.fuzzy_file,
                                    law_parameters=scenario.law_parameters)
    started = time.monotonic()

    def progress(done: int, total: int) -> None:
        if done % max(total // 50, 1) == 0 or done == total:
            progress_bar(done / total, time.monotonic() - started)

    log = run_closed_loop(simulation, controller, scenario.references(), scenario.duration,
                          scenario.control_period, on_step=progress)
    write_log_bag(log, bag_path)


def analyse(scenario: Scenario, bag_path: str, outdir: str,
            figures: bool = True) -> dict[str, Any]:
    """Metrics, figures (unless ``figures`` is False) and report of one scenario."""
    from quad_msgs_util.analysis import analyze_bags
    motor = load_vehicle(scenario.controller_vehicle_file).motor
    paper = {'paper': dict(scenario.paper)} if scenario.paper else None
    results = analyze_bags([bag_path], outdir, paper, labels=[scenario.name],
                           mode=scenario.analysis, transient=scenario.transient,
                           voltage_limits=(motor.voltage_min, motor.voltage_max),
                           title=f'{scenario.name}: {scenario.description}',
                           figures=figures, imu_noise=_imu_noise(scenario))
    if scenario.controller == 'fuzzy' and figures:
        from quad_control.fuzzy.surface_figure import write_surface_figure
        systems = load_fuzzy_controller_file(scenario.fuzzy_file or default_fuzzy_file())
        results['figures']['fuzzy_surfaces'] = write_surface_figure(
            systems, os.path.join(outdir, 'fuzzy_surfaces.png'))
    return results


def _imu_noise(scenario: Scenario) -> Optional[dict[str, float]]:
    """Return the realism IMU's Kalibr densities when its noise is on (for the Allan figure)."""
    imu = scenario.realism.imu
    if not imu.noisy:
        return None
    return {key: getattr(imu, key) for key in ('gyroscope_noise_density', 'gyroscope_random_walk',
                                               'accelerometer_noise_density',
                                               'accelerometer_random_walk')}


def run_one(scenario: Scenario, out_root: str, in_process: bool,
            realtime: bool, composed: bool = False, figures: bool = True) -> dict[str, Any]:
    """Run, record and analyse one scenario; return its analysis results."""
    outdir = os.path.join(out_root, scenario.name)
    prepare_outdir(outdir)
    bag_path = os.path.join(outdir, 'bag')
    how = 'in-process' if in_process else ('realtime' if realtime else scenario.time_mode)
    if composed and not in_process:
        how += ', attitude_sim'

    sys.stderr.write(f'{scenario.name}: {scenario.description} [{how}, '
                     f'{scenario.duration:g} s]\n')
    started = time.monotonic()
    if in_process:
        run_in_process(scenario, bag_path)
    else:
        ScenarioRun(scenario, outdir, lockstep=False if realtime else None,
                    progress=progress_bar, composed=composed).run()
    wall = time.monotonic() - started
    sys.stderr.write(f'\n  done in {wall:.1f} s wall; analysing {bag_path}\n')
    results = analyse(scenario, bag_path, outdir, figures)
    results['wall_time'] = wall
    results['how'] = how
    return results


def run_comparison(scenario: Scenario, laws: Sequence[str], out_root: str, in_process: bool,
                   realtime: bool, composed: bool = False) -> dict[str, Any]:
    """
    Fly ``scenario`` once per law by :func:`run_one` and compare the runs.

    Writes ``<out_root>/compare_<name>/`` (one run directory per law, comparison.md,
    comparison.json, overlay figures); returns the comparison (see
    quad_msgs_util.analysis.comparison.compare_bags) with 'how', 'dir' and per-law 'runs'.
    """
    from quad_msgs_util.analysis.comparison import compare_bags
    root = os.path.join(out_root, f'compare_{scenario.name}')
    prepare_outdir(root)
    bags: dict[str, str] = {}
    layouts: dict[str, str] = {}
    walls: dict[str, float] = {}
    metrics: dict[str, Any] = {}
    how = ''
    for law in laws:
        variant = law_variant(scenario, law)
        # per-run figures left out: the comparison's overlays show every run
        results = run_one(variant, root, in_process, realtime, composed, figures=False)
        bags[law] = os.path.join(root, variant.name, 'bag')
        layouts[law] = lyapunov_layout(variant.controller)
        walls[law] = results['wall_time']
        metrics[law] = results['runs'][variant.name]
        how = results['how']
    motor = load_vehicle(scenario.controller_vehicle_file).motor
    table = compare_bags(bags, root, layouts, scenario=scenario.name, mode=scenario.analysis,
                         transient=scenario.transient,
                         voltage_limits=(motor.voltage_min, motor.voltage_max), runs=metrics)
    table.update(how=how, dir=root, wall_time=walls, duration=scenario.duration,
                 description=scenario.description)
    return table


def comparison_section(comparisons: dict[str, dict[str, Any]], out_root: str) -> list[str]:
    """Lines of the report's 'Controller comparison' section (tables and figure links)."""
    lines = ['## Controller comparison', '',
             'Each scenario flown by every law on the same plant (the law replaces the '
             "scenario's `controller`); full per-run reports in each scenario's compare_ "
             'directory.', '']
    for name, table in comparisons.items():
        how = table['how']
        lines += [f'### {name}: {table["description"]}', '',
                  f'{len(table["laws"])} runs of {table["duration"]:g} s, {how}'
                  + (' (in-process: the same plant and controller code without DDS; over '
                     'DDS in lockstep the runs are bit-identical, tests/integration/'
                     'test_lockstep_equivalence.py)' if how == 'in-process' else '')
                  + f'; simulation wall time {sum(table["wall_time"].values()):.1f} s '
                  '(analysis not included).', '',
                  table['markdown']]
        for figure, path in table['figures'].items():
            rel = os.path.relpath(path, out_root)
            lines += [f'![{name} {figure}]({rel})', '']
    return lines


def _metric(results: dict[str, Any], name: str, key: str) -> Optional[float]:
    """Return a flattened metric such as step.roll.overshoot_pct of one run."""
    node: Any = results['runs'][name]
    for part in key.split('.'):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node if isinstance(node, (int, float)) else None


def _fmt(value: Optional[float], digits: int = 3) -> str:
    """Format a number for a Markdown table."""
    return '–' if value is None else f'{value:.{digits}g}'


def summary_report(done: dict[str, tuple[Scenario, dict[str, Any]]], out_root: str,
                   command: str,
                   comparisons: Optional[dict[str, dict[str, Any]]] = None) -> str:
    """Write <out>/report.md: reproduction table, comparisons, per-scenario metrics, figures."""
    lines = ['# Quadrotor attitude control: scenario report', '',
             f'Command: `{command}`', '']
    step = done.get('paper_roll_step_lyapunov')
    if step is not None:
        scenario, results = step
        predicted = lyapunov_roll_step(load_vehicle(scenario.controller_vehicle_file),
                                       scenario.gains[0])
        name = scenario.name
        rows = [('overshoot [%]', 'step.roll.overshoot_pct', 17.0, predicted.overshoot_pct),
                ('settling time, 2 % [s]', 'step.roll.settling_time', 23.0,
                 predicted.settling_time),
                ('rise time, 10-90 % [s]', 'step.roll.rise_time', None, predicted.rise_time),
                ('steady-state error [rad]', 'step.roll.steady_state_error', None, 0.0)]
        lines += ['## Reproduction: roll step, Lyapunov law (paper Fig. 2)', '',
                  '| metric | paper | closed form (small angle, instant motors) | ours (full '
                  f'model, {results["how"]}) |', '|---|---|---|---|']
        for label, key, paper, closed in rows:
            lines.append(f'| {label} | {_fmt(paper)} | {_fmt(closed)} | '
                         f'{_fmt(_metric(results, name, key))} |')
        lines += ['', f"Closed form: phi'' + b1 k1 phi' + phi = phi_d with b1 = l/Ixx, "
                  f'damping ratio {predicted.damping_ratio:.3f}, natural frequency 1 rad/s. '
                  'See README, "Why the step differs from the paper".', '']
    track = done.get('paper_tracking_fuzzy')
    if track is not None:
        scenario, results = track
        name = scenario.name
        lines += ['## Reproduction: tracking, fuzzy-Lyapunov law (paper Fig. 3)', '',
                  '| axis | paper | RMS error [deg] | max error [deg] | lag [s] |',
                  '|---|---|---|---|---|']
        notes = {'roll': '"high accuracy"', 'pitch': '(not shown; held at 0 here)',
                 'yaw': '"not smooth"'}
        for axis in ('roll', 'pitch', 'yaw'):
            rms = _metric(results, name, f'tracking.{axis}.rms_error')
            worst = _metric(results, name, f'tracking.{axis}.max_error')
            lag = _metric(results, name, f'tracking.{axis}.lag_xcorr')
            lines.append(f'| {axis} | {notes[axis]} | '
                         f'{_fmt(None if rms is None else rms * 57.29577951308232)} | '
                         f'{_fmt(None if worst is None else worst * 57.29577951308232)} | '
                         f'{_fmt(lag)} |')
        lines.append('')
    if comparisons:
        lines += comparison_section(comparisons, out_root)
    if done:
        lines += ['## All scenarios', '',
                  '| scenario | how | wall [s] | roll overshoot [%] | roll settling [s] | '
                  'roll RMS err [deg] | yaw RMS err [deg] | saturated [s] | report |',
                  '|---|---|---|---|---|---|---|---|---|']
    for name, (scenario, results) in done.items():
        roll_rms = _metric(results, name, 'tracking.roll.rms_error')
        yaw_rms = _metric(results, name, 'tracking.yaw.rms_error')
        lines.append(
            f'| {name} | {results["how"]} | {results["wall_time"]:.1f} | '
            f'{_fmt(_metric(results, name, "step.roll.overshoot_pct"))} | '
            f'{_fmt(_metric(results, name, "step.roll.settling_time"))} | '
            f'{_fmt(None if roll_rms is None else roll_rms * 57.29577951308232)} | '
            f'{_fmt(None if yaw_rms is None else yaw_rms * 57.29577951308232)} | '
            f'{_fmt(_metric(results, name, "saturation.time_saturated"))} | '
            f'[{name}/report.md]({name}/report.md) |')
    if done:
        lines += ['', '## Figures', '']
    for name, (scenario, results) in done.items():
        for figure, path in results['figures'].items():
            if figure in ('step_roll', 'tracking', 'lyapunov', 'fuzzy_surfaces'):
                rel = os.path.relpath(path, out_root)
                lines += [f'### {name}: {figure}', '', f'![{name} {figure}]({rel})', '']
    report = os.path.join(out_root, 'report.md')
    with open(report, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    with open(os.path.join(out_root, 'summary.json'), 'w', encoding='utf-8') as stream:
        summary: dict[str, Any] = {
            name: {'scenario': scenario.path, 'how': results['how'],
                   'wall_time': results['wall_time'], 'metrics': results['runs'][name]}
            for name, (scenario, results) in done.items()}
        if comparisons:
            summary['comparisons'] = {
                name: {key: table[key] for key in ('laws', 'layouts', 'rows', 'notes', 'how',
                                                   'wall_time', 'json', 'figures')}
                for name, table in comparisons.items()}
        json.dump(summary, stream, indent=2)
    return report


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    from quad_msgs_util.analysis import BagReadError
    raw = list(sys.argv[1:] if argv is None else argv)
    args = parse_arguments(raw)
    try:
        single = scenario_paths(args, positional=not args.compare)
        scenarios = [with_duration(load_scenario(path), args.duration) for path in single]
        compared = ([with_duration(load_scenario(path), args.duration)
                     for path in scenario_paths(args, listed_only=True)]
                    if args.compare else [])
        os.makedirs(args.out, exist_ok=True)
        done: dict[str, tuple[Scenario, dict[str, Any]]] = {}
        for scenario in scenarios:
            done[scenario.name] = (scenario, run_one(scenario, args.out, args.in_process,
                                                     args.realtime, args.composed))
            print(f'{scenario.name}: {done[scenario.name][1]["report"]}')
        comparisons: dict[str, dict[str, Any]] = {}
        for scenario in compared:
            comparisons[scenario.name] = run_comparison(
                scenario, args.compare, args.out, args.in_process or args.compare_in_process,
                args.realtime, args.composed)
            print(f'{scenario.name}: comparison {comparisons[scenario.name]["report"]}')
        if len(done) > 1 or args.paper or comparisons:
            command = 'run_scenario ' + ' '.join(raw)
            print(f'report: {summary_report(done, args.out, command, comparisons)}')
        return 0
    except (ScenarioError, VehicleFileError, RunnerError, BagReadError, OSError) as error:
        print(f'\nerror: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('\ninterrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    raise SystemExit(main())
