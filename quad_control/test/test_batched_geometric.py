"""
The batched geometric SO(3) law against the scalar GeometricLaw it must reproduce (issue #15).

Torques and Psi of random vehicles (own inertia, k_R, k_Omega, antipodal floor) at random,
large, upside-down and exactly antipodal attitudes, with and without reference rates, are
compared bit for bit: the batched law has the scalar one's operations in its order, and its
only transcendental functions, sin and cos, round as libm's in numpy on this CPU (docs/BATCHED.md;
the test asserts 1e-12 and reports the largest gap, measured 0). One closed loop of a few
vehicles (batched_closed_loop) against run_closed_loop of each vehicle's scalar twin, to 1e-9 rad.
"""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest

from quad_control.attitude_controller import AttitudeController
from quad_control.batched.geometric import BatchedGeometricLaw
from quad_control.batched.reference import BatchedReference
from quad_control.laws.geometric import GeometricLaw
from quad_control.measured_state import AttitudeState, state_from_imu
from quad_control.reference import (AttitudeReference, PAPER_TRACKING, ReferenceGenerator,
                                    sinusoid_trajectory)
from quad_control.simulation.batched_closed_loop import (BATCHED_LAWS, BatchedClosedLoop,
                                                         closed_loop_from_scenarios)
from quad_control.simulation.closed_loop import run_closed_loop
from quad_msgs_util.attitude_math import quaternion_from_euler
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.batched_dynamics import BatchedSimulation, euler_from_quaternions
from quad_plant.simulation import Simulation

OS4 = load_vehicle(str(Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config'
                       / 'os4.yaml'))


def random_vehicles(rng: np.random.Generator, count: int) -> list:
    """OS4 with each inertia drawn within +-30 %."""
    return [replace(OS4, inertia_xx=OS4.inertia_xx * rng.uniform(0.7, 1.3),
                    inertia_yy=OS4.inertia_yy * rng.uniform(0.7, 1.3),
                    inertia_zz=OS4.inertia_zz * rng.uniform(0.7, 1.3)) for _ in range(count)]


def random_parameters(rng: np.random.Generator, count: int) -> list:
    """Own k_R, k_Omega, floor per vehicle (floor 0 = Lee verbatim for some; None = defaults)."""
    out = []
    for k in range(count):
        if k % 7 == 0:
            out.append(None)
            continue
        out.append({'geometric.k_r': float(rng.uniform(1.0, 60.0)),
                    'geometric.k_omega': float(rng.uniform(1.0, 20.0)),
                    'geometric.antipodal_floor': 0.0 if k % 5 == 0
                    else float(rng.uniform(0.1, 1.0))})
    return out


def random_quaternions(rng: np.random.Generator, count: int) -> np.ndarray:
    """(4, N) (x, y, z, w): uniform on SO(3), plus exact upside-down and 180-degree-yaw ones."""
    q = rng.normal(size=(4, count))
    q /= np.sqrt((q * q).sum(axis=0))
    q *= rng.uniform(0.9999995, 1.0000005, count)  # IMU quaternions a hair off unit norm
    special = [quaternion_from_euler(math.pi, 0.0, 0.0), quaternion_from_euler(0.0, 0.0, math.pi),
               quaternion_from_euler(0.0, math.pi - 1e-3, 0.0), (0.0, 0.0, 0.0, 1.0),
               quaternion_from_euler(math.pi, 0.0, 0.5), quaternion_from_euler(3.0, -0.1, 0.2)]
    for k, s in enumerate(special):
        q[:, k] = s
    return q


@pytest.mark.parametrize('moving', [False, True])
def test_torques_and_psi_equal_the_scalar_law(moving):
    rng = np.random.default_rng(15 + moving)
    n = 400
    vehicles = random_vehicles(rng, n)
    parameters = random_parameters(rng, n)
    quaternions = random_quaternions(rng, n)
    rates = rng.uniform(-3.0, 3.0, (3, n))
    reference = np.stack([rng.uniform(-1.2, 1.2, n), rng.uniform(-1.2, 1.2, n),
                          rng.uniform(-math.pi, math.pi, n)])
    reference[:, :4] = 0.0  # level setpoint against the upside-down and yawed ones
    reference_rates = (rng.uniform(-2.0, 2.0, (3, n)) if moving else np.zeros((3, n)))
    if moving:
        reference_rates[:, 10:20] = 0.0  # a mixed batch: some vehicles without rates
        reference_rates[1, 20:25] = 0.0
    law = BatchedGeometricLaw(vehicles, parameters)
    angles = euler_from_quaternions(quaternions)
    torque = law.torques(angles, rates, reference, reference_rates, quaternions=quaternions)
    psi = law.lyapunov(angles, rates, reference, reference_rates, quaternions=quaternions)
    want_torque = np.empty((3, n))
    want_psi = np.empty((3, n))
    floors = 0
    for k in range(n):
        scalar = GeometricLaw(vehicles[k], parameters[k])
        state = state_from_imu(0, tuple(float(v) for v in quaternions[:, k]),
                               tuple(float(v) for v in rates[:, k]))
        ref = AttitudeReference(*(float(v) for v in reference[:, k]),
                                *(float(v) for v in reference_rates[:, k]))
        want_torque[:, k] = scalar.torques(state, ref)
        want_psi[:, k] = scalar.lyapunov(state, ref)
        value, e_r, *_ = scalar.errors(state, ref)
        floors += value > 1.0 and scalar.floor > 0.0 and math.hypot(*e_r) == scalar.floor
    gap = np.abs(torque - want_torque).max()
    psi_gap = np.abs(psi - want_psi).max()
    identical = int((torque == want_torque).all(axis=0).sum())
    print(f'\nbatched geometric (moving={moving}): torque gap {gap:.3g} N m, Psi gap '
          f'{psi_gap:.3g}; {identical}/{n} vehicles bit-identical; {floors} on the floor')
    assert floors >= 3  # the antipodal extension is exercised
    assert gap <= 1e-12 * max(1.0, np.abs(want_torque).max())
    assert psi_gap <= 1e-12


def test_rotation_from_angles_when_no_quaternion():
    """Without quaternions R comes from the angles, as for a state without orientation."""
    rng = np.random.default_rng(4)
    vehicles = random_vehicles(rng, 5)
    angles = tuple(rng.uniform(-1.0, 1.0, 5) for _ in range(3))
    rates = rng.uniform(-1.0, 1.0, (3, 5))
    reference = rng.uniform(-0.5, 0.5, (3, 5))
    law = BatchedGeometricLaw(vehicles)
    torque = law.torques(angles, rates, reference, np.zeros((3, 5)))
    for k in range(5):
        state = AttitudeState(0.0, *(float(a[k]) for a in angles), *rates[:, k])
        want = GeometricLaw(vehicles[k]).torques(state, AttitudeReference(*reference[:, k]))
        assert np.abs(torque[:, k] - want).max() <= 1e-12


def test_bad_parameters_give_the_scalar_laws_one_line():
    with pytest.raises(ValueError, match='geometric.k_r'):
        BatchedGeometricLaw([OS4, OS4], [None, {'geometric.k_r': -1.0}])
    with pytest.raises(ValueError, match='parameters: 1 for 2 vehicles'):
        BatchedGeometricLaw([OS4, OS4], [None])


def test_closed_loop_agrees_with_the_scalar_loop_to_1e_9_rad():
    """Four vehicles, own inertia and gains, large and upside-down starts, one on a trajectory."""
    assert 'geometric' in BATCHED_LAWS
    rng = np.random.default_rng(7)
    count = 4
    vehicles = random_vehicles(rng, count)
    parameters = random_parameters(rng, count + 1)[1:]
    attitudes = [(math.pi, 0.0, 0.0), (1.2, -0.8, 2.5), (0.3, 0.2, -0.4), (-2.0, 0.5, 0.1)]
    rates = [tuple(rng.uniform(-1.0, 1.0, 3)) for _ in range(count)]
    setpoints = [(0.0, 0.0, 0.0), (0.2, -0.1, 0.5), (0.0, 0.0, 0.0), (-0.3, 0.4, 0.0)]
    trajectory = sinusoid_trajectory(PAPER_TRACKING['amplitudes'],
                                     PAPER_TRACKING['frequencies'], 63.0)
    trajectories = [None, None, trajectory, None]
    duration = 1.5
    sim = BatchedSimulation(vehicles, 'attitude', 1e-3, attitudes, rates)
    loop = BatchedClosedLoop(sim, vehicles, BatchedGeometricLaw(vehicles, parameters),
                             BatchedReference(np.array(setpoints).T, trajectories), 0.002)
    log = loop.run(duration, record=('angles', 'voltages', 'torque'))
    gaps = []
    for k in range(count):
        scalar = Simulation(vehicles[k], 'attitude', 1e-3, attitudes[k], rates[k])
        controller = AttitudeController(vehicles[k], 'geometric',
                                        law_parameters=parameters[k])
        references = ReferenceGenerator()
        references.set_setpoint(*setpoints[k])
        if trajectories[k] is not None:
            references.set_trajectory(trajectories[k], 0.0)
        scalar_log = run_closed_loop(scalar, controller, references, duration, 0.002)
        want = np.array([[s.roll, s.pitch, s.yaw] for s in scalar_log.plant])
        volts = np.array([o.voltages for o in scalar_log.outputs])
        assert log['angles'].shape[0] == want.shape[0]
        gaps.append(float(np.abs(log['angles'][:, :, k] - want).max()))
        assert np.abs(log['voltages'][:, :, k] - volts).max() < 1e-9
        # the law's torque at each update, also when the mixer saturates
        torques = np.array([o.torque for o in scalar_log.outputs])
        assert np.abs(log['torque'][:, :, k] - torques).max() < 1e-9
    print(f'\nbatched geometric closed loop, {duration} s: angle gaps {gaps} rad')
    assert max(gaps) < 1e-9
    # the upside-down vehicle left its antipodal start
    assert abs(log['angles'][-1, 0, 0]) < 2.0


def test_scenario_batches_fly_the_geometric_law():
    """closed_loop_from_scenarios takes geometric.* from each scenario's law parameters."""
    from quad_control.simulation.scenario import load_scenario
    repo = Path(__file__).resolve().parents[2]
    base = load_scenario(str(repo / 'scenarios' / 'paper_roll_step_lyapunov.yaml'))
    tuned = replace(base, controller='geometric',
                    law_parameters={'geometric.k_r': 30.0, 'lqr.roll_q_angle': 2.0})
    plain = replace(base, controller='geometric', law_parameters={})
    loop = closed_loop_from_scenarios([tuned, plain])
    assert isinstance(loop.law, BatchedGeometricLaw)
    assert loop.law.k_r.tolist() == [30.0, 20.0]
