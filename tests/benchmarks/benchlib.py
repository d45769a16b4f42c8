"""
Shared helpers of the benchmarks run by ``run_all.py``: result rows, the table, the machine.

A benchmark module (``bench_plant.py``, ``bench_controllers.py``, ``bench_dds.py``,
``bench_recorder.py``) has ``collect(quick) -> {'rows': [...], 'details': {...}}`` and a
``main()`` that runs it standalone (``--quick``, ``--json PATH``) and prints its rows.

A row compares one metric of ours with the reference measured in the same run::

    ratio = speed of ours / speed of the reference   (> 1: ours is faster)

i.e. reference / ours for a time (lower is better) and ours / reference for a rate (higher
is better). ``result`` is PASS, FAIL, N/A (the reference or the value is missing, the target
cannot be judged) or '' (no target: the number is information).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import platform
import re
import statistics
import sys
from typing import Any, Callable, Optional, Sequence

REPO_ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ('quad_plant', 'quad_control', 'quad_msgs_util')
if str(REPO_ROOT / 'tests') not in sys.path:  # child_process.py, shared with the tests
    sys.path.append(str(REPO_ROOT / 'tests'))

from child_process import ChildProcess  # noqa: E402
import dds_profile  # noqa: E402

# Every benchmark's DDS stays on this host, its in-process nodes too (this module is imported
# before any benchmark initialises rclpy): our Fast DDS profile, shared memory + loopback UDP.
# QUAD_DDS_CONFINE=0 runs them without it, to measure what the profile costs.
dds_profile.confine(os.environ)


def use_source_tree() -> None:
    """Make the packages importable from a plain checkout (no install space sourced)."""
    for package in PACKAGES:
        try:
            __import__(package)
        except ImportError:
            sys.path.insert(0, str(REPO_ROOT / package))


# -- rows ------------------------------------------------------------------------------------
def row(key: str, metric: str, unit: str, ours: Optional[float],
        reference: Optional[float] = None, reference_name: str = '',
        lower_is_better: bool = True, target: str = '',
        check: Optional[Callable[[float, Optional[float]], bool]] = None,
        note: str = '') -> dict[str, Any]:
    """One result; ``check(ours, ratio)`` decides PASS/FAIL when there is a target."""
    ratio = None
    if _finite(ours) and _finite(reference) and ours > 0 and reference > 0:
        ratio = reference / ours if lower_is_better else ours / reference
    if not target:
        result = ''
    elif check is None or not _finite(ours):
        result = 'N/A'
    else:
        try:
            result = 'PASS' if check(ours, ratio) else 'FAIL'
        except TypeError:  # the check needs a ratio that is missing
            result = 'N/A'
    return {'key': key, 'metric': metric, 'unit': unit, 'ours': _clean(ours),
            'reference': _clean(reference), 'reference_name': reference_name,
            'lower_is_better': lower_is_better, 'ratio': _clean(ratio), 'target': target,
            'result': result, 'note': note}


def error_row(key: str, metric: str, message: str, target: str = '') -> dict[str, Any]:
    """Return a row for a benchmark that could not produce its number."""
    out = row(key, metric, '', None, target=target, note=message)
    out['result'] = 'ERROR' if target else ''
    return out


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _clean(value: Any) -> Any:
    """JSON-safe number (NaN and inf become None)."""
    return float(value) if _finite(value) else None


def median(values: Sequence[float]) -> float:
    """Median (NaN for no values)."""
    return statistics.median(values) if values else math.nan


def percentile(ordered: Sequence[float], fraction: float) -> float:
    """Nearest-rank percentile of sorted values (as the plant node computes it)."""
    if not ordered:
        return math.nan
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


# -- table -----------------------------------------------------------------------------------
def format_value(value: Optional[float], unit: str) -> str:
    """Short human form of a number with its unit."""
    if value is None:
        return 'n/a'
    magnitude = abs(value)
    if magnitude == 0:
        text = '0'
    elif magnitude >= 1e4:
        text = f'{value:,.0f}'
    elif magnitude >= 100:
        text = f'{value:.0f}'
    elif magnitude >= 10:
        text = f'{value:.1f}'
    elif magnitude >= 0.01:
        text = f'{value:.3g}' if magnitude < 1 else f'{value:.2f}'
    else:
        text = f'{value:.1e}'
    return f'{text} {unit}'.strip()


def format_ratio(ratio: Optional[float]) -> str:
    """Speed ratio as '123x' / '0.45x'."""
    if ratio is None:
        return 'n/a'
    return f'{ratio:.0f}x' if ratio >= 100 else f'{ratio:.2g}x' if ratio < 10 else \
        f'{ratio:.1f}x'


def table(rows: Sequence[dict[str, Any]]) -> str:
    """Aligned text table: metric, ours, reference, ratio, target, result."""
    header = ('metric', 'ours', 'reference', 'ratio', 'target', 'result')
    lines = []
    for r in rows:
        if r['reference'] is not None:
            ref = f'{format_value(r["reference"], r["unit"])} {r["reference_name"]}'.strip()
        elif r['reference_name']:
            ref = f'n/a ({r["reference_name"]})'
        else:
            ref = '-'
        ratio = format_ratio(r['ratio']) if r['ratio'] is not None else '-'
        lines.append((r['metric'], format_value(r['ours'], r['unit']), ref, ratio,
                      r['target'] or '-', r['result'] or 'info'))
    widths = [max(len(str(x[i])) for x in [header] + lines) for i in range(len(header))]
    right = {1, 3}

    def fmt(cells: Sequence[str]) -> str:
        return '  '.join(str(c).rjust(w) if i in right else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    out = [fmt(header), fmt(['-' * w for w in widths])]
    out += [fmt(cells) for cells in lines]
    return '\n'.join(out)


def notes(rows: Sequence[dict[str, Any]]) -> str:
    """Numbered notes of the rows that carry one."""
    return '\n'.join(f'  [{r["metric"]}] {r["note"]}' for r in rows if r.get('note'))


# -- machine ---------------------------------------------------------------------------------
def machine() -> dict[str, Any]:
    """CPU count, CPU model, Python, OS, load average, RMW."""
    model = ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.lower().startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = list(os.getloadavg())
    except OSError:
        load = []
    return {'nproc': os.cpu_count(), 'cpu_model': model or platform.processor() or 'unknown',
            'python': platform.python_version(),
            'implementation': platform.python_implementation(),
            'platform': platform.platform(), 'load_average': load,
            'rmw': os.environ.get('RMW_IMPLEMENTATION', '(default)')}


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as indented JSON (creating the directory)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, default=str) + '\n', encoding='utf-8')


def standalone(collect: Callable[[bool], dict[str, Any]], description: str,
               argv: Optional[Sequence[str]] = None) -> int:
    """CLI of one benchmark module: run ``collect``, print its rows, optionally write JSON."""
    import argparse
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument('--quick', action='store_true', help='shorter runs (development)')
    parser.add_argument('--json', metavar='PATH', help='write rows and details as JSON')
    parser.add_argument('--no-table', action='store_true', help='do not print the rows')
    args = parser.parse_args(argv)
    result = collect(args.quick)
    if not args.no_table:
        print(table(result['rows']))
        text = notes(result['rows'])
        if text:
            print(text)
    if args.json:
        write_json(args.json, result)
    return 0


# -- ROS processes ---------------------------------------------------------------------------
LOG_FORMAT = '[{severity}] [{time}] [{name}]: {message}'
LOG_LINE = re.compile(r'^\[(?P<severity>[A-Z]+)\] \[(?P<time>[0-9.]+)\] \[(?P<name>[^\]]*)\]: '
                      r'(?P<message>.*)$')


def ros_env(domain_id: int) -> dict[str, str]:
    """Environment of a ROS process: this host only, its own domain, unbuffered, stable logs."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    dds_profile.confine(env)  # the loopback + shared memory profile, unless QUAD_DDS_CONFINE=0
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_CONSOLE_OUTPUT_FORMAT'] = LOG_FORMAT
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    paths = [str(REPO_ROOT / p) for p in PACKAGES] + [str(REPO_ROOT / 'tests' / 'benchmarks')]
    env['PYTHONPATH'] = os.pathsep.join(p for p in [env.get('PYTHONPATH', '')] + paths if p)
    return env


def install_exe(package: str, name: str) -> str:
    """install/<package>/lib/<package>/<name>."""
    return str(REPO_ROOT / 'install' / package / 'lib' / package / name)


class Process(ChildProcess):
    """A child in its own session (tests/child_process.py), its CPU time sampled."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str]) -> None:
        super().__init__(name, argv, env, sample_cpu=True)

    def wait_for_line(self, pattern: str, timeout: float) -> Optional[str]:
        """Return the first line matching ``pattern``; None on timeout or when it ended."""
        return self.first_line(pattern, timeout)

    def wait(self, timeout: float) -> Optional[int]:
        """Exit code, or None when it is still running after ``timeout``."""
        return self.wait_exit(timeout)


def log_records(text: str) -> list[tuple[float, str, str]]:
    """(wall time [s], logger name, message) of every rcutils log line in ``text``."""
    out = []
    for line in text.splitlines():
        match = LOG_LINE.match(line.strip())
        if match:
            out.append((float(match['time']), match['name'], match['message']))
    return out
