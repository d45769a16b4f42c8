"""
Benchmark of the pure-Python Mamdani engine against scikit-fuzzy's control module.

Prints numbers only (no pass/fail): load time, microseconds per evaluation of one system and
of the three attitude axes (roll, pitch, yaw: one call each), and scikit-fuzzy's control
module on the same roll system at several universe resolutions, with the speed ratio and the
accuracy of each resolution against the exact centroid.

Usage: python tests/benchmarks/bench_fuzzy.py [--quick] [--seed N] [--json PATH]
"""

import argparse
import json
import os
import random
import statistics
import sys
import time

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
try:
    import quad_control.fuzzy  # noqa: F401
except ImportError:  # run from a plain checkout without the colcon install space
    sys.path.insert(0, os.path.join(REPO_ROOT, 'quad_control'))

from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file  # noqa: E402


def _random_inputs(rng, n):
    return [(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)) for _ in range(n)]


def time_single(fn, points, repeats):
    """Return per-call seconds of fn(e, e_dot) over points: (best, median) of repeats."""
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for e, d in points:
            fn(e, d)
        runs.append((time.perf_counter() - t0) / len(points))
    return min(runs), statistics.median(runs)


def time_three_axes(systems, points, repeats):
    """Return per-step seconds of one roll, one pitch and one yaw call: (best, median)."""
    roll, pitch, yaw = (systems[k].evaluate for k in ('roll', 'pitch', 'yaw'))
    triples = [(a, b, c) for a, b, c in zip(points, points[1:] + points[:1],
                                            points[2:] + points[:2])]
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for (e1, d1), (e2, d2), (e3, d3) in triples:
            roll(e1, d1)
            pitch(e2, d2)
            yaw(e3, d3)
        runs.append((time.perf_counter() - t0) / len(triples))
    return min(runs), statistics.median(runs)


def _skfuzzy_simulation(fs, n_in, n_out):
    import numpy as np
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def mf_array(mf, x):
        p = mf.params
        if mf.kind == 'trapmf':
            return fuzz.trapmf(x, [p['a'], p['b'], p['c'], p['d']])
        if mf.kind == 'gaussmf':
            return fuzz.gaussmf(x, p['mean'], p['sigma'])
        return getattr(fuzz, mf.kind)(x, p['a'], p['b'])

    ants = {}
    for v in fs.inputs:
        u = np.linspace(*v.universe, n_in)
        ants[v.name] = ctrl.Antecedent(u, v.name)
        for k, mf in v.sets.items():
            ants[v.name][k] = mf_array(mf, u)
    y = np.linspace(*fs.output_range, n_out)
    cons = ctrl.Consequent(y, fs.output_name, defuzzify_method='centroid')
    for k, mf in fs.output.sets.items():
        cons[k] = mf_array(mf, y)
    rules = []
    for rule in fs.rules:
        first, *rest = (ants[i][s] for i, s in rule.antecedents)
        for term in rest:
            first = first & term
        rules.append(ctrl.Rule(first, cons[rule.consequent]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def bench_skfuzzy(fs, points, n_in, n_out):
    """Return (seconds per call, max |error| / output range) of scikit-fuzzy's control module."""
    import warnings
    sim = _skfuzzy_simulation(fs, n_in, n_out)
    lo, hi = fs.output_range
    worst = 0.0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        for e, d in points:
            sim.input['e'] = e
            sim.input['e_dot'] = d
            sim.compute()
            worst = max(worst, abs(float(sim.output[fs.output_name]) - fs.evaluate(e, d)))
    return (time.perf_counter() - t0) / len(points), worst / (hi - lo)


def main(argv=None):
    """Run the benchmark and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer samples')
    parser.add_argument('--seed', type=int, default=12345)
    parser.add_argument('--json', metavar='PATH', help='also write the numbers as JSON')
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    # Many short runs, reported as best and median: the machine is shared, the best run is
    # the engine's own cost (timeit's convention), the median shows the load.
    n_points, repeats = (5000, 5) if args.quick else (10000, 25)

    path = default_fuzzy_file()
    t0 = time.perf_counter()
    systems = load_fuzzy_controller_file(path)
    load_s = time.perf_counter() - t0
    print(f'fuzzy file: {path}')
    print(f'load + validate + precompute (3 systems): {load_s * 1e3:.1f} ms')
    results = {'load_ms': load_s * 1e3}

    points = _random_inputs(rng, n_points)
    single = {}
    for name in ('roll', 'yaw'):
        best, med = time_single(systems[name].evaluate, points, repeats)
        single[name] = best
        results[f'{name}_us_best'], results[f'{name}_us_median'] = best * 1e6, med * 1e6
        print(f'{name:5s} evaluate: best {best * 1e6:6.2f} us, median {med * 1e6:6.2f} us '
              f'per call ({n_points} random (e, e_dot) in [-1, 1]^2, {repeats} runs)')
    best3, med3 = time_three_axes(systems, points, repeats)
    print(f'3-axis step (roll + pitch + yaw): best {best3 * 1e6:6.2f} us, '
          f'median {med3 * 1e6:6.2f} us (target <= 20 us)')
    results['three_axis_us_best'], results['three_axis_us_median'] = best3 * 1e6, med3 * 1e6
    try:
        results['load_average_1min'] = os.getloadavg()[0]
    except OSError:
        pass

    try:
        import skfuzzy  # noqa: F401
        from skfuzzy import control  # noqa: F401
    except ImportError as exc:
        print(f'scikit-fuzzy control module not available ({exc}): comparison skipped')
        return _write_json(args.json, results)
    n_sk = 40 if args.quick else 200
    sk_points = [p for p in _random_inputs(rng, n_sk) if p[1] != 0.0]
    print('scikit-fuzzy control module, roll system, same inputs '
          '(ControlSystemSimulation built once, cache=False):')
    for n_in, n_out in ((201, 201), (2001, 2001), (2001, 20001)):
        pts = sk_points if n_out < 20001 else sk_points[:max(10, len(sk_points) // 4)]
        per_call, err = bench_skfuzzy(systems['roll'], pts, n_in, n_out)
        print(f'  universes {n_in:5d} in / {n_out:5d} out: {per_call * 1e3:7.2f} ms per call, '
              f'{per_call / single["roll"]:8.0f}x our roll call, '
              f'{3 * per_call / best3:8.0f}x per 3-axis step; '
              f'max |diff| = {err:.1e} of the output range')
        key = f'skfuzzy_{n_in}x{n_out}'
        results[f'{key}_ms'] = per_call * 1e3
        results[f'{key}_speedup_single'] = per_call / single['roll']
        results[f'{key}_max_diff_of_range'] = err
    print(f'machine load average (1 min): {results.get("load_average_1min", float("nan")):.2f}')
    return _write_json(args.json, results)


def _write_json(path, results):
    if path:
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump({'benchmark': 'fuzzy', **results}, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
