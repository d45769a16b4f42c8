"""LiPo battery: OCV, sag under load, voltage cap, BatteryState fields (realism.battery)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.realism.battery import (Battery, BatteryConfig, BatteryStateFields,
                                        cap_voltages, chen_rincon_mora_ocv,
                                        motor_electrical_power)
from quad_plant.realism.checks import RealismConfigError

OS4 = load_vehicle(str(Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config'
                       / 'os4.yaml'))


def test_default_ocv_table_samples_the_chen_rincon_mora_fit():
    config = BatteryConfig()
    soc = np.array(config.ocv_soc)
    assert soc[0] == 0.0 and soc[-1] == 1.0 and len(soc) == 21
    np.testing.assert_allclose(config.ocv_cell_voltage, chen_rincon_mora_ocv(soc), atol=5e-5)
    # The published fit: 4.10 V per cell full, 3.80 V at half charge.
    assert config.open_circuit_voltage(1.0) == pytest.approx(3 * 4.1029, abs=1e-3)
    assert config.open_circuit_voltage(0.5) == pytest.approx(3 * 3.8034, abs=1e-3)


@pytest.mark.parametrize('table', ['custom', 'default'])
def test_constant_load_sag_matches_the_closed_form(table):
    """V(t) = cells (a + k SoC(t)) - I R, SoC(t) = SoC0 - I t / (3600 C), on one linear segment."""
    if table == 'custom':
        config = BatteryConfig(enabled=True, cells=4, capacity=1.5, internal_resistance=0.08,
                               initial_soc=0.95, ocv_soc=(0.0, 0.5, 1.0),
                               ocv_cell_voltage=(3.0, 3.7, 4.2))
        lo, hi, current = 0.5, 1.0, 30.0
    else:
        config = BatteryConfig(enabled=True, initial_soc=0.995)
        lo, hi, current = 0.95, 1.0, 10.0
    v_lo, v_hi = np.interp([lo, hi], config.ocv_soc, config.ocv_cell_voltage)
    slope = (v_hi - v_lo) / (hi - lo)
    dt, steps = 0.01, 2000
    battery = Battery(config)
    voltages = [float(battery.step_current(current, dt)[0]) for _ in range(steps)]
    t = dt * np.arange(1, steps + 1)
    soc = config.initial_soc - current * t / (3600.0 * config.capacity)
    assert soc[-1] > lo  # stayed on the segment
    closed = config.cells * (v_lo + slope * (soc - lo)) - current * config.internal_resistance
    np.testing.assert_allclose(voltages, closed, rtol=1e-12)
    # The sag under load is exactly I R below the open-circuit voltage.
    assert float(config.open_circuit_voltage(battery.soc)[0]) - voltages[-1] == \
        pytest.approx(current * config.internal_resistance, rel=1e-12)


def test_power_load_solves_the_terminal_voltage():
    config = BatteryConfig(enabled=True, efficiency=0.9)
    battery = Battery(config, vehicles=3)
    power = np.array([0.0, 60.0, 400.0])
    ocv = config.open_circuit_voltage(battery.soc)
    voltage = battery.step_power(power, 0.001)
    # The current is solved at the step's start: (OCV - I R) I = P / efficiency exactly; the
    # voltage returned is the end of the step's, OCV(SoC after) - I R.
    current = battery.current
    np.testing.assert_allclose((ocv - current * config.internal_resistance) * current,
                               power / 0.9, rtol=1e-12)
    np.testing.assert_allclose(voltage, config.open_circuit_voltage(battery.soc)
                               - current * config.internal_resistance, rtol=1e-15)
    assert np.all(voltage[1:] < ocv[1:])
    assert not battery.overloaded.any()
    too_much = ocv[0] ** 2 / (4 * config.internal_resistance) * 2.0
    battery.step_power([too_much] * 3, 0.001)
    assert battery.overloaded.all()


def test_a_batch_of_packs_equals_packs_alone():
    config = BatteryConfig(enabled=True, efficiency=0.95)
    batch = Battery(config, vehicles=3)
    alone = [Battery(config) for _ in range(3)]
    loads = np.array([10.0, 80.0, 150.0])
    for k in range(100):
        batch.step_power(loads * (1 + 0.01 * k), 0.01)
        for i, pack in enumerate(alone):
            pack.step_power([loads[i] * (1 + 0.01 * k)], 0.01)
    for i, pack in enumerate(alone):
        a, b = pack.state_fields(), batch.state_fields(i)
        assert (a.voltage, a.current, a.charge, a.cell_voltage) == \
            (b.voltage, b.current, b.charge, b.cell_voltage)


def test_motor_power_from_the_armature_current_of_eq2():
    motor = OS4.motor
    hover = OS4.hover_rotor_speed
    u = motor.steady_voltage(hover, OS4.drag_coefficient)
    current = (u - motor.back_emf_constant * motor.gear_ratio * hover) / motor.resistance
    power = motor_electrical_power(motor, [[u] * 4], [[hover] * 4])
    assert power[0] == pytest.approx(4 * u * current, rel=1e-12)
    assert 30.0 < power[0] < 80.0   # OS4 hovers on ~50 W
    # A motor braked below its back-EMF (u < k_w r w) returns nothing to the pack.
    assert motor_electrical_power(motor, [[0.0] * 4], [[hover] * 4])[0] == 0.0


def test_commanded_voltages_are_capped_by_the_pack():
    capped, saturated = cap_voltages([[5.0, 11.0, 12.5, 0.0]], [11.2])
    assert capped.tolist() == [[5.0, 11.0, 11.2, 0.0]]
    assert saturated.tolist() == [[False, False, True, False]]
    assert np.isinf(Battery(BatteryConfig()).available_voltage).all()
    flat = Battery(BatteryConfig(enabled=True, initial_soc=0.0))
    assert flat.available_voltage[0] == pytest.approx(3 * 2.654)


def test_a_hover_flight_drains_and_sags_the_pack():
    config = BatteryConfig(enabled=True)
    battery = Battery(config)
    power = motor_electrical_power(OS4.motor, [[6.0] * 4], [[225.0] * 4])
    start = float(battery.available_voltage[0])
    for _ in range(600):               # 10 minutes in 1 s steps
        battery.step_power(power, 1.0)
    assert battery.soc[0] < 0.8 and battery.available_voltage[0] < start - 0.3


def test_battery_state_fields_match_sensor_msgs():
    from sensor_msgs.msg import BatteryState as battery_state
    fields = {f.name for f in dataclasses.fields(BatteryStateFields)}
    assert fields == set(battery_state.get_fields_and_field_types()) - {'header'}
    from quad_plant.realism import battery as module
    for name in ('POWER_SUPPLY_STATUS_DISCHARGING', 'POWER_SUPPLY_STATUS_NOT_CHARGING',
                 'POWER_SUPPLY_HEALTH_GOOD', 'POWER_SUPPLY_HEALTH_DEAD',
                 'POWER_SUPPLY_TECHNOLOGY_LIPO'):
        assert getattr(module, name) == getattr(battery_state, name), name
    pack = Battery(BatteryConfig(enabled=True))
    pack.step_current(10.0, 36.0)
    state = pack.state_fields()
    assert state.current == -10.0 and state.percentage == pytest.approx(1 - 0.1 / 2.2)
    assert state.charge == pytest.approx(2.1) and len(state.cell_voltage) == 3
    assert state.power_supply_status == module.POWER_SUPPLY_STATUS_DISCHARGING
    assert state.power_supply_health == module.POWER_SUPPLY_HEALTH_GOOD
    assert math.isnan(state.temperature)
    message = battery_state(**dataclasses.asdict(state))
    assert message.voltage == pytest.approx(state.voltage, rel=1e-6)


@pytest.mark.parametrize('values, message', [
    ({'cells': 0}, r'realism\.battery\.cells = 0: must be an integer >= 1'),
    ({'capacity': 0.0}, r'realism\.battery\.capacity = 0: must be a finite number > 0'),
    ({'initial_soc': 1.5}, r'realism\.battery\.initial_soc = 1\.5: must be'),
    ({'ocv_soc': [0.0, 0.6, 0.5, 1.0], 'ocv_cell_voltage': [3, 3.5, 3.7, 4.2]},
     r'ocv_soc = .*must rise strictly from 0 to 1'),
    ({'ocv_soc': [0.0, 1.0], 'ocv_cell_voltage': [4.2, 3.0]}, r'must not decrease'),
    ({'enabled': 'yes'}, r'realism\.battery\.enabled = .yes.: must be true or false'),
    ({'volts': 3}, r"realism\.battery: unknown key 'volts'"),
])
def test_configuration_errors_name_the_key(values, message):
    with pytest.raises(RealismConfigError, match=message):
        BatteryConfig.from_mapping(values)
