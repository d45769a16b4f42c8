"""Motor and propeller faults (quad_plant.realism.faults)."""

import math
from pathlib import Path

import numpy as np
import pytest
from quad_control.mixer import Mixer
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.dynamics import body_torques
from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.faults import (batched_scales, faults_from_list, FaultSchedule,
                                       MotorFault, rotor_wrench)

OS4 = load_vehicle(str(Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config'
                       / 'os4.yaml'))
DT = 0.001


def test_a_20_percent_thrust_loss_on_one_rotor_gives_the_predicted_torque():
    b, d, arm = OS4.thrust_coefficient, OS4.drag_coefficient, OS4.arm_length
    hover = OS4.hover_rotor_speed
    schedule = FaultSchedule([MotorFault('propeller', 2, start=1.0, thrust_scale=0.8)], DT)
    scales = schedule.scales(1000)
    wrench = rotor_wrench(arm, b, d, [hover] * 4, scales.thrust, scales.drag)
    # Rotor 2 (right) gives 0.8 b w^2: a roll torque l (T4 - T2) = 0.2 l b w^2, weight lost.
    assert wrench[1] == pytest.approx(0.2 * arm * b * hover ** 2, rel=1e-12)
    assert wrench[2] == 0.0 and wrench[3] == pytest.approx(0.0, abs=1e-15)
    assert wrench[0] == pytest.approx(3.8 * b * hover ** 2, rel=1e-12)
    # The plant's own torque function sees the same with rotor 2 at the speed of equal thrust.
    same_thrust = [hover, hover * math.sqrt(0.8), hover, hover]
    assert body_torques(OS4, same_thrust, b, d)[:2] == pytest.approx(tuple(wrench[1:3]))


def test_the_mixer_must_cancel_the_imbalance_of_the_damaged_rotor():
    b, d, arm = OS4.thrust_coefficient, OS4.drag_coefficient, OS4.arm_length
    mixer = Mixer(OS4)
    thrust_scale = np.array([1.0, 0.8, 1.0, 1.0])
    weight = OS4.mass * OS4.gravity
    # What a controller's integral action converges to: U1 such that the damaged vehicle
    # has no roll torque, found by fixed-point iteration on the mixer's speeds.
    u1 = 0.0
    for _ in range(60):
        speeds = mixer.mix(weight, u1, 0.0, 0.0).rotor_speeds
        imbalance = rotor_wrench(arm, b, d, speeds, thrust_scale)[1]
        u1 -= imbalance / arm
    wrench = rotor_wrench(arm, b, d, speeds, thrust_scale)
    assert abs(wrench[1]) < 1e-12 and abs(wrench[2]) < 1e-15 and abs(wrench[3]) < 1e-12
    # The torque the mixer cancels is the model's 0.2 l b w2^2 at the compensated speed.
    assert -u1 * arm == pytest.approx(0.2 * arm * b * speeds[1] ** 2, rel=1e-9)
    assert -u1 * arm == pytest.approx(0.2 * arm * weight / 4, rel=0.15)


def test_scales_follow_start_and_end_in_whole_steps():
    faults = faults_from_list([
        {'kind': 'efficiency', 'motor': 1, 'start': 0.5, 'end': 1.5, 'scale': 0.7},
        {'kind': 'efficiency', 'motor': 1, 'start': 1.0, 'end': 2.0, 'scale': 0.5},
        {'kind': 'dead', 'motor': 3, 'start': 1.2},
        {'kind': 'propeller', 'motor': 4, 'start': 0.0, 'end': 0.1, 'thrust_scale': 0.9,
         'drag_scale': 1.1},
    ])
    schedule = FaultSchedule(faults, DT)
    assert schedule.scales(0).thrust.tolist() == [1.0, 1.0, 1.0, 0.9]
    assert schedule.scales(0).drag.tolist() == [1.0, 1.0, 1.0, 1.1]
    assert schedule.scales(100).healthy and schedule.scales(499).healthy
    assert schedule.scales(500).torque.tolist() == [0.7, 1.0, 1.0, 1.0]
    assert schedule.scales(1100).torque.tolist() == [0.35, 1.0, 1.0, 1.0]
    assert schedule.scales(1500).torque.tolist() == [0.5, 1.0, 0.0, 1.0]
    assert schedule.scales(10 ** 9).torque.tolist() == [1.0, 1.0, 0.0, 1.0]
    assert [f.kind for f in schedule.active(1250)] == ['efficiency', 'efficiency', 'dead']
    # By time: a fault is in force from its start instant to just before its end.
    assert [f.kind for f in schedule.active_at(1.2)] == ['efficiency', 'efficiency', 'dead']
    assert schedule.scales_at(0.4999).healthy and not schedule.scales_at(0.5).healthy
    assert schedule.scales_at(1.5).torque.tolist() == [0.5, 1.0, 0.0, 1.0]


def test_events_are_listed_in_time_order_for_the_node_to_report():
    schedule = FaultSchedule(faults_from_list([
        {'kind': 'dead', 'motor': 2, 'start': 2.0, 'end': 3.0},
        {'kind': 'stuck', 'motor': 1, 'start': 1.0},
    ]), DT)
    assert [(e.step, e.edge, e.index) for e in schedule.events] == [
        (1000, 'start', 1), (2000, 'start', 0), (3000, 'end', 0)]
    assert schedule.events[0].time_ns == 1_000_000_000
    assert schedule.events[1].message == 'fault 0 start at t=2.000 s: motor 2 dead'
    crossed = schedule.events_between(1999, 2001)
    assert [e.edge for e in crossed] == ['start'] and schedule.events_between(0, 999) == []


def test_a_stuck_motor_keeps_the_voltage_of_its_first_fault_step():
    schedule = FaultSchedule([MotorFault('stuck', 3, start=0.002, end=0.005)], DT)
    applied = [schedule.applied_voltages(k, [5.0 + k] * 4).tolist() for k in range(7)]
    assert [row[2] for row in applied] == [5.0, 6.0, 7.0, 7.0, 7.0, 10.0, 11.0]
    assert [row[0] for row in applied] == [5.0 + k for k in range(7)]


def test_batched_scales_stack_one_schedule_per_vehicle():
    a = FaultSchedule([MotorFault('efficiency', 2, start=0.0, scale=0.6)], DT)
    b = FaultSchedule([], DT)
    stacked = batched_scales([a, b], 10)
    assert stacked.torque.tolist() == [[1.0, 0.6, 1.0, 1.0], [1.0] * 4]
    assert stacked.stuck.shape == (2, 4)


@pytest.mark.parametrize('entry, message', [
    ({'kind': 'melted', 'motor': 1, 'start': 0.0},
     r'realism\.faults\[0\]\.kind = .melted.: must be one of efficiency, dead, stuck'),
    ({'kind': 'dead', 'motor': 0, 'start': 0.0}, r'faults\[0\]\.motor = 0: must be an integer'),
    ({'kind': 'dead', 'motor': 1}, r"faults\[0\]: missing key 'start'"),
    ({'kind': 'efficiency', 'motor': 1, 'start': 1.0}, r"missing key 'scale'"),
    ({'kind': 'efficiency', 'motor': 1, 'start': 1.0, 'scale': 1.2},
     r'faults\[0\]\.scale = 1\.2: must be a finite number >= 0 and <= 1'),
    ({'kind': 'dead', 'motor': 1, 'start': 2.0, 'end': 1.0}, r'end = 1: must be > start'),
    ({'kind': 'dead', 'motor': 1, 'start': 1.0, 'scale': 0.5}, r"unknown key 'scale'"),
])
def test_fault_entries_are_validated_with_the_key(entry, message):
    with pytest.raises(RealismConfigError, match=message):
        faults_from_list([entry])


def test_fault_times_must_be_whole_physics_steps():
    with pytest.raises(RealismConfigError, match=r'realism\.faults\[0\]\.start = 0\.0005 s'):
        FaultSchedule(faults_from_list([{'kind': 'dead', 'motor': 1, 'start': 0.0005}]), DT)
    with pytest.raises(RealismConfigError, match='must be a list'):
        faults_from_list({'kind': 'dead'})
    assert faults_from_list(None) == ()
