"""Multibody model (model.py).

Formulation checks (Eq. 4-6), equilibrium start, partitioning, the assembly pieces shared by the
step, the projection and energy.py.
"""
import math

import numpy as np
import pytest

from bogie_sim_ros.physics import SimulationError
from bogie_sim_ros.physics import model as mdl
from bogie_sim_ros.physics.simulation import Simulation


@pytest.fixture(scope='module')
def sim():
    return Simulation({'initial_speed': 25.0})


def _rot_kinetic_energy(angles, rates, inertia):
    R = np.empty((1, 3, 3))
    Rzx = np.empty((1, 3, 3))
    E = np.empty((1, 3, 3))
    Gb = np.empty((1, 3, 3))
    gdr = np.empty((1, 3))
    mdl.body_rotation(angles[0], angles[1], angles[2], rates[0], rates[1], rates[2], R, Rzx, E,
                      Gb, gdr, 0)
    w = Gb[0] @ rates
    return 0.5 * w @ (inertia * w), R[0], E[0], Gb[0], gdr[0]


def test_angular_velocity_maps_agree():
    """E (space axes) and G-bar (body axes) describe the same angular velocity: E = R G-bar."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        ang = rng.uniform(-0.3, 0.3, 3) + np.array([0.0, rng.uniform(-10, 10), 0.0])
        rates = rng.normal(size=3)
        _, R, E, Gb, _ = _rot_kinetic_energy(ang, rates, np.ones(3))
        np.testing.assert_allclose(E, R @ Gb, atol=1e-12)


def test_quadratic_velocity_vector_is_lagrangian():
    """Eq. 6 equals dT/dq - Mdot qdot of the rotational kinetic energy.

    Eq. 6 (Shabana's form, -Gb^T (w x I w + I Gb_dot rates)) equals dT/dq - Mdot qdot of the
    rotational kinetic energy, checked by central differences (relative 1e-6: differences of step
    1e-6 on O(1) values).
    """
    rng = np.random.default_rng(2)
    inertia = np.array([720.0, 112.0, 650.0])   # not axisymmetric, to exercise every term
    h = 1e-6
    for _ in range(10):
        ang = rng.uniform(-0.4, 0.4, 3)
        rates = rng.normal(size=3) * np.array([0.5, 50.0, 0.5])

        def mass(a, rates=rates):
            _, _, _, Gb, _ = _rot_kinetic_energy(a, rates, inertia)
            return Gb.T @ np.diag(inertia) @ Gb

        _T0, _, _, Gb, gdr = _rot_kinetic_energy(ang, rates, inertia)
        w = Gb @ rates
        qv = -Gb.T @ (np.cross(w, inertia * w) + inertia * gdr)
        dTdq = np.array([(_rot_kinetic_energy(ang + h * e, rates, inertia)[0]
                          - _rot_kinetic_energy(ang - h * e, rates, inertia)[0]) / (2 * h)
                         for e in np.eye(3)])
        mdot = sum(rates[k] * (mass(ang + h * e) - mass(ang - h * e)) / (2 * h)
                   for k, e in enumerate(np.eye(3)))
        np.testing.assert_allclose(qv, dTdq - mdot @ rates, rtol=1e-6,
                                   atol=1e-6 * np.abs(qv).max())


@pytest.mark.parametrize('profile, seconds', [('paper_profile', 2.0), ('S1002', 0.5)])
def test_starts_in_static_equilibrium(profile, seconds):
    """No input: the bogie stays in its static equilibrium.

    Nothing moves laterally or vertically (the suspension preload balances the frame weight), the
    speed is unchanged to 1e-6 m/s and each wheel carries (m_ws + m_frame) g / 2 (paper Table 2:
    11 200 kg on two wheels -> 54 936 N, to 0.5 %: the normal is tilted by the contact angle, and
    the lateral spin creep forces of a coned tread have a vertical component; 0.17 % for
    paper_profile's 0.0745 cone).

    S1002/UIC60 1:40 at 25 m/s is only 0.5 s: this pair's contact jumps 0.2 mm off centre, so
    its equivalent conicity at tiny amplitude is high and the centred run is unstable at that
    scale - round-off (1e-16 m) grows by ~1e2 per 0.5 s into a sub-mm limit cycle. That is the
    profile's physics, not a start-up transient, which would show at once.
    """
    s = Simulation({'initial_speed': 25.0, 'wheel_profile': profile})
    s.advance(seconds)
    ws = s.wheelsets[0]
    assert abs(ws.lateral_displacement) < 1e-9
    assert abs(ws.speed - 25.0) < 1e-6
    assert abs(ws.position[2]) < 1e-9
    for n in ws.normal_loads:
        assert n == pytest.approx(11200 * 9.81 / 2, rel=5e-3)


def test_coordinate_partitioning_picks_the_constrained_coordinates(sim):
    """Full-pivoting Gauss elimination picks z, roll and frame pitch as dependent coordinates.

    Gauss elimination with full pivoting on C_q (section 4.3) chooses the wheelset's z and roll and
    the frame pitch as dependent coordinates; the pivot ratio is far from 0.
    """
    work = sim.model.new_work()
    mdl.assemble(sim.model.data, sim.commands, mdl.copy_state(sim.state), work)
    C, M = work.C, work.M
    dep, ratio = mdl.choose_dependent_coordinates(C)
    assert sorted(dep) == sorted([mdl.IZ, mdl.IROLL, mdl.NQB + mdl.ISPIN])
    assert ratio > 0.1
    np.testing.assert_allclose(M, M.T, atol=1e-9)


def test_traction_accelerates():
    """Traction torque T below adhesion from rest: acceleration T / (r0 m + Iyy / r0) (Eq. 2).

    Within 1 % (creep takes a few ms to build up).
    """
    s = Simulation({'initial_speed': 0.0})
    s.set_traction_torque(0, 10000.0)
    s.advance(2.0)
    r0 = 0.5 * sum(s.wheelsets[0].rolling_radii)
    expected = 10000.0 / (r0 * 11200.0 + 112.0 / r0)
    assert s.wheelsets[0].speed / 2.0 == pytest.approx(expected, rel=1e-2)


def test_two_wheelset_static_loads():
    """Two wheelsets: each wheel carries (m_ws + m_frame / 2) g / 2 = 54 936 N (0.1 %)."""
    s = Simulation({'model': 'two_wheelset', 'initial_speed': 20.0})
    s.advance(0.5)
    for ws in s.wheelsets:
        for n in ws.normal_loads:
            assert n == pytest.approx((1200 + 10000) * 9.81 / 2, rel=1e-3)
        assert math.isclose(ws.speed, 20.0, abs_tol=1e-6)


def _slide(**overrides):
    """S1002, 25 kN m at mu = 0.05 from 30 m/s (the wheelset locks).

    A 2 kN x 20 ms lateral pulse 3 s into the slide (an undisturbed slide on the symmetric table
    stays centred).
    """
    s = Simulation({'initial_speed': 30.0, 'friction_coefficient': [0.05], **overrides})
    s.set_brake_torque(0, 25000.0)
    s.advance(3.0)
    s.apply_lateral_force(0, 2000.0, 0.02)
    return s


def test_long_slide_stays_in_the_table_with_the_yaw_restraint():
    """With the default yaw restraint the disturbed slide stays in the table.

    With the sprung mass's default yaw restraint to ground (frame.yaw_stiffness, frame.yaw_damping)
    the disturbed slide goes to standstill (30 / (0.05 g) = 61 s) without leaving the contact
    table; the yaw decays (measured 2e-10 rad at 60 s).
    """
    s = _slide()
    s.advance(61.0)
    ws = s.wheelsets[0]
    assert s.fault is None
    assert abs(ws.speed) < 1e-3
    assert abs(ws.yaw) < 1e-3          # rad


def test_yaw_divergence_of_a_slide_ends_in_a_derailment_named_so():
    """Without the yaw restraint the same slide yaws away until a wheel leaves its rail.

    The wheelset's weight on the coned treads is a negative yaw stiffness (-W lambda b), the
    sliding contact no restraint, so the yaw grows at sqrt(W lambda b / Izz) without bound
    until, at 300 mrad (physics/constants.py: the yaw where a wheel no longer rests on its
    rail), the halt says derailment. The halt comes before the 61 s stop (30 / (0.05 g)).
    """
    s = _slide(**{'frame.yaw_stiffness': 0.0, 'frame.yaw_damping': 0.0})
    with pytest.raises(SimulationError, match='derailment') as halt:
        s.advance(58.0)
    assert 'yaw' in str(halt.value)
