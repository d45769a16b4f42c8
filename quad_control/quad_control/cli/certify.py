"""
``certify``: check a fuzzy rule base's Lyapunov claim on the paper's partial model.

Examples::

    certify                                           # the paper's rule base on the OS4
    certify my_rules.yaml --vehicle heavy.yaml --json out/cert.json --figure out/sign.png

Prints the text report (rule_base_certificate.format_text); ``--json`` writes the same as
data, ``--figure`` the sign map of dV/dt over the (e, e_dot) plane; ``--scenario`` flies a
scenario in-process with the fuzzy law and puts the controller's measured dV/dt on the full
plant beside the partial-model check. Beside the grid, each axis gets a per-cell bound
of dV/dt (``--bound-grid``, ``--bound-depth``; ``--no-bounds`` skips it): the area where
dV/dt <= 0 is proven, where dV/dt > 0 is proven, and where the bound is undecided (it does
not change the exit status). Exit 0 when dV/dt <= 0 holds at every evaluated point of
every axis' universes at the vehicle's plant gain, 1 when it does not, 2 on a bad file or
option (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Optional, Sequence

from quad_control.fuzzy import default_fuzzy_file, FuzzySystemError, load_fuzzy_controller_file
from quad_control.rule_base_certificate import (certify_controller, format_text,
                                                full_plant_evidence, FullPlantEvidence,
                                                write_sign_map)
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle, VehicleFileError


def parse_arguments(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(prog='certify', description=(
        "Evaluate V = (e^2 + e_dot^2)/2 and dV/dt on the paper's partial model e'' = c U over "
        'a refined grid of (e, e_dot) for each axis of a fuzzy controller file.'))
    parser.add_argument('fuzzy_file', nargs='?', default=None,
                        help='fuzzy controller YAML (default: the paper rule base)')
    parser.add_argument('--vehicle', default=None,
                        help='vehicle YAML (default: share/quad_msgs_util/config/os4.yaml)')
    parser.add_argument('--cells', type=int, default=120,
                        help='grid cells across each universe (default 120)')
    parser.add_argument('--beyond', type=float, default=0.25,
                        help='band beyond the universes, fraction of their width (0.25)')
    parser.add_argument('--refinement', type=int, default=6,
                        help='sub-grid per sign-change cell, per side (default 6)')
    parser.add_argument('--bound-grid', type=int, default=16,
                        help='cells per universe of the per-cell dV/dt bound (default 16)')
    parser.add_argument('--bound-depth', type=int, default=10,
                        help='bisections of an undecided cell at most (default 10; 0: no '
                             'refinement); the bound is a proof on the cells it certifies')
    parser.add_argument('--no-bounds', action='store_true',
                        help='skip the per-cell bound (grid evidence only)')
    parser.add_argument('--scenario', default=None,
                        help='also fly this scenario in-process with the fuzzy law and this '
                             'rule base, and report the measured dV/dt beside the check')
    parser.add_argument('--json', default=None, help='also write the report as JSON here')
    parser.add_argument('--figure', default=None, help='also write the sign map PNG here')
    args = parser.parse_args(argv)
    if not 4 <= args.cells <= 2000:
        parser.error(f'--cells {args.cells}: must be in [4, 2000]')
    if not 0.0 <= args.beyond <= 2.0:
        parser.error(f'--beyond {args.beyond}: must be in [0, 2]')
    if not 1 <= args.refinement <= 50:
        parser.error(f'--refinement {args.refinement}: must be in [1, 50]')
    if not 1 <= args.bound_grid <= 200:
        parser.error(f'--bound-grid {args.bound_grid}: must be in [1, 200]')
    if not 0 <= args.bound_depth <= 24:
        parser.error(f'--bound-depth {args.bound_depth}: must be in [0, 24]')
    return args


def _fly(path: str, fuzzy_file: str) -> FullPlantEvidence:
    """Run a scenario in-process with the fuzzy law; the controller's per-update dV/dt."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.simulation.closed_loop import run_closed_loop
    from quad_control.simulation.scenario import load_scenario
    from quad_plant.disturbance import DisturbanceSchedule
    from quad_plant.simulation import Simulation
    scenario = load_scenario(path)
    simulation = Simulation(load_vehicle(scenario.vehicle_file), scenario.mode,
                            scenario.physics_step, scenario.initial_attitude)
    if scenario.disturbance is not None:
        simulation.disturbances = DisturbanceSchedule([scenario.disturbance])
    controller = AttitudeController(load_vehicle(scenario.controller_vehicle_file), 'fuzzy',
                                    fuzzy_file=fuzzy_file)
    log = run_closed_loop(simulation, controller, scenario.references(), scenario.duration,
                          scenario.control_period)
    return full_plant_evidence([o.lyapunov_rate for o in log.outputs], scenario.name)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    args = parse_arguments(list(sys.argv[1:] if argv is None else argv))
    fuzzy_file = args.fuzzy_file or default_fuzzy_file()
    try:
        systems = load_fuzzy_controller_file(fuzzy_file)
        vehicle = load_vehicle(args.vehicle or default_vehicle_file())
    except (FuzzySystemError, VehicleFileError, OSError) as error:
        sys.stderr.write(f'certify: {error}\n')
        return 2
    certificates = certify_controller(systems, vehicle, cells=args.cells, beyond=args.beyond,
                                      refinement=args.refinement,
                                      bound_depth=None if args.no_bounds else args.bound_depth,
                                      bound_grid=args.bound_grid)
    evidence = None
    if args.scenario:
        try:
            evidence = _fly(args.scenario, fuzzy_file)
        except ValueError as error:  # ScenarioError, VehicleFileError, FuzzySystemError
            sys.stderr.write(f'certify: {error}\n')
            return 2
    print(format_text(certificates, fuzzy_file, vehicle.name, evidence))
    try:
        if args.json:
            with open(args.json, 'w', encoding='utf-8') as stream:
                json.dump({'fuzzy_file': fuzzy_file, 'vehicle': vehicle.name,
                           'axes': {k: c.as_dict() for k, c in certificates.items()},
                           'full_plant': evidence.as_dict() if evidence else None},
                          stream, indent=2)
        if args.figure:
            write_sign_map(certificates, args.figure)
    except OSError as error:
        sys.stderr.write(f'certify: cannot write the report: {error}\n')
        return 2
    return 0 if all(c.decreasing for c in certificates.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
