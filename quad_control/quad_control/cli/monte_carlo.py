"""
``monte_carlo STUDY``: N random draws of a study's robustness set for given constants.

::

    monte_carlo study.yaml                                    # the scenarios' own constants
    monte_carlo study.yaml --params-file out/tune/x/tuned_parameters.yaml --draws 500
    monte_carlo study.yaml --set k1=0.2 --set k3=1.5 --worst 2 --rerun

Writes into ``--out`` (default ``out/monte_carlo/<study name>``): ``draws.jsonl`` (the
resumable results file: rerun the same command after a kill), ``report.md`` (success
rate by the study's ``success`` criteria, failures by criterion, worst cases),
``distributions.png``, ``results.json`` (every draw and its metrics) and the ``--worst``
highest-cost draws as scenario files with their drawn vehicle files; ``--rerun`` flies those
over DDS in lockstep and compares their metrics with the batch's. Exit 0; 2 for a bad study
or option (one line, before any work); 1 when a rerun differs.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from typing import Any, Optional, Sequence

from quad_msgs_util.cli.parser import OneLineErrorParser


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line (one-line errors, exit 2)."""
    parser = OneLineErrorParser(prog='monte_carlo', description=(
        "Fly N random draws of a study's robustness set on the batched core for given "
        'constants; success rate, distributions, worst cases as scenario files.'))
    parser.add_argument('study', help='study YAML file (robustness and success criteria)')
    parser.add_argument('--params-file', help='ROS 2 parameters file with the constants '
                        "(tune's tuned_parameters.yaml)")
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help="a tuned parameter's value (repeatable; overrides the file)")
    parser.add_argument('--draws', type=int, help="N draws (default: the study's)")
    parser.add_argument('--worst', type=int, default=3, metavar='K',
                        help='worst draws written as scenario files (default 3)')
    parser.add_argument('--rerun', action='store_true',
                        help='fly the worst cases over DDS and compare with the batch')
    parser.add_argument('--out', help='output directory (default out/monte_carlo/<study>)')
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--scheduler', metavar='ADDRESS', help='Dask scheduler (extra)')
    group.add_argument('--workers', type=int, metavar='N', help='local Dask cluster of N')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    args = parser.parse_args(argv)
    if args.draws is not None and not 1 <= args.draws <= 1_000_000:
        parser.error(f'--draws {args.draws}: must be 1..1000000 (N = 0 draws nothing)')
    if not 0 <= args.worst <= 100:
        parser.error(f'--worst {args.worst}: must be 0..100')
    return args


def _params_file_values(path: str, names: Sequence[str]) -> dict[str, float]:
    """Read the tuned names from a ``/**: ros__parameters`` file (nested or dotted keys)."""
    from quad_msgs_util.yaml_reader import read_yaml
    data = read_yaml(path, 'parameters', ValueError)
    if not isinstance(data, dict) or not data:
        raise ValueError(f'{path}: not a ROS 2 parameters file (node: ros__parameters: ...)')
    out: dict[str, float] = {}
    for node in data.values():
        params = node.get('ros__parameters') if isinstance(node, dict) else None
        if not isinstance(params, dict):
            raise ValueError(f'{path}: a node entry without ros__parameters')

        def walk(tree: dict, prefix: str) -> None:
            for key, value in tree.items():
                name = f'{prefix}{key}'
                if isinstance(value, dict):
                    walk(value, f'{name}.')
                elif name in names and isinstance(value, (int, float)) \
                        and not isinstance(value, bool):
                    out[name] = float(value)
        walk(params, '')
    return out


def constants(study: Any, args: argparse.Namespace) -> dict[str, float]:
    """Return the values flown: the scenarios' own, then the parameters file, then --set."""
    from quad_control.cli.tune import baseline_values
    values = baseline_values(study)
    if study.law == 'fuzzy' and args.params_file:
        raise ValueError("--params-file: the fuzzy law's scales are in the tuned fuzzy file; "
                         'give them with --set axis.var=VALUE')
    if args.params_file:
        values.update(_params_file_values(args.params_file, study.names))
    for item in args.set:
        name, sep, text = item.partition('=')
        if not sep or name not in study.names:
            raise ValueError(f'--set {item}: must be NAME=VALUE with NAME one of '
                             f'{", ".join(study.names)}')
        try:
            values[name] = float(text)
        except ValueError:
            raise ValueError(f'--set {item}: {text!r} is not a number') from None
    return values


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = parse_arguments(raw)
    from quad_control.study.study_file import load_study
    try:
        study = load_study(args.study)
        if study.robustness is None:
            raise ValueError(f'{args.study}: robustness: missing; monte_carlo draws from the '
                             'robustness set (robustness: {draws: N, inertia: ...})')
        if not study.success:
            raise ValueError(f'{args.study}: success: missing; give the criteria a draw '
                             'must meet (success: {step.roll.overshoot_pct: {max: 20}})')
        values = constants(study, args)
    except ValueError as error:
        sys.stderr.write(f'monte_carlo: {error}\n')
        return 2
    from quad_control.study.dask_runner import chunk_runner, DaskUnavailable
    from quad_control.study.results_file import ResultsFileError
    try:
        runner = chunk_runner(args.scheduler, args.workers)
    except DaskUnavailable as error:
        sys.stderr.write(f'monte_carlo: {error}\n')
        return 2
    try:
        return _run(study, values, args, runner,
                    'monte_carlo ' + ' '.join(shlex.quote(a) for a in raw))
    except ResultsFileError as error:
        sys.stderr.write(f'monte_carlo: {error}\n')
        return 2
    except KeyboardInterrupt:
        sys.stderr.write('\nmonte_carlo: interrupted; rerun the same command to resume\n')
        return 130
    finally:
        if runner is not None:
            runner.close()


def _run(study: Any, values: dict[str, float], args: argparse.Namespace, runner: Any,
         command: str) -> int:
    from pathlib import Path

    from quad_control.study.monte_carlo import (distribution_figure, monte_carlo,
                                                report_markdown, write_worst_cases)
    from quad_control.study.progress import LineProgress
    out = args.out or os.path.join('out', 'monte_carlo', study.name)
    os.makedirs(out, exist_ok=True)
    bar = LineProgress(f'monte_carlo {study.name}', None, enabled=not args.quiet)
    started = time.monotonic()
    result = monte_carlo(study, values, args.draws, runner,
                         lambda done, total: bar.update(done, f'of {total} batches'),
                         results_path=os.path.join(out, 'draws.jsonl'))
    wall = time.monotonic() - started
    bar.close(f'{len(result.draws)} draws in {wall:.1f} s: success rate '
              f'{result.success_rate:.1%}')
    worst = write_worst_cases(study, result, args.worst, out)
    figure = distribution_figure(study, result, Path(out) / 'distributions.png')
    checks = []
    if args.rerun:
        from quad_control.study.final_check import checked
        for case in worst:
            sys.stderr.write(f'monte_carlo: rerun over DDS: {os.path.basename(case["file"])}\n')
            name = os.path.splitext(os.path.basename(case['file']))[0]
            checks.append(checked(case['file'], os.path.join(out, 'rerun', name),
                                  predicted=case['metrics']))
            sys.stderr.write(f'monte_carlo: {checks[-1]["compared"]} metrics, largest gap '
                             f'{checks[-1]["largest_value_gap"]:.3g} (values), '
                             f'{checks[-1]["largest_time_gap"]:.3g} s (times): '
                             f'{"equal" if checks[-1]["ok"] else "DIFFERENT"}\n')
    with open(os.path.join(out, 'report.md'), 'w', encoding='utf8') as stream:
        stream.write(report_markdown(study, result, worst, figure, checks, command, wall))
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf8') as stream:
        json.dump({'study': study.name, 'values': values, 'success_rate': result.success_rate,
                   'draws': result.draws, 'costs': result.costs.tolist(),
                   'success': result.success.tolist(), 'failures': result.failures,
                   'metrics': result.metrics, 'worst': worst, 'wall_time': wall,
                   'reruns': checks}, stream, indent=2, default=_json_default)
    print(f'monte_carlo {study.name}: success rate {result.success_rate:.1%} of '
          f'{len(result.draws)} draws; report {os.path.join(out, "report.md")}')
    return 1 if any(not c['ok'] for c in checks) else 0


def _json_default(value: Any) -> Any:
    return None if isinstance(value, float) else str(value)


if __name__ == '__main__':
    sys.exit(main())
