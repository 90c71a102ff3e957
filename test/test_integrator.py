"""Step kernels and steppers (integrator.py).

The block solve against a dense solve, the brake as a friction torque, the adaptive stepper against
the fixed step, the small dense solver (whole, and on a block of larger arrays).
"""
import numpy as np

from bogie_sim_ros.physics import integrator
from bogie_sim_ros.physics import model as mdl
from bogie_sim_ros.physics.linalg import gauss_solve, solve_block
from bogie_sim_ros.physics.simulation import Simulation


def test_gauss_solve_equals_numpy():
    """Partial-pivoting elimination against LAPACK on random 6x6 systems.

    3 right-hand sides (round-off: 1e-10 relative on condition numbers below ~1e3).
    """
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(6, 6)) + 3.0 * np.eye(6)
        B = rng.normal(size=(6, 3))
        X = B.copy()
        assert gauss_solve(A.copy(), X)
        np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)


def test_gauss_solve_reports_a_singular_system():
    A = np.zeros((3, 3))
    assert not gauss_solve(A, np.ones((3, 1)))


def test_solve_block_solves_the_addressed_block_only():
    """``solve_block`` on a block of larger arrays: the block's solution, the rest untouched.

    The block of A at rows/columns 4-9, the right-hand sides at rows 6-11 of B, their first 3
    columns (the step's body blocks in the columns of X); exactly :func:`gauss_solve` on
    copies of the blocks (the same elimination), and LAPACK's solution to round-off.
    """
    rng = np.random.default_rng(5)
    A = rng.normal(size=(12, 12)) + 3.0 * np.eye(12)
    B = rng.normal(size=(14, 5))
    A0, B0 = A.copy(), B.copy()
    assert solve_block(A, 4, B, 6, 6, 3)
    blk, rhs = A0[4:10, 4:10].copy(), B0[6:12, :3].copy()
    assert gauss_solve(blk, rhs)
    np.testing.assert_array_equal(B[6:12, :3], rhs)
    np.testing.assert_allclose(rhs, np.linalg.solve(A0[4:10, 4:10], B0[6:12, :3]), rtol=1e-10,
                               atol=1e-12)
    untouched = np.ones_like(B, dtype=bool)
    untouched[6:12, :3] = False
    np.testing.assert_array_equal(B[untouched], B0[untouched])
    outside = np.ones_like(A, dtype=bool)
    outside[4:10, 4:10] = False
    np.testing.assert_array_equal(A[outside], A0[outside])


def test_block_solve_equals_dense_augmented_solve():
    """The step solves Eq. (4) by body blocks and the Schur complement.

    It must equal the dense solve of the augmented matrix [[M + hD, C^T], [C, 0]] (round-off: 1e-9
    relative), checked on a disturbed two-wheelset state without brakes (independent velocities
    only: the dependent ones are re-projected after the update).
    """
    s = Simulation({'model': 'two_wheelset', 'initial_speed': 15.0})
    s.set_lateral_force(0, 20000.0)
    s.advance(0.3)
    s.set_lateral_force(0, 0.0)
    m = s.model
    n, nc = m.n_coords, m.n_constraints
    st = mdl.copy_state(s.state)
    h = s.dt
    work = m.new_work()
    mdl.assemble(m.data, s.commands, mdl.copy_state(st), work)
    M, D, Q, C, Qd = work.M, work.D, work.Q, work.C, work.Qd
    A = np.block([[M + h * D, C.T], [C, np.zeros((nc, nc))]])
    acc = np.linalg.solve(A, np.concatenate([Q, Qd]))[:n]
    u_dense = st.u + h * acc
    integrator.semi_implicit_step(h, m.data, s.commands, st, m.new_work(), m.new_work())
    dependent = {mdl.IZ, mdl.IROLL, mdl.NQB + mdl.IZ, mdl.NQB + mdl.IROLL,
                 2 * mdl.NQB + mdl.ISPIN}
    idx = [j for j in range(n) if j not in dependent]
    np.testing.assert_allclose(st.u[idx], u_dense[idx], rtol=1e-9,
                               atol=1e-9 * np.abs(u_dense).max())



def test_brake_is_friction():
    """A brake never drives a wheel backwards and holds it at standstill.

    A huge torque on a wheelset at rest leaves it at rest (exactly: the friction torque is solved,
    not applied).
    """
    s = Simulation({'initial_speed': 0.0})
    s.set_brake_torque(0, 1e5)
    s.advance(1.0)
    ws = s.wheelsets[0]
    assert ws.angular_velocity == 0.0 or abs(ws.angular_velocity) < 1e-12
    assert abs(ws.speed) < 1e-9
    assert ws.brake_torque < 1e-6   # nothing to resist: the friction torque is zero


def test_adaptive_integrator_agrees_with_fixed_step():
    """Fig. 9-like braking.

    The error-controlled integrator (rtol 1e-7) and the default second-order fixed step (1 kHz)
    agree after 1 s on speed to 3 mm/s - the fixed step resolves the instant the wheel locks to
    within one step (1 ms), and 1 ms of sliding at mu g instead of rolling deceleration is 3 mm/s -
    and on spin to 1e-3 rad/s (locked).
    """
    base = {'initial_speed': 25.0, 'brake_schedule.times': [0.2],
            'brake_schedule.wheelsets': [0], 'brake_schedule.torques': [25000.0]}
    fixed = Simulation(base)
    adaptive = Simulation({**base, 'integrator': 'adaptive', 'adaptive_tolerance': 1e-7})
    fixed.advance(1.0)
    adaptive.advance(1.0)
    a, b = fixed.wheelsets[0], adaptive.wheelsets[0]
    assert abs(a.speed - b.speed) < 3e-3
    assert abs(a.angular_velocity - b.angular_velocity) < 1e-3
