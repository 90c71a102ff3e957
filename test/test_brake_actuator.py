"""Pneumatic brake actuator (physics/brake_actuator.py).

Fill and vent of the first-order model with dead time, hold and dump valves, the force chain to the
brake torque, free air used, and bad commands. Driven through the kernel the step loop runs
(BrakeActuators.step -> actuator_step), on a fixed 1 ms step.
"""
import math

import numpy as np
import pytest

from bogie_sim_ros.physics.brake_actuator import ATMOSPHERIC_PRESSURE, BrakeActuators
from bogie_sim_ros.physics.errors import ConfigError
from bogie_sim_ros.physics.params import resolve_params

DT = 1e-3
PNEUMATIC = {'brake.actuator': 'pneumatic', 'brake.fill_time_constant': 1.2,
             'brake.vent_time_constant': 0.25, 'brake.dead_time': 0.15,
             'brake.valve_response_time': 0.02, 'brake.supply_pressure': 5.0e5}
FULL = 3.8e5   # Pa: the UIC maximum brake cylinder pressure of a passenger brake


def _actuators(**extra):
    params = resolve_params({**PNEUMATIC, **extra})
    return BrakeActuators(params, 1, DT), params


class _Plant:
    """Steps one wheelset's actuator; records time and pressure."""

    def __init__(self, act):
        self.act = act
        self.u = np.zeros(6)
        self.cmd = np.zeros(1)
        self.index = np.array([0])
        self.t = 0.0
        self.times, self.pressures = [], []

    def run(self, duration):
        for _ in range(round(duration / DT)):
            self.act.step(DT, self.u, self.index, self.cmd)
            self.t += DT
            self.times.append(self.t)
            self.pressures.append(self.act.pressure[0])
        return self.act.pressure[0]


def _crossing_time(times, values, level, start=0.0):
    for t, v in zip(times, values, strict=True):
        if t > start + 1e-12 and v >= level:
            return t
    return math.nan


def _falling_time(times, values, level, start):
    for t, v in zip(times, values, strict=True):
        if t > start + 1e-12 and v <= level:
            return t
    return math.nan


def test_pressure_step_reaches_63_percent_one_fill_time_constant_after_the_dead_time():
    act, p = _actuators()
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    plant.run(0.14)
    # nothing moves within the dead time
    assert max(plant.pressures) == 0.0
    plant.run(3.0)
    t63 = _crossing_time(plant.times, plant.pressures, (1.0 - math.exp(-1.0)) * FULL)
    # required: 63 % of the step tau_fill after the dead time, +-5 %; the model's exact
    # step solution is good to one physics step (1 ms of 1.2 s), well inside
    assert t63 - p['brake.dead_time'] == pytest.approx(p['brake.fill_time_constant'], rel=0.05)
    assert abs(t63 - p['brake.dead_time'] - p['brake.fill_time_constant']) <= DT + 1e-9


def test_dump_from_full_to_10_percent_in_the_documented_time():
    act, p = _actuators()
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    p_full = plant.run(12.0)
    assert p_full == pytest.approx(FULL, rel=1e-4)     # 10 tau: e^-9.9 of the step left
    t0 = plant.t
    act.set_dump_valve(0, True)
    act.set_hold_valve(0, True)
    plant.run(1.0)
    t10 = _falling_time(plant.times, plant.pressures, 0.1 * p_full, t0)
    # documented: valve response time + tau_vent ln 10 (first order towards 0 Pa gauge);
    # to one physics step
    expected = p['brake.valve_response_time'] + p['brake.vent_time_constant'] * math.log(10.0)
    assert t10 - t0 == pytest.approx(expected, abs=DT + 1e-9)
    # the dump vents whatever the demand says (the demand is still FULL)
    assert plant.pressures[-1] < 0.02 * FULL


def test_dump_alone_vents_too():
    act, _ = _actuators()
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    plant.run(8.0)
    act.set_dump_valve(0, True)
    assert plant.run(2.0) < 1e-3 * FULL


def test_hold_keeps_the_pressure_for_one_second_whatever_the_demand():
    act, p = _actuators()
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    plant.run(p['brake.dead_time'] + 0.8)     # mid-fill
    act.set_hold_valve(0, True)
    plant.run(p['brake.valve_response_time'])  # the valve switches after its response time
    held = act.pressure[0]
    assert 0.3 * FULL < held < 0.8 * FULL
    start = len(plant.pressures)
    act.set_pressure_demand(0, 0.0)           # demand released: hold still keeps it
    plant.run(0.5)
    act.set_pressure_demand(0, FULL)          # and raised: still kept
    plant.run(0.5)
    # required: within 1 % for 1 s (the model has no leak: exactly constant)
    assert np.max(np.abs(np.array(plant.pressures[start:]) - held)) <= 0.01 * held
    act.set_hold_valve(0, False)
    assert plant.run(1.0) > held              # released: it follows the demand again


def test_lower_demand_vents_with_the_vent_time_constant():
    act, p = _actuators()
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    plant.run(12.0)
    t0 = plant.t
    act.set_pressure_demand(0, 1.0e5)
    plant.run(3.0)
    # target 1 bar: 63 % of the 2.8 bar fall tau_vent after the dead time
    level = FULL - (1.0 - math.exp(-1.0)) * (FULL - 1.0e5)
    t63 = _falling_time(plant.times, plant.pressures, level, t0)
    assert t63 - t0 == pytest.approx(p['brake.dead_time'] + p['brake.vent_time_constant'],
                                     abs=DT + 1e-9)


def test_disc_torque_is_the_force_chain_of_the_parameters():
    act, _p = _actuators(**{'brake.cylinder_area': 0.0324, 'brake.return_spring_force': 1500.0,
                           'brake.lever_ratio': 1.6, 'brake.rigging_efficiency': 0.9,
                           'brake.cylinders_per_wheelset': 2, 'brake.pad_friction': 0.35,
                           'brake.friction_radius': 0.247})
    plant = _Plant(act)
    act.set_pressure_demand(0, FULL)
    pressure = plant.run(3.0)
    # by hand: piston force p A - F_s, pad force i eta F_c, two faces of n_c discs at r_f
    piston = pressure * 0.0324 - 1500.0
    expected = 2 * 2.0 * 0.35 * (1.6 * 0.9 * piston) * 0.247
    assert plant.cmd[0] == pytest.approx(expected, rel=0.01)       # required: within 1 %
    assert act.torque_from_pressure(pressure) == pytest.approx(expected, rel=1e-12)
    # below the spring's pressure no torque at all
    assert act.torque_from_pressure(0.9 * 1500.0 / 0.0324) == 0.0


def test_tread_torque_is_paper_eq1_of_the_shoe_force():
    act, p = _actuators(**{'brake.friction_pair': 'tread', 'brake.shoe_friction': 0.25,
                           'brake.lever_ratio': 4.0, 'brake.rigging_efficiency': 0.85,
                           'brake.cylinders_per_wheelset': 1})
    shoe_force = 4.0 * 0.85 * (FULL * p['brake.cylinder_area'] - p['brake.return_spring_force'])
    # paper Eq. 1: T_B = mu_b F_B r0 (exact arithmetic)
    assert act.torque_from_pressure(FULL) == pytest.approx(0.25 * shoe_force * 0.425, rel=1e-12)


def test_the_array_force_chain_is_the_scalar_one_element_by_element():
    """torques_from_pressures (the WSP trace's demand torques) is torque_from_pressure per element.

    Karwatzki's shoe friction makes the torque depend on the speed: both arguments matter.
    Exact equality: the same kernel per element.
    """
    act, _p = _actuators(**{'brake.friction_pair': 'tread',
                           'brake.shoe_friction_law': 'karwatzki'})
    pressure = np.array([[0.0, 1.0e5], [2.5e5, FULL], [FULL, 4.0e4]])
    speed = np.array([[0.0, 3.0], [12.5, 25.0], [40.0, 0.5]])
    torque = act.torques_from_pressures(pressure, speed)
    assert torque.shape == pressure.shape
    expected = [[act.torque_from_pressure(p, v) for p, v in zip(prow, vrow, strict=True)]
                for prow, vrow in zip(pressure, speed, strict=True)]
    assert torque.tolist() == expected
    assert torque[0, 0] == 0.0          # no pressure: the return spring holds the shoes off
    # a pressure per wheelset broadcast over samples of the speed
    at_full = act.torques_from_pressures([FULL], speed[:, :1]).ravel()
    assert at_full.tolist() == [act.torque_from_pressure(FULL, v) for v in speed[:, 0]]
    # the speed matters: Karwatzki's shoe friction falls with the speed (brake.py)
    assert at_full[0] > at_full[1] > at_full[2] > 0.0


def test_free_air_used_counts_every_fill():
    act, p = _actuators()
    plant = _Plant(act)
    volume = p['brake.cylinders_per_wheelset'] * p['brake.cylinder_volume']
    act.set_pressure_demand(0, FULL)
    p1 = plant.run(12.0)
    # one monotone fill from 0: V dp / p_atm (isothermal free air), exact sum of the steps
    one_fill = volume * p1 / ATMOSPHERIC_PRESSURE
    assert act.air_used[0] == pytest.approx(one_fill, rel=1e-9)
    act.set_dump_valve(0, True)
    plant.run(2.0)
    # venting uses none (the fill goes on for the valve response time: up to the peak)
    one_fill = volume * max(plant.pressures) / ATMOSPHERIC_PRESSURE
    assert act.air_used[0] == pytest.approx(one_fill, rel=1e-9)
    act.set_dump_valve(0, False)
    released = len(plant.pressures)
    p2 = plant.run(12.0)
    # the re-fill after the dump counts again (from the lowest pressure: the dump goes on
    # for the valve response time): air dumped is air lost
    p_low = min(plant.pressures[released:])
    refill = volume * (p2 - p_low) / ATMOSPHERIC_PRESSURE
    assert act.air_used[0] == pytest.approx(one_fill + refill, rel=1e-9)


@pytest.mark.parametrize('value, reason', [
    (math.nan, 'not a finite number'), (-1.0, 'negative'), (6.0e5, 'above the supply'),
    ('high', 'not a number')])
def test_bad_pressure_demands_are_refused_and_the_last_valid_one_kept(value, reason):
    act, _ = _actuators()
    act.set_pressure_demand(0, 2.0e5)
    with pytest.raises(ValueError, match=reason):
        act.set_pressure_demand(0, value)
    assert act.demand[0] == 2.0e5


def test_valves_and_pressure_on_a_torque_actuated_model_are_refused():
    params = resolve_params({})
    act = BrakeActuators(params, 2, DT)
    for call in (lambda: act.set_hold_valve(0, True), lambda: act.set_dump_valve(1, True),
                 lambda: act.set_pressure_demand(0, 1e5)):
        with pytest.raises(ValueError, match="actuator is 'torque'"):
            call()
    act_p, _ = _actuators()
    with pytest.raises(ValueError, match='no wheelset'):
        act_p.set_hold_valve(3, True)
    with pytest.raises(ValueError, match='bool'):
        act_p.set_dump_valve(0, 'yes')


def test_a_spring_stronger_than_the_supply_is_a_config_error():
    with pytest.raises(ConfigError, match='never applies'):
        _actuators(**{'brake.return_spring_force': 20000.0, 'brake.cylinder_area': 0.01})


def test_the_vehicle_file_and_the_overlay_state_the_same_brake():
    import os

    from bogie_sim_ros.physics.params import load_params_file

    config = os.path.join(os.path.dirname(__file__), '..', 'config')
    vehicle = load_params_file(os.path.join(config, 'four_axle_vehicle.yaml'))
    overlay = load_params_file(os.path.join(config, 'brake_pneumatic_passenger.yaml'))
    plant = {k: v for k, v in overlay.items() if k.startswith(('brake.', 'speed_sensor.'))}
    assert plant['brake.actuator'] == 'pneumatic' and vehicle['brake.actuator'] == 'torque'
    del plant['brake.actuator']
    assert plant and {k: vehicle.get(k) for k in plant} == plant
