"""
``tune STUDY``: optimise a law's constants on the batched core, check them over DDS.

::

    tune study.yaml --out out/tune             # DE, report, final check over DDS
    tune study.yaml --no-check --landscape 0   # optimisation only
    tune study.yaml --workers 2                # batches on a local Dask cluster
    tune study.yaml --scheduler tcp://host:8786

Writes into ``--out`` (default ``out/tune/<study name>``): ``evaluations.jsonl`` (the
resumable results file: rerun the same command after a kill), ``tuned_parameters.yaml``
(``controller_node --ros-args --params-file``), one tuned scenario file per study scenario
(``<scenario>_tuned.yaml``, ``run_scenario`` flies it), for the fuzzy law
``tuned_fuzzy.yaml`` (the scaled rule base), ``report.md`` with ``convergence.png`` and
``landscape.png``, ``result.json`` and ``final_check/`` (the DDS runs). Exit 0, 2 for a bad
study (one line, before any work), 1 when the final check finds a difference.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from typing import Any, Optional, Sequence

import numpy as np

from quad_msgs_util.cli.parser import OneLineErrorParser


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line (one-line errors, exit 2)."""
    parser = OneLineErrorParser(prog='tune', description=(
        'Tune a control law on the batched core (scipy differential evolution), write the '
        'gains as a ROS 2 parameters file and check them once over DDS.'))
    parser.add_argument('study', help='study YAML file (see quad_control.study.study_file)')
    parser.add_argument('--out', help='output directory (default out/tune/<study name>)')
    parser.add_argument('--landscape', type=int, default=9, metavar='N',
                        help='cost landscape on an N x N grid over the first two parameters '
                        '(0: none; default 9)')
    parser.add_argument('--no-check', action='store_true',
                        help='skip the final check over DDS')
    parser.add_argument('--composed', action='store_true',
                        help='final check with plant and controller in one process')
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--scheduler', metavar='ADDRESS',
                       help='run the batches on this Dask scheduler (optional extra)')
    group.add_argument('--workers', type=int, metavar='N',
                       help='run the batches on a local Dask cluster of N worker processes')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    args = parser.parse_args(argv)
    if args.landscape < 0 or args.landscape == 1 or args.landscape > 100:
        parser.error(f'--landscape {args.landscape}: must be 0 or 2..100')
    if args.workers is not None and not 1 <= args.workers <= 256:
        parser.error(f'--workers {args.workers}: must be 1..256')
    return args


def baseline_values(study: Any) -> dict[str, float]:
    """Return the untuned values of the tuned parameters: the first scenario's (the paper's)."""
    from quad_control.attitude_controller import TABLE_LAWS
    scenario = study.scenarios[0]
    out = {}
    for name in study.names:
        if study.law == 'lyapunov':
            out[name] = float(scenario.gains[('k1', 'k2', 'k3').index(name)])
        elif study.law == 'fuzzy':
            out[name] = 1.0
        else:
            specs = {s.name: s.default for s in TABLE_LAWS[study.law].PARAMETERS}
            out[name] = float(scenario.law_parameters.get(name, specs[name]))
    return out


def write_outputs(study: Any, values: dict[str, float], out: str) -> dict[str, str]:
    """Write the parameters file, the tuned scenario files and the fuzzy file; their paths."""
    from quad_control.study.evaluation import with_parameters
    from quad_control.study.scenario_files import parameters_mapping, write_case, write_yaml
    files: dict[str, str] = {}
    fuzzy_file = None
    os.makedirs(out, exist_ok=True)
    if study.law == 'fuzzy':
        from quad_control.batched.fuzzy_lyapunov import scaled_controller_systems
        from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
        from quad_control.fuzzy.interchange import systems_to_yaml
        template = study.scenarios[0].fuzzy_file or default_fuzzy_file()
        _, scales = with_parameters(study.scenarios[0], 'fuzzy', study.names,
                                    [values[n] for n in study.names])
        systems = scaled_controller_systems(load_fuzzy_controller_file(template), scales)
        fuzzy_file = os.path.abspath(os.path.join(out, 'tuned_fuzzy.yaml'))
        with open(fuzzy_file, 'w', encoding='utf8') as stream:
            stream.write(systems_to_yaml(systems, f'{os.path.basename(template)} with the '
                                         f'scales tuned by study {study.name}: {scales}'))
        files['tuned fuzzy rule base'] = fuzzy_file
    files['ROS 2 parameters file'] = write_yaml(
        os.path.join(out, 'tuned_parameters.yaml'),
        parameters_mapping(study.law, values, fuzzy_file),
        f'Tuned by `tune {study.path}` (study {study.name}).\n'
        'Use: controller_node --ros-args --params-file tuned_parameters.yaml')
    for scenario in study.scenarios:
        tuned, _ = with_parameters(scenario, study.law, study.names,
                                   [values[n] for n in study.names])
        if fuzzy_file is not None:
            from dataclasses import replace
            tuned = replace(tuned, fuzzy_file=fuzzy_file)
        files[f'tuned scenario {scenario.name}'] = write_case(
            out, f'{scenario.name}_tuned', tuned,
            comment=f'{scenario.name} with the constants tuned by study {study.name}')
    return files


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = parse_arguments(raw)
    from quad_control.study.results_file import ResultsFileError
    from quad_control.study.study_file import load_study, StudyError
    try:
        study = load_study(args.study)
    except (StudyError, ValueError) as error:
        sys.stderr.write(f'tune: {error}\n')
        return 2
    out = args.out or os.path.join('out', 'tune', study.name)
    runner = None
    try:
        from quad_control.study.dask_runner import chunk_runner, DaskUnavailable
        try:
            runner = chunk_runner(args.scheduler, args.workers)
        except DaskUnavailable as error:
            sys.stderr.write(f'tune: {error}\n')
            return 2
        return _run(study, args, out, runner, 'tune ' + ' '.join(shlex.quote(a) for a in raw))
    except ResultsFileError as error:
        sys.stderr.write(f'tune: {error}\n')
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f'\ntune: interrupted; rerun the same command to resume from '
                         f'{os.path.join(out, "evaluations.jsonl")}\n')
        return 130
    finally:
        if runner is not None:
            runner.close()


def _run(study: Any, args: argparse.Namespace, out: str, runner: Any, command: str) -> int:
    from pathlib import Path

    from quad_control.study.results_file import candidate_key, ResultsFile
    from quad_control.study.tune_report import (convergence_figure, landscape_figure,
                                                landscape_grid, report_markdown)
    from quad_control.study.tuner import CachedObjective, tune
    os.makedirs(out, exist_ok=True)
    results_path = os.path.join(out, 'evaluations.jsonl')
    result = tune(study, results_path, runner, progress=not args.quiet)
    values = result.parameters
    baseline = baseline_values(study)
    results = ResultsFile(results_path, study.digest, study.names)
    objective = CachedObjective(study, results, runner)
    names = study.names
    objective.costs(np.array([[baseline[n] for n in names]]))
    files = write_outputs(study, values, out)
    popsize_total = int(study.optimizer['popsize']) * len(names)
    files['convergence'] = convergence_figure(result, Path(out) / 'convergence.png',
                                              popsize_total)
    if args.landscape and len(names) >= 2:
        u, v, grid = landscape_grid(result, study.bounds, args.landscape)
        costs = objective.costs(grid)
        files['cost landscape'] = landscape_figure(
            u, v, costs, (names[0], names[1]), (values[names[0]], values[names[1]]),
            (baseline[names[0]], baseline[names[1]]), Path(out) / 'landscape.png')
    check = None
    failed = False
    if not args.no_check:
        from quad_control.study.final_check import checked
        check = []
        for scenario in study.scenarios:
            path = files[f'tuned scenario {scenario.name}']
            sys.stderr.write(f'tune: final check over DDS: {os.path.basename(path)}\n')
            c = checked(path, os.path.join(out, 'final_check', scenario.name),
                        composed=args.composed)
            check.append(c)
            failed |= not c['ok']
            sys.stderr.write(f'tune: {c["compared"]} metrics, largest gap '
                             f'{c["largest_value_gap"]:.3g} (values), '
                             f'{c["largest_time_gap"]:.3g} s (times): '
                             f'{"equal" if c["ok"] else "DIFFERENT"}\n')
    tuned_entry = results.get(candidate_key(study.digest, result.x))
    baseline_entry = results.get(candidate_key(study.digest, [baseline[n] for n in names]))
    report = os.path.join(out, 'report.md')
    with open(report, 'w', encoding='utf8') as stream:
        stream.write(report_markdown(study, result, baseline, tuned_entry, baseline_entry,
                                     files, check, command))
    with open(os.path.join(out, 'result.json'), 'w', encoding='utf8') as stream:
        json.dump({'study': study.name, 'parameters': values, 'cost': result.cost,
                   'baseline': baseline,
                   'baseline_cost': baseline_entry['cost'] if baseline_entry else None,
                   'generations': result.generations, 'evaluations': result.evaluations,
                   'flown': result.flown, 'wall_time': result.wall_time,
                   'history': result.history, 'files': files,
                   'final_check': check}, stream, indent=2, allow_nan=False)
    print(f'tuned {", ".join(f"{n} = {values[n]:.6g}" for n in names)}: cost '
          f'{result.cost:.6g} (baseline {baseline_entry["cost"]:.6g}); report {report}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
