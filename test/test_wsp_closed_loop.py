"""Closed loop, offline: the example WSP (SlipWsp) on the pneumatic plant.

The example WSP (SlipWsp) on the pneumatic plant (cylinders, hold and dump valves, tooth-wheel
sensors) through the Simulation API, stepped at its period as the offline runner and the ROS
example controller step it.

The stop: the four-axle vehicle (config/four_axle_vehicle.yaml) with its passenger disc brake
switched to the pneumatic actuator, at the full 3.8 bar demand from 15 m/s, on a low-adhesion
stretch (adhesion zone) of mu0 = 0.05 with Polach's wet-rail falling friction (creep.POLACH_WET:
the adhesion of a sliding wheel is below the peak, so a locked wheel brakes worse). The brake
asks for about twice what the adhesion gives (5.4 kN m per axle at 3.8 bar against
mu N r0 = 0.05 * 109 kN * 0.46 m = 2.5 kN m), so without WSP every axle locks.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from bogie_sim_ros.physics import Simulation
from bogie_sim_ros.physics.creep import POLACH_WET
from bogie_sim_ros.physics.params import load_params_file
from bogie_sim_ros.wsp import SlipWsp

VEHICLE = 'config/four_axle_vehicle.yaml'
# the low-adhesion stretch: an adhesion zone of mu0 = 0.05 from behind the last axle to well
# past the stop, with the wet-rail characteristic of Polach (2005) Table 2 (creep.POLACH_WET)
# given globally: the zones' own adhesion_zones.fall_A / fall_B do not reach the creep law
# on main at the time of writing (a locked wheel keeps mu0 there), the global ones do
WET_005 = {'adhesion_zones.start': [-50.0], 'adhesion_zones.end': [5000.0],
           'adhesion_zones.friction_coefficient': [0.05],
           'adhesion.fall_A': POLACH_WET['fall_A'], 'adhesion.fall_B': POLACH_WET['fall_B'],
           'adhesion.k_A': POLACH_WET['k_A'], 'adhesion.k_S': POLACH_WET['k_S']}
DEMAND = 3.8e5          # Pa: full service, the UIC maximum cylinder pressure
V0 = 15.0               # m/s
STOP = 0.3              # m/s: the stop is complete
LOCKED = 0.9            # slip above which a wheel counts as locked
LOCK_LIMIT = 1.0        # s: longest lock allowed while the WSP is active (above min_speed)


def _stop(controller, repo_root, rail=None):
    params = load_params_file(str(repo_root / VEHICLE))
    params.update({'brake.actuator': 'pneumatic', 'initial_speed': V0, **(rail or WET_005)})
    sim = Simulation.from_params(params)
    nw, r0 = sim.num_wheelsets, sim.params['wheel_radius']
    if controller is not None:
        controller.reset(nw, r0)
    for i in range(nw):
        sim.set_brake_pressure_demand(i, DEMAND)
    t0, x0 = sim.time, sim.wheelsets[0].distance
    period = controller.period if controller is not None else 0.01
    slip, speed, released = [], [], 0
    while True:
        wheelsets = sim.wheelsets
        if controller is not None:
            valves = controller.step(sim.time - t0,
                                     np.array([w.sensor_angular_velocity for w in wheelsets]))
            released += int(np.any(valves))
            for i in range(nw):
                sim.set_hold_valve(i, bool(valves[i, 0]))
                sim.set_dump_valve(i, bool(valves[i, 1]))
        sim.advance(period)
        wheelsets = sim.wheelsets
        v = float(np.mean([w.speed for w in wheelsets]))
        speed.append(v)
        slip.append([(w.speed - w.angular_velocity * r0) / max(w.speed, 0.1) for w in wheelsets])
        if v < STOP or sim.time - t0 > 200.0:
            break
    return {'distance': sim.wheelsets[0].distance - x0, 'time': sim.time - t0,
            'speed': np.array(speed), 'slip': np.array(slip), 'period': period,
            'air': [w.brake_air_used for w in sim.wheelsets], 'stopped': v < STOP,
            'released': released}


def _longest(mask, period):
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best * period


@pytest.fixture(scope='module')
def stops(request):
    root = Path(__file__).resolve().parents[1]
    law = SlipWsp()
    return {'wsp': _stop(law, root), 'none': _stop(None, root), 'law': law}


def test_with_the_example_wsp_the_stop_completes_and_no_axle_stays_locked(stops):
    run, law = stops['wsp'], stops['law']
    assert run['stopped']
    active = run['speed'] > law.min_speed + 1.0    # the WSP is off near standstill
    for i in range(run['slip'].shape[1]):
        s = run['slip'][active, i]
        # "below its threshold most of the time": the dump threshold slip_dump (10 %); most =
        # more than half the time (measured: ~75 % of the time, see the report)
        assert np.mean(s <= law.slip_dump) > 0.5
        # no axle locked longer than LOCK_LIMIT (measured: never locked above min_speed)
        assert _longest(s > LOCKED, run['period']) < LOCK_LIMIT
    air = ', '.join(f'{a:.3f}' for a in run['air'])
    print(f"WSP stop: {run['distance']:.0f} m in {run['time']:.1f} s; free air used per axle: "
          f'{air} m^3')


def test_without_wsp_the_axles_lock_and_the_stop_is_longer(stops):
    run, wsp = stops['none'], stops['wsp']
    for i in range(run['slip'].shape[1]):
        # locked for most of the stop: all but the fill of the cylinders (dead time + a few
        # fill time constants, about 3 s of a 31 s stop; measured 89 % locked)
        assert np.mean(run['slip'][:, i] > LOCKED) > 0.8
    # falling friction: the locked stop is longer than the one with WSP
    print(f"locked stop: {run['distance']:.0f} m in {run['time']:.1f} s; one fill of the "
          f"cylinders: {run['air'][0]:.4f} m^3 free air per axle")
    assert run['distance'] > 1.1 * wsp['distance']
    # one fill of the cylinders, no re-fills: the air of the WSP stop is several fills
    one_fill = run['air'][0]
    assert all(a > 3.0 * one_fill for a in wsp['air'])
    assert math.isfinite(one_fill) and one_fill > 0.0


def test_on_dry_rail_the_wsp_never_releases():
    """The paper's dry rail: the law must not take the brake's deceleration for a slide.

    mu0 = 0.3, the paper's dry rail: 5.4 kN m per axle is well below mu N r0 = 14 kN m; the law
    must not take the brake's own deceleration (about 1 m/s^2) for a slide.
    """
    root = Path(__file__).resolve().parents[1]
    run = _stop(SlipWsp(), root, rail={'friction_coefficient': [0.3]})
    assert run['stopped'] and run['released'] == 0
