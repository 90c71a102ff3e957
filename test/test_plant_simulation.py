"""The WSP plant through the Simulation API.

Commands, outputs, refusals, reset, and the compiled loop against the adaptive path. The kernels
themselves are tested in test_brake_actuator.py and test_speed_sensor.py.
"""
import math

import numpy as np
import pytest

from bogie_sim_ros.physics import Simulation
from bogie_sim_ros.physics.brake_actuator import ATMOSPHERIC_PRESSURE
from bogie_sim_ros.physics.errors import ConfigError

PNEUMATIC = {'model': 'two_wheelset', 'initial_speed': 20.0, 'brake.actuator': 'pneumatic',
             'brake.dead_time': 0.05, 'brake.fill_time_constant': 0.5}


def test_torque_actuator_refuses_cylinder_commands_and_works_as_before():
    sim = Simulation.from_params({'initial_speed': 20.0})
    for call in (lambda: sim.set_brake_pressure_demand(0, 1e5),
                 lambda: sim.set_hold_valve(0, True), lambda: sim.set_dump_valve(0, False)):
        with pytest.raises(ValueError, match="actuator is 'torque'"):
            call()
    sim.set_brake_torque(0, 5000.0)
    sim.advance(0.2)
    ws = sim.wheelsets[0]
    assert ws.brake_torque == pytest.approx(5000.0, rel=1e-9)   # sticking brake: the command
    assert ws.brake_cylinder_pressure == 0.0 and ws.brake_air_used == 0.0


def test_pneumatic_actuator_refuses_torque_commands_but_accepts_a_release():
    sim = Simulation.from_params(PNEUMATIC)
    with pytest.raises(ValueError, match="'pneumatic'"):
        sim.set_brake_torque(0, 1000.0)
    with pytest.raises(ValueError, match="'pneumatic'"):
        sim.set_brake_shoe_force(1, 1000.0)
    sim.set_brake_torque(0, 0.0)          # nothing to release: accepted (watchdogs do this)
    sim.set_brake_shoe_force(1, 0.0)
    with pytest.raises(ValueError, match='above the supply'):
        sim.set_brake_pressure_demand(0, 1e7)


def test_a_torque_schedule_on_a_pneumatic_brake_is_a_config_error():
    with pytest.raises(ConfigError, match=r'brake_schedule\.torques'):
        Simulation.from_params({**PNEUMATIC, 'brake_schedule.times': [1.0],
                                'brake_schedule.wheelsets': [0],
                                'brake_schedule.torques': [1000.0]})


def test_pressure_torque_and_air_reach_the_wheelset_state():
    sim = Simulation.from_params(PNEUMATIC)
    p = sim.params
    sim.set_brake_pressure_demand(0, 3.0e5)
    sim.advance(3.0)
    ws0, ws1 = sim.wheelsets
    # 5.9 fill time constants after the dead time: within 0.3 % of the demand
    assert ws0.brake_cylinder_pressure == pytest.approx(3.0e5 * (1 - math.exp(-5.9)),
                                                        rel=1e-6)
    assert ws1.brake_cylinder_pressure == 0.0
    torque = sim.plant.actuators.torque_from_pressure(ws0.brake_cylinder_pressure)
    # the brake torque acting is the cylinder's (the wheel sticks: 1.7 kN m << mu N r0)
    assert ws0.brake_torque_command == pytest.approx(torque, rel=1e-12)
    assert ws0.brake_torque == pytest.approx(torque, rel=1e-6)
    volume = p['brake.cylinders_per_wheelset'] * p['brake.cylinder_volume']
    assert ws0.brake_air_used == pytest.approx(
        volume * ws0.brake_cylinder_pressure / ATMOSPHERIC_PRESSURE, rel=1e-9)
    sim.release_brakes()
    sim.advance(3.0)
    assert sim.wheelsets[0].brake_cylinder_pressure < 1e-3 * 3.0e5


def test_sensor_reads_the_rolling_wheelset():
    sim = Simulation.from_params({'model': 'two_wheelset', 'initial_speed': 20.0,
                                  'speed_sensor.method': 'period'})
    theta0 = [ws.spin_angle for ws in sim.wheelsets]
    sim.advance(1.0)
    teeth = sim.params['speed_sensor.teeth']
    for ws, th0 in zip(sim.wheelsets, theta0, strict=True):
        # free rolling: omega changes by far less than 0.1 % over a window
        assert ws.sensor_angular_velocity == pytest.approx(ws.angular_velocity, rel=1e-3)
        # the last sample is at t = 1 s exactly (100 Hz): pulse count = edges since t = 0
        edges = math.floor(teeth * ws.spin_angle / (2 * math.pi)) - math.floor(
            teeth * th0 / (2 * math.pi))
        assert abs(ws.sensor_pulse_count - edges) <= 1


def test_dropout_api_and_reset():
    sim = Simulation.from_params({**PNEUMATIC, 'speed_sensor.method': 'count'})
    sim.set_brake_pressure_demand(1, 2e5)
    sim.advance(0.5)
    sim.set_sensor_dropout(0, True)
    count = sim.wheelsets[0].sensor_pulse_count
    sim.advance(0.1)
    assert sim.wheelsets[0].sensor_angular_velocity == 0.0
    assert sim.wheelsets[0].sensor_pulse_count == count
    assert sim.wheelsets[1].sensor_angular_velocity > 0.0
    sim.reset()
    ws0, ws1 = sim.wheelsets
    assert ws1.brake_cylinder_pressure == 0.0 and ws1.brake_air_used == 0.0
    assert ws0.sensor_pulse_count == 0 and ws0.sensor_angular_velocity == 0.0
    sim.advance(0.1)                        # the dropout was a command: reset clears it
    assert sim.wheelsets[0].sensor_angular_velocity > 0.0


def test_adaptive_integrator_runs_the_same_plant():
    runs = {}
    for integrator in ('extrapolated', 'adaptive'):
        sim = Simulation.from_params({**PNEUMATIC, 'integrator': integrator})
        sim.set_brake_pressure_demand(0, 3.0e5)
        sim.advance(0.3)
        sim.set_hold_valve(0, True)
        sim.advance(0.2)
        runs[integrator] = np.array([ws.brake_cylinder_pressure for ws in sim.wheelsets])
    # the pressure does not depend on the dynamics: identical to rounding
    np.testing.assert_allclose(runs['adaptive'], runs['extrapolated'], rtol=1e-12)


def test_scheduled_pressure_demands():
    sim = Simulation.from_params({**PNEUMATIC, 'brake_schedule.times': [0.2, 0.2],
                                  'brake_schedule.wheelsets': [0, 1],
                                  'brake_schedule.pressures': [3.0e5, 1.0e5]})
    sim.advance(0.2)
    assert [ws.brake_cylinder_pressure for ws in sim.wheelsets] == [0.0, 0.0]
    sim.advance(3.0)
    # 3 s after the demands: 5.9 fill time constants after the dead time
    for ws, demand in zip(sim.wheelsets, (3.0e5, 1.0e5), strict=True):
        assert ws.brake_cylinder_pressure == pytest.approx(demand * (1 - math.exp(-5.9)),
                                                           rel=1e-6)
    with pytest.raises(ConfigError, match=r'above brake\.supply_pressure'):
        Simulation.from_params({**PNEUMATIC, 'brake_schedule.times': [1.0],
                                'brake_schedule.wheelsets': [0],
                                'brake_schedule.pressures': [9e5]})
    with pytest.raises(ConfigError, match=r"'torque' schedules brake_schedule\.torques"):
        Simulation.from_params({'brake_schedule.times': [1.0], 'brake_schedule.wheelsets': [0],
                                'brake_schedule.pressures': [1e5]})


def test_all_valves_at_once_act_as_one_by_one_and_a_bad_array_changes_nothing():
    """set_valves (what the WSP test runner calls each period) against the per-valve setters.

    The same cylinder pressures after the same commands, bit for bit (same arithmetic).
    """
    one, many = Simulation.from_params(PNEUMATIC), Simulation.from_params(PNEUMATIC)
    valves = np.array([[True, False], [False, True]])
    for sim in (one, many):
        for i in range(2):
            sim.set_brake_pressure_demand(i, 3.0e5)
    for i in range(2):
        one.set_hold_valve(i, bool(valves[i, 0]))
        one.set_dump_valve(i, bool(valves[i, 1]))
    many.set_valves(valves)
    for sim in (one, many):
        sim.advance(0.3)
    assert [w.brake_cylinder_pressure for w in one.wheelsets] == \
        [w.brake_cylinder_pressure for w in many.wheelsets]
    for bad in (np.array([True, False]), np.array([[1, 0], [0, 1]]), [[True, False]]):
        with pytest.raises(ValueError, match=r'\(2, 2\) bool'):
            many.set_valves(bad)
    assert list(many.plant.actuators.hold) == [1.0, 0.0]   # the last valid command stays
    with pytest.raises(ValueError, match="actuator is 'torque'"):
        Simulation.from_params({'initial_speed': 20.0}).set_valves(valves)


def test_the_wheelset_arrays_are_the_snapshots_numbers():
    """wheelset_arrays (the WSP test's per-tick sample) holds exactly the snapshot fields."""
    sim = Simulation.from_params(PNEUMATIC)
    for i in range(2):
        sim.set_brake_pressure_demand(i, 3.0e5)
    sim.advance(0.5)
    arrays, snaps = sim.wheelset_arrays(), sim.wheelsets
    for name, got in arrays.items():
        want = [w.position[0] for w in snaps] if name == 'position_x' else \
            [getattr(w, name) for w in snaps]
        assert np.array_equal(got, np.asarray(want, dtype=float)), name
    assert arrays['brake_cylinder_pressure'][0] > 0.0 and arrays['speed'][0] < 20.0


def test_wheelset_samples_are_the_wheelset_arrays_of_each_instant():
    """WheelsetSamples (the WSP trace's per-tick copies) decode to wheelset_arrays, exactly."""
    sim = Simulation.from_params(PNEUMATIC)
    samples = sim.wheelset_samples()
    empty = samples.arrays()
    assert empty['speed'].shape == (0, 2) and empty['normal_loads'].shape == (0, 2, 2)
    sim.set_brake_pressure_demand(0, 3.0e5)
    want = []
    for _ in range(4):
        sim.advance(0.1)
        speed = samples.take()
        want.append(sim.wheelset_arrays())
        assert np.array_equal(speed, want[-1]['speed'])
        assert np.array_equal(sim.plant.sensor_angular_velocities(),
                              want[-1]['sensor_angular_velocity'])
    got = samples.arrays()
    assert len(samples) == 4 and set(got) == set(want[0])
    for name, value in got.items():
        assert np.array_equal(value, np.array([w[name] for w in want])), name
    assert got['brake_cylinder_pressure'][-1, 0] > got['brake_cylinder_pressure'][0, 0] > 0.0
