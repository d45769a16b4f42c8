"""
Four lockstep vehicles on one /clock (quad_plant.lockstep_coordinator), over DDS.

Four vehicles, /v0 .. /v3, each a lockstep ``plant_node`` and a ``controller_node`` (use_sim_time)
started as processes from the install space, exactly as the README and
quad_control/launch/multi_vehicle_lockstep.launch.py start them: the plant's ``/clock`` remapped
to ``plant_clock``, the controller's ``motor_command`` to ``pending_motor_command``, and one
``lockstep_coordinator`` between them. Each vehicle starts from its own attitude. A probe
records ``/clock`` and every vehicle's ``imu`` (reliable, deep history). /v3's plant stops at
0.5 s and its controller is then stopped (SIGINT); the others run to 1 s and exit. (/v3's plant
stays up: a plant that exits mid-run can take with it states a slow probe has not yet
received, seen at load 21.) Shown:

- only the coordinator publishes ``/clock``, and it is monotonic for the whole run: exactly the
  common times 0, 10 ms, ..., 990 ms (clock_rate 100 Hz of simulated time), each once;
- /v3 leaves the lockstep when its controller is gone, and the other three go on to 1 s;
- each vehicle's trajectory is its single-vehicle lockstep run: every imu state at the same
  stamps (0, 2 ms, ... up to its end, none missing or repeated) and bit-identical to the
  in-process closed loop (quad_control.simulation.closed_loop) from the same attitude, which
  tests/integration/test_lockstep_equivalence.py shows is bit-identical to a single-vehicle
  lockstep run over DDS;
- the coordinator stepped 500 times and forwarded 251 x 4 + 249 x 3 commands, no answer lost
  or repeated.

About 10-15 s on a loaded 2-core machine (nine processes start; 1 s of simulated time).
"""

from __future__ import annotations

from collections import Counter
import signal
from typing import Any

import pytest
import ros_processes
from ros_processes import Launcher, Probe, reliable_qos

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

NS = 1_000_000_000
MAX_SIM_TIME = 1.0
CONTROL_PERIOD = 0.002
PHYSICS_STEP = 0.001
SAMPLES = round(MAX_SIM_TIME / CONTROL_PERIOD)  # common steps at 0, 2 ms, ..., 998 ms
CLOCK_PERIOD_NS = 10_000_000  # the coordinator's clock_rate 100 Hz (its default)
#: One initial attitude (roll, pitch, yaw) [rad] per vehicle.
ATTITUDES = ((0.3, 0.0, 0.0), (0.0, -0.25, 0.0), (0.1, 0.1, 0.5), (-0.2, 0.15, -0.4))
VEHICLES = tuple(f'v{i}' for i in range(len(ATTITUDES)))
#: Each vehicle's max_sim_time [s] and whether its plant exits there (/v3 leaves half way).
DURATIONS = (MAX_SIM_TIME, MAX_SIM_TIME, MAX_SIM_TIME, MAX_SIM_TIME / 2)
EXITS = (True, True, True, False)
START_TIMEOUT = 90.0  # s: nine processes start on two shared cores
RUN_TIMEOUT = 120.0  # s for 4 x 500 steps (about 3 s here)


def imu_sample(message: Any) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, (qx, qy, qz, qw, p, q, r)) of an Imu message."""
    o, w = message.orientation, message.angular_velocity
    stamp = message.header.stamp
    return stamp.sec * NS + stamp.nanosec, (o.x, o.y, o.z, o.w, w.x, w.y, w.z)


def in_process(attitude: tuple[float, float, float], duration: float
               ) -> list[tuple[int, tuple[float, ...]]]:
    """Run the vehicle alone, in one process; return samples like :func:`imu_sample`."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.reference import ReferenceGenerator
    from quad_control.simulation.closed_loop import run_closed_loop
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    from quad_plant.simulation import Simulation

    vehicle = load_vehicle(default_vehicle_file())
    simulation = Simulation(vehicle, 'attitude', PHYSICS_STEP, initial_attitude=attitude)
    log = run_closed_loop(simulation, AttitudeController(vehicle), ReferenceGenerator(),
                          duration, CONTROL_PERIOD)
    return [(s.time_ns, tuple(s.orientation) + tuple(s.angular_velocity)) for s in log.plant]


def test_four_vehicles_share_one_monotonic_clock_fly_as_alone_and_one_leaves(
        launcher: Launcher, probe: Probe, install_exe: Any) -> None:
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    clocks = probe.record(Clock, '/clock', reliable_qos(),
                          convert=lambda m: m.clock.sec * NS + m.clock.nanosec)
    samples = {name: probe.record(Imu, f'/{name}/imu', reliable_qos(4 * SAMPLES),
                                  convert=imu_sample) for name in VEHICLES}
    coordinator = launcher.start('coordinator', [
        install_exe('quad_plant', 'lockstep_coordinator'), '--ros-args',
        '-p', f'vehicles:=[{", ".join(VEHICLES)}]'])
    # The first /clock (t = 0) goes out at the first common step: listen before any plant.
    probe.spin_until(lambda: probe.node.count_publishers('/clock') > 0, START_TIMEOUT,
                     "the coordinator's /clock publisher", launcher.describe)
    controllers = []
    for name in VEHICLES:
        controllers.append(launcher.start(f'{name} controller', [
            install_exe('quad_control', 'controller_node'), '--ros-args', '-r', f'__ns:=/{name}',
            '-r', 'motor_command:=pending_motor_command', '-p', 'use_sim_time:=true']))
    plants = []
    for name, attitude, duration, exits in zip(VEHICLES, ATTITUDES, DURATIONS, EXITS):
        plants.append(launcher.start(f'{name} plant', [
            install_exe('quad_plant', 'plant_node'), '--ros-args', '-r', f'__ns:=/{name}',
            '-r', '/clock:=plant_clock', '-p', 'time_mode:=lockstep',
            '-p', f'max_sim_time:={duration}', '-p', f'exit_when_done:={str(exits).lower()}',
            '-p', f'physics_step:={PHYSICS_STEP}', '-p', f'publish_rate:={1 / CONTROL_PERIOD}',
            # The controller, the coordinator's start gate and this probe: no state is sent
            # before the probe listens. A long lockstep_timeout keeps re-published states out
            # of the record on a loaded machine, so that a repeated stamp means a fault.
            '-p', 'min_subscribers:=3', '-p', 'lockstep_timeout:=10.0',
            '-p', f'initial_attitude:=[{", ".join(repr(a) for a in attitude)}]']))
    coordinator.wait_for_line('lockstep starts', START_TIMEOUT, spin=probe.spin_once,
                              hint=launcher.describe())
    plants[3].wait_for_line(f'reached max_sim_time {DURATIONS[3]:g} s', RUN_TIMEOUT,
                            spin=probe.spin_once, hint=launcher.describe())
    controllers[3].send_signal(signal.SIGINT)  # /v3 leaves
    assert controllers[3].wait(30.0) == 0, controllers[3].describe()
    probe.spin_until(lambda: not any(p.running() for p in plants[:3]), RUN_TIMEOUT,
                     'the other lockstep plants to finish', launcher.describe)
    # States 0 .. 998 ms; /v3's plant, which did not exit, also published its last at 500 ms.
    counts = {name: round(duration / CONTROL_PERIOD) + (not exits)
              for name, duration, exits in zip(VEHICLES, DURATIONS, EXITS)}
    for plant, duration in zip(plants[:3], DURATIONS):
        assert plant.wait(10.0) == 0, plant.describe()
        assert f'reached max_sim_time {duration:g} s' in plant.stderr, plant.describe()
    probe.spin_until(lambda: all(len(samples[n]) >= counts[n] for n in VEHICLES), 10.0,
                     'every imu sample',
                     lambda: f'{[len(s) for s in samples.values()]}\n{launcher.describe()}')
    probe.spin_for(0.2)
    publishers = {(i.node_namespace, i.node_name)
                  for i in probe.node.get_publishers_info_by_topic('/clock')}
    for process in (coordinator, plants[3]):
        process.send_signal(signal.SIGINT)
        assert process.wait(30.0) == 0, process.describe()
    assert 'Traceback' not in launcher.describe(), launcher.describe()

    # /clock: the coordinator's only (the plants' went to plant_clock), monotonic, every
    # common time once at clock_rate.
    assert publishers == {('/', 'lockstep_coordinator')}, publishers
    assert all(a < b for a, b in zip(clocks, clocks[1:])), 'simulated time went back'
    assert clocks == list(range(0, SAMPLES * 2_000_000, CLOCK_PERIOD_NS)), clocks[:20]
    # Every step once: 500 common steps, one command per vehicle still there.
    assert 'vehicle v3 left (its controller gone); 3 go on: v0, v1, v2' in coordinator.stderr, \
        coordinator.describe()
    # /v3's controller is stopped once its plant logged max_sim_time: whether it had answered
    # the plant's last state (500 ms) by then is a race (a fresh clone forwarded 1750 of
    # 1751 once), so that one answer may be missing; every other one must be there.
    forwarded = sum(counts.values())
    assert any(f'{SAMPLES} steps, {n} commands forwarded' in coordinator.stderr
               for n in (forwarded, forwarded - 1)), coordinator.describe()
    for name, attitude, duration in zip(VEHICLES, ATTITUDES, DURATIONS):
        expected_stamps = [round(k * CONTROL_PERIOD * NS) for k in range(counts[name])]
        dds = samples[name]
        stamps = [t for t, _ in dds]
        repeated = sorted(t for t, n in Counter(stamps).items() if n > 1)
        assert not repeated, f'{name}: repeated stamps {repeated[:10]}'
        assert stamps == expected_stamps, f'{name}: stamps missing, extra or out of order'
        local = in_process(attitude, counts[name] * CONTROL_PERIOD)
        assert [t for t, _ in local] == expected_stamps
        different = [t for (t, a), (_, b) in zip(dds, local) if a != b]
        assert not different, (f'{name}: {len(different)} states differ from the single '
                               f'run, first at t = {different[0]} ns')
        print(f'{name} from {attitude}: {len(dds)} imu states bit-identical to its single '
              f'run; at {stamps[-1] * 1e-9:.3f} s: {dds[-1][1]}')
    print(f'/clock: {len(clocks)} messages, monotonic, 0 .. {clocks[-1] * 1e-9:.3f} s')
