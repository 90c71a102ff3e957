"""One wet rail on every shipped model: the braked vehicle rolls to a standstill without a halt.

Scenario: from 20 m/s, the left rail at mu = 0.05 from 50 m of track on (adhesion_zones.rail),
the right rail dry (0.3); 6 kN m of brake torque on every axle from t = 0. The wet wheel slides
at its Coulomb limit and the dry one carries the rest: a yaw moment that turns the wheelsets,
which the sprung mass's yaw restraint (frame.yaw_stiffness, not in the paper) or nothing but the
suspension and the creep forces resists. Every model brakes to a standstill, except the
paper's single-wheelset bogie as published (no yaw restraint at all): it turns across the track
(test_the_bare_single_wheelset_turns_across_the_track_and_the_halt_says_derailment) as soon as
the wet wheel slides, and brakes straight to a standstill below that
(test_the_bare_single_wheelset_brakes_straight_while_no_wheel_slides).

Reference: the Eq. 3 limit of a wheelset on one wet and one dry rail, ``(mu_wet + mu_dry) / 2
N r0`` (brake.py, static form), is 8.2 kN m (N = 110 kN, r0 = 0.425 m) and 8.8 kN m on the
four-axle vehicle (N = 109 kN, r0 = 0.46 m): 6 kN m lies below it, so every wheelset keeps
rolling. The brakes alone decelerate the vehicle as paper Eq. 2 says, ``n T / (r0 M + n Iyy /
r0)`` (M the whole vehicle's mass, n axles); the creep forces of the yawed wheelsets only add
dissipation, so the stop comes no later than that (5 %: the roll-out of the spring forces near
standstill), and no earlier than the adhesion of the two rails allows, ``V0 / ((mu_wet +
mu_dry) / 2 g)``. The soft primary suspension of the paper (Table 1) lets the bogies' wheelsets
yaw by 0.11-0.17 rad here (the brake force difference of the two wheels, 6 kN m of yaw
moment, on 0.13 MN m/rad of primary yaw stiffness).
"""
import pytest

from bogie_sim_ros.physics.constants import GRAVITY
from bogie_sim_ros.physics.errors import SimulationError
from bogie_sim_ros.physics.simulation import Simulation

V0 = 20.0
TORQUE = 6000.0
MU_WET, MU_DRY = 0.05, 0.3
RESTRAINT = {'frame.yaw_stiffness': 1e5, 'frame.yaw_damping': 2e4}   # single_wheelset_bogie.yaml
BARE = {'frame.yaw_stiffness': 0.0, 'frame.yaw_damping': 0.0}

CASES = {
    # the four-axle vehicle has no frame restraint to ground (frame.* are not its parameters)
    'single_wheelset, restrained': ('config/single_wheelset_bogie.yaml', RESTRAINT),
    'two_wheelset, bare': ('config/two_wheelset_bogie.yaml', BARE),
    'two_wheelset, restrained': ('config/two_wheelset_bogie.yaml', RESTRAINT),
    'four_axle_vehicle': ('config/four_axle_vehicle.yaml', {}),
}


def _total_mass(p):
    n = p['num_wheelsets']
    if p['model'] == 'four_axle_vehicle':
        return p['car_body.mass'] + 2 * p['bogie.mass'] + n * p['wheelset.mass']
    return p['frame.mass'] + n * p['wheelset.mass']


def _run(path, extra, torque=TORQUE):
    over = {'initial_speed': V0, 'friction_coefficient': [MU_DRY],
            'adhesion_zones.start': [50.0], 'adhesion_zones.end': [1e5],
            'adhesion_zones.friction_coefficient': [MU_WET],
            'adhesion_zones.rail': ['left'], **extra}
    sim = Simulation.from_params_file(path, overrides=over)
    for i in range(sim.num_wheelsets):
        sim.set_brake_torque(i, torque)
    return sim


@pytest.mark.slow
def test_the_bare_single_wheelset_turns_across_the_track_and_the_halt_says_derailment():
    # The paper's single-wheelset bogie as published: its sprung mass is free in yaw and tied to
    # the wheelset only, so nothing but the creep forces holds the yaw moment of the two
    # wheels' brake force difference (about 6 kN m, as above), and those saturate on the wet
    # rail: the wheelset and its sprung mass turn until a wheel no longer rests on its rail
    # (constants.TABLE_YAW_MAX). The model cannot go on from there; the halt says why.
    sim = _run('config/single_wheelset_bogie.yaml', BARE)
    with pytest.raises(SimulationError, match='derailment, the yaw is beyond 300 mrad'):
        sim.advance(20.0)
    assert abs(sim.wheelsets[0].yaw) >= 0.29
    assert sim.wheelsets[0].speed > 10.0      # it leaves the rails long before it stops


@pytest.mark.slow
def test_the_bare_single_wheelset_brakes_straight_while_no_wheel_slides():
    # The same bogie below the wet wheel's adhesion limit: on a rigid axle both wheels have the
    # same longitudinal creepage, so the same creep force while neither saturates, and the brake
    # gives no yaw moment. The limit is the axle torque at which the wet wheel saturates while
    # the dry one carries as much, 2 mu_wet N r0 = 2.34 kN m (N = 55 kN a wheel, r0 = 0.425 m);
    # 2 kN m lies below it (2.6 kN m, above it, turns the bogie across the track like 6 kN m).
    torque = 2000.0
    sim = _run('config/single_wheelset_bogie.yaml', BARE, torque)
    p = dict(sim.params, num_wheelsets=1)
    r0 = p['wheel_radius']
    assert torque < 2 * MU_WET * 0.5 * GRAVITY * _total_mass(p) * r0
    decel = torque / (r0 * _total_mass(p) + p['wheelset.inertia'][1] / r0)
    t_stop = V0 / decel
    yaw_max = 0.0
    while sim.time < 1.15 * t_stop and abs(sim.wheelsets[0].speed) > 1e-3:
        sim.advance(0.1)       # a halt raises SimulationError: the test fails with its cause
        yaw_max = max(yaw_max, abs(sim.wheelsets[0].yaw))
        assert not sim.wheelsets[0].skid or sim.wheelsets[0].speed < 0.5
    assert sim.fault is None
    assert abs(sim.wheelsets[0].speed) <= 1e-3
    # Eq. 2 with the brake alone: the creep forces only add dissipation (5 %, as above)
    assert sim.time <= 1.05 * t_stop
    # straight: within 1 mrad, against the 300 mrad it reaches above the limit (S1002's
    # contact jump 0.2 mm off centre, doc/model.md, lets the wheelset wander a little)
    assert yaw_max < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize('case', list(CASES))
def test_one_wet_rail_brakes_to_standstill_without_a_halt(case):
    sim = _run(*CASES[case])
    n = sim.num_wheelsets
    p = dict(sim.params, num_wheelsets=n)
    r0 = p['wheel_radius']
    decel = n * TORQUE / (r0 * _total_mass(p) + n * p['wheelset.inertia'][1] / r0)
    t_stop = V0 / decel
    yaw_max = 0.0
    skidded = False
    while sim.time < 1.15 * t_stop and max(abs(ws.speed) for ws in sim.wheelsets) > 1e-3:
        sim.advance(0.05)      # a halt raises SimulationError: the test fails with its cause
        yaw_max = max(yaw_max, *(abs(ws.yaw) for ws in sim.wheelsets))
        skidded |= any(ws.skid for ws in sim.wheelsets if ws.speed > 0.5)
    speeds = [ws.speed for ws in sim.wheelsets]
    print(f'{case}: stopped at {sim.time:.2f} s (Eq. 2: {t_stop:.2f} s), largest |yaw| '
          f'{1e3 * yaw_max:.2f} mrad')
    assert sim.fault is None
    assert max(abs(v) for v in speeds) <= 1e-3, speeds
    assert V0 / (0.5 * (MU_WET + MU_DRY) * GRAVITY) <= sim.time <= 1.05 * t_stop
    # no axle locked: below the one-wet-rail Eq. 3 limit every wheelset rolls
    limit = 0.5 * (MU_WET + MU_DRY) * GRAVITY * _total_mass(p) / n * r0
    assert TORQUE < limit
    assert not skidded
