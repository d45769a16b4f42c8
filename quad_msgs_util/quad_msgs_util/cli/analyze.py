"""
``analyze``: metrics, figures and a Markdown report for one or several bags.

Examples::

    analyze run1                                  # -> run1_analysis/{report.md,metrics.json,*.png}
    analyze lyapunov_step fuzzy_step -o cmp --labels Lyapunov,Fuzzy --step
    analyze run1 --tracking --transient 2 --voltage-limits 0 12
    analyze run1 --paper-reference paper.json     # {"paper": {"step.roll.settling_time": 1.2}}

Bad input gives a one-line error and a non-zero exit code.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any, Sequence

from quad_msgs_util.cli.parser import OneLineErrorParser


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``analyze``."""
    p = OneLineErrorParser(prog='analyze', description='Analyse attitude-control bags.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories or .mcap/.db3 files')
    p.add_argument('-o', '--outdir', help='output directory (default: <first bag>_analysis)')
    g = p.add_mutually_exclusive_group()
    g.add_argument('--mode', choices=('auto', 'step', 'tracking'), default='auto')
    g.add_argument('--step', dest='mode', action='store_const', const='step',
                   help='step-response metrics (same as --mode step)')
    g.add_argument('--tracking', dest='mode', action='store_const', const='tracking',
                   help='tracking metrics (same as --mode tracking)')
    p.add_argument('--labels', help='comma-separated run labels, one per bag')
    p.add_argument('--transient', type=float, default=1.0, metavar='S',
                   help='tracking: skip the first S seconds (default 1)')
    p.add_argument('--voltage-limits', type=float, nargs=2, metavar=('VMIN', 'VMAX'),
                   help='motor voltage limits for the time in saturation')
    p.add_argument('--namespace', help='namespace of the topics (default: detected)')
    p.add_argument('--paper-reference', metavar='FILE',
                   help='JSON or YAML {column: metrics} of reference values (SI units)')
    p.add_argument('--title', default='Attitude control report')
    p.add_argument('--no-figures', action='store_true', help='skip the figures')
    return p


def load_reference(path: str) -> dict[str, Any]:
    """Load paper reference values from a JSON or YAML file."""
    text = Path(path).read_text('utf8')
    if path.endswith(('.yaml', '.yml')):
        import yaml
        data = yaml.safe_load(text)
    else:
        data = json.loads(text)
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError('paper reference must map column labels to metric dicts')
    return data


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``analyze``; return the exit code."""
    p = build_parser()
    a = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    labels = [x.strip() for x in a.labels.split(',')] if a.labels else None
    if labels is not None and len(labels) != len(a.bags):
        p.error(f'--labels has {len(labels)} names for {len(a.bags)} bags')
    if a.transient < 0:
        p.error('--transient must be >= 0')
    if a.voltage_limits and not a.voltage_limits[0] < a.voltage_limits[1]:
        p.error('--voltage-limits needs VMIN < VMAX')
    from quad_msgs_util.analysis.bag_series import BagReadError
    from quad_msgs_util.analysis.report import analyze_bags

    try:
        reference = load_reference(a.paper_reference) if a.paper_reference else None
    except (OSError, ValueError) as err:
        sys.stderr.write(f'analyze: error: cannot load {a.paper_reference}: '
                         f'{" ".join(str(err).split())}\n')
        return 1
    first = Path(a.bags[0])
    stem = first.stem if first.is_file() else first.name
    outdir = Path(a.outdir) if a.outdir else Path(f'{stem}_analysis')
    try:
        res = analyze_bags(
            a.bags, outdir, reference, labels=labels, mode=a.mode, transient=a.transient,
            voltage_limits=tuple(a.voltage_limits) if a.voltage_limits else None,
            namespace=a.namespace, title=a.title, figures=not a.no_figures)
    except BagReadError as err:
        sys.stderr.write(f'analyze: error: {err}\n')
        return 1
    except OSError as err:
        sys.stderr.write(f'analyze: error: {err}\n')
        return 1
    print(f'wrote {res["report"]}, {res["metrics"]} and {len(res["figures"])} figures')
    for label, m in res['runs'].items():
        modes = ', '.join(f'{k}: {v}' for k, v in m['axis_mode'].items()) or 'no reference'
        print(f'  {label}: {m["message_count"]} messages; {modes}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
