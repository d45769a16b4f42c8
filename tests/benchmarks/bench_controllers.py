"""
Controller speed: the fuzzy engine against scikit-fuzzy, and the Lyapunov law and controller.

* fuzzy: microseconds per 3-axis evaluation (roll, pitch and yaw systems of
  ``load_fuzzy_controller_file(default_fuzzy_file())``, one call each, random inputs over the
  input universes) against scikit-fuzzy's control module on the same three systems (built by
  bench_fuzzy.py's ``_skfuzzy_simulation``: ``ControlSystemSimulation``, cache off, 2001-point
  universes; its cost hardly depends on the resolution, its accuracy does: see
  bench_fuzzy.py), repetitions interleaved, medians. The largest difference of the two
  outputs over every point scikit-fuzzy evaluated is reported (absolute and as a fraction of
  the output range). Target: <= 20 us and >= 300x.
* Lyapunov: microseconds per ``LyapunovLaw.torques`` and per full ``AttitudeController.update``
  (law + thrust + mixer + V and dV/dt) for every law: lyapunov, fuzzy, pid, lqr, geometric
  (no reference tool: information), and per ``torques`` call of the pid, lqr and geometric
  laws alone (the same random states; PID's states advance in time, so it integrates).

Usage: python tests/benchmarks/bench_controllers.py [--quick] [--json PATH]
"""

from __future__ import annotations

import math
import random
import sys
import time
from typing import Any
import warnings

import benchlib

benchlib.use_source_tree()

import bench_fuzzy  # noqa: E402, I100  (after the path set-up)

AXES = ('roll', 'pitch', 'yaw')
LAW_NAMES = ('lyapunov', 'fuzzy', 'pid', 'lqr', 'geometric')
SK_RESOLUTION = 2001
TARGET_US = 20.0
TARGET_RATIO = 300.0


def _points(systems: dict[str, Any], rng: random.Random, n: int) -> list[tuple]:
    """Return n triples of (e, e_dot) inputs, one per axis, uniform over each input's universe."""
    out = []
    for _ in range(n):
        out.append(tuple(tuple(rng.uniform(*v.universe) for v in systems[a].inputs)
                         for a in AXES))
    return out


def _ours_three_axes(systems: dict[str, Any], triples: list[tuple]) -> float:
    roll, pitch, yaw = (systems[a].evaluate for a in AXES)
    t0 = time.perf_counter()
    for (e1, d1), (e2, d2), (e3, d3) in triples:
        roll(e1, d1)
        pitch(e2, d2)
        yaw(e3, d3)
    return (time.perf_counter() - t0) / len(triples)


def _skfuzzy_three_axes(sims: dict[str, Any], systems: dict[str, Any], triples: list[tuple],
                        outputs: list) -> float:
    names = {a: [v.name for v in systems[a].inputs] for a in AXES}
    out_names = {a: systems[a].output_name for a in AXES}
    t0 = time.perf_counter()
    for triple in triples:
        values = []
        for axis, inputs in zip(AXES, triple):
            sim = sims[axis]
            for name, value in zip(names[axis], inputs):
                sim.input[name] = value
            sim.compute()
            values.append(float(sim.output[out_names[axis]]))
        outputs.append((triple, values))
    return (time.perf_counter() - t0) / len(triples)


def bench_fuzzy_engines(quick: bool) -> dict[str, Any]:
    """Interleaved ours / scikit-fuzzy 3-axis evaluations; medians and the largest diff."""
    from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
    rng = random.Random(12345)
    path = default_fuzzy_file()
    systems = load_fuzzy_controller_file(path)
    reps, n_ours, n_sk = (3, 1000, 3) if quick else (9, 3000, 8)
    ours_points = _points(systems, rng, n_ours)
    result: dict[str, Any] = {'fuzzy_file': path, 'repetitions': reps,
                              'triples_per_repetition_ours': n_ours,
                              'triples_per_repetition_skfuzzy': n_sk,
                              'skfuzzy_universe_points': SK_RESOLUTION}
    try:
        from importlib.metadata import version
        import skfuzzy  # noqa: F401
        from skfuzzy import control  # noqa: F401
        result['skfuzzy_version'] = version('scikit-fuzzy')
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', DeprecationWarning)
            sims = {a: bench_fuzzy._skfuzzy_simulation(systems[a], SK_RESOLUTION,
                                                       SK_RESOLUTION) for a in AXES}
    except Exception as error:  # noqa: BLE001 - the peer's failure is reported, not fatal
        sims = None
        result['skfuzzy_error'] = f'scikit-fuzzy unavailable: {type(error).__name__}: {error}'
    ours, theirs, outputs = [], [], []
    _ours_three_axes(systems, ours_points[:100])  # warm-up
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        if sims is not None:
            _skfuzzy_three_axes(sims, systems, _points(systems, rng, 1), [])
        for _ in range(reps):
            ours.append(_ours_three_axes(systems, ours_points))
            if sims is not None:
                theirs.append(_skfuzzy_three_axes(sims, systems, _points(systems, rng, n_sk),
                                                  outputs))
    result['ours_us'] = benchlib.median(ours) * 1e6
    result['ours_us_samples'] = [x * 1e6 for x in ours]
    if sims is not None:
        result['skfuzzy_us'] = benchlib.median(theirs) * 1e6
        result['skfuzzy_us_samples'] = [x * 1e6 for x in theirs]
        worst_abs, worst_rel = 0.0, 0.0
        for triple, values in outputs:
            for axis, inputs, value in zip(AXES, triple, values):
                diff = abs(value - systems[axis].evaluate(*inputs))
                lo, hi = systems[axis].output_range
                worst_abs = max(worst_abs, diff)
                worst_rel = max(worst_rel, diff / (hi - lo))
        result['max_abs_diff'] = worst_abs
        result['max_diff_of_range'] = worst_rel
        result['compared_evaluations'] = 3 * len(outputs)
    return result


def bench_lyapunov(quick: bool) -> dict[str, Any]:
    """Time the laws' torques and AttitudeController.update for every law."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.laws.lyapunov import LyapunovLaw
    from quad_control.reference import AttitudeReference
    from quad_control.measured_state import AttitudeState
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    vehicle = load_vehicle(default_vehicle_file())
    rng = random.Random(7)
    reps, n = (3, 1000) if quick else (9, 4000)
    states = [AttitudeState(0.002 * (i + 1), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5),
                            rng.uniform(-math.pi, math.pi), rng.uniform(-2, 2),
                            rng.uniform(-2, 2), rng.uniform(-2, 2)) for i in range(n)]
    reference = AttitudeReference(0.1, -0.05, 0.3)
    from quad_control.attitude_controller import LAWS
    from quad_control.laws.geometric import GeometricLaw
    from quad_control.laws.lqr import LqrLaw
    from quad_control.laws.pid import PidLaw
    from quad_msgs_util.attitude_math import quaternion_from_euler
    states = [AttitudeState(s.time, s.roll, s.pitch, s.yaw, s.p, s.q, s.r,
                            quaternion_from_euler(s.roll, s.pitch, s.yaw)) for s in states]
    law = LyapunovLaw(vehicle)
    controllers = {name: AttitudeController(vehicle, name) for name in LAWS}
    laws = {'pid': PidLaw(vehicle), 'lqr': LqrLaw(vehicle), 'geometric': GeometricLaw(vehicle)}

    def time_calls(fn: Any) -> float:
        t0 = time.perf_counter()
        for state in states:
            fn(state, reference)
        return (time.perf_counter() - t0) / n

    candidates = {'lyapunov_torques': law.torques,
                  **{f'{name}_torques': laws[name].torques for name in laws},
                  **{f'update_{name}': controllers[name].update for name in LAWS}}
    samples: dict[str, list[float]] = {k: [] for k in candidates}
    for fn in candidates.values():
        fn(states[0], reference)
    for _ in range(reps):
        for key, fn in candidates.items():
            laws['pid'].reset()
            controllers['pid'].laws['pid'].reset()
            samples[key].append(time_calls(fn))
    return {'repetitions': reps, 'calls_per_repetition': n,
            **{f'{k}_us': benchlib.median(v) * 1e6 for k, v in samples.items()},
            **{f'{k}_us_samples': [x * 1e6 for x in v] for k, v in samples.items()}}


def collect(quick: bool = False) -> dict[str, Any]:
    """Run both; return rows and details."""
    fz = bench_fuzzy_engines(quick)
    ly = bench_lyapunov(quick)
    error = fz.get('skfuzzy_error', '')
    ref_name = 'skfuzzy' if not error else 'scikit-fuzzy failed'
    rows = [
        benchlib.row('fuzzy.us_per_3axis', 'fuzzy 3-axis evaluation', 'us', fz['ours_us'],
                     fz.get('skfuzzy_us'), ref_name, lower_is_better=True,
                     target='<= 20 us, >= 300x',
                     check=lambda ours, ratio: ours <= TARGET_US and ratio >= TARGET_RATIO,
                     note=error or (f'scikit-fuzzy control module, {SK_RESOLUTION}-point '
                                    'universes, ControlSystemSimulation(cache=False)')),
        benchlib.row('fuzzy.max_diff_of_range', 'fuzzy max |ours - skfuzzy| / range', '',
                     fz.get('max_diff_of_range'),
                     note=(f'max absolute difference {fz["max_abs_diff"]:.2e} over '
                           f'{fz["compared_evaluations"]} evaluations'
                           if 'max_abs_diff' in fz else '')),
        benchlib.row('lyapunov.us_per_torques', 'LyapunovLaw.torques', 'us',
                     ly['lyapunov_torques_us']),
        *(benchlib.row(f'{name}.us_per_torques', f'{label}.torques', 'us',
                       ly[f'{name}_torques_us'])
          for name, label in (('pid', 'PidLaw'), ('lqr', 'LqrLaw'),
                              ('geometric', 'GeometricLaw'))),
        *(benchlib.row(f'controller.us_per_update.{name}',
                       f'AttitudeController.update, {name}', 'us', ly[f'update_{name}_us'])
          for name in LAW_NAMES),
    ]
    return {'rows': rows, 'details': {'fuzzy': fz, 'lyapunov': ly}}


if __name__ == '__main__':
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[0]))
