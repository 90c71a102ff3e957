"""Time integration of the multibody model (paper section 4.3).

The step kernels and the stepper objects.

One kernel solves Eq. (4) for a step (:func:`semi_implicit_step`: the linearly implicit Euler
step, with :func:`_velocity_update`); two steppers use it:

* :class:`FixedStepIntegrator` - real time: steps of fixed length ``1 / physics_rate`` with
  bounded cost, stable through the stiff creep coupling of the spin degree of freedom down to
  standstill; by default extrapolated to second order (:func:`extrapolated_step`), the loop
  in compiled code (:func:`run_steps`, the one way into it).
* :class:`AdaptiveIntegrator` - offline accuracy: the same step with Richardson extrapolation
  (one step of h against two of h/2 gives a second-order solution and an error estimate, the
  first column of Deuflhard's linearly implicit Euler extrapolation, a Rosenbrock-type
  Runge-Kutta method) and step-size control.

Both borrow the shape of ``scipy.integrate.OdeSolver``: a small object with counters
(``nstep``, ``nreject``) whose one method ``run(state, commands, nsteps, time, adhesion)``
advances a state held by the caller (:class:`simulation.Simulation`) by physics steps, with
the plant and adhesion hooks around each. The kernels take the model, the commands, the state
and the work storage as the bundles of :mod:`.model` (bundle.py; State a namedtuple).
"""
import math

import numpy as np

from ._jit import JIT_ENABLED, njit
from .adhesion import adhesion_after_step, adhesion_before_step
from .bundle import ArrayBundle, BundleType, define_bundle, namedtuple_bundle, uncounted
from .linalg import solve_block
from .model import (
    ISPIN,
    IX,
    NQB,
    O_MU,
    O_N,
    O_NF,
    O_POWER,
    O_R,
    O_SLIP,
    O_TB,
    O_TRACK_X,
    P_VMIN,
    ST_NONFINITE,
    ST_OK,
    ST_TABLE_RANGE,
    assemble,
    body_constraint_rows,
    constraint_block_solve,
    copy_matrix,
    copy_state,
    copy_state_into,
    copy_vector,
    loads_from_multipliers,
    nth_row,
    outside_table,
    project_dependent,
    start_state,
    trial_state,
)
from .plant import plant_after_step, plant_before_step

__all__ = [
    'STEP_ARGS_FIELDS',
    'AdaptiveIntegrator',
    'FixedStepIntegrator',
    'StepArgs',
    'brake_regime_changed',
    'extrapolated_step',
    'run_steps',
    'semi_implicit_step',
]

# projected Gauss-Seidel sweeps of the brakes' friction problem (coupled only through the
# frame: a few sweeps converge to round-off for two or four wheelsets)
BRAKE_SWEEPS = 20

# fixed-point iterations on the creep secant in a step whose applied creep force would exceed
# the friction limit (:func:`_creep_limited_update`), and their tolerance on the velocities
# (m/s, rad/s): the iteration contracts by mu N / A per sweep (A: the drive beyond friction),
# fast for a large excess and slow only where the excess, and so the error, is small
SECANT_ITERATIONS = 12
SECANT_TOL = 1e-7
# relative margin of the friction-limit test: a sliding contact whose slip velocity grows
# within the step applies slightly more than mu N through the start-of-step secant; below this
# margin (0.1 %) it is left to the one linear solve
CREEP_LIMIT_MARGIN = 1e-3


@njit
def _brake_friction_torques(h, u, Bq, acc_cols, brake_torque, tau, W, bvec):
    """Brake friction torques tau (N m): projected Gauss-Seidel on ``|tau_i| <= T_i``.

    ``W = h Bq A^-1 Bq^T`` is the Delassus matrix of the brakes and ``b = Bq (u + h a_0)`` the
    relative spin rates without brake torque; tau_i makes the new rate ``b_i + W_i tau = 0``
    where that needs no more than T_i (sticking) and is ``-T_i sign`` otherwise (sliding).

    Parameters
    ----------
    h : float
        Step, s.
    u : ndarray (n,)
    Bq : ndarray (nw, n)
        Generalised force of a unit brake torque per wheelset.
    acc_cols : ndarray (n, 1 + nw)
        Accelerations of the applied forces (column 0) and of each unit brake torque.
    brake_torque : ndarray (nw,)
        Torque limits T_i, N m.
    tau : ndarray (nw,)
        Output.
    W, bvec : ndarray (nw, nw), (nw,)
        Storage.
    """
    nw = Bq.shape[0]
    n = Bq.shape[1]
    for i in range(nw):
        # Bq is sparse (a brake acts on its wheelset's spin and its frame's pitch): the sums
        # run over its nonzero entries only, in the same order (a zero term adds nothing)
        s = 0.0
        for k in range(nw):
            W[i, k] = 0.0
        for j in range(n):
            b = Bq[i, j]
            if b == 0.0:
                continue
            s += b * (u[j] + h * acc_cols[j, 0])
            for k in range(nw):
                W[i, k] += b * acc_cols[j, 1 + k]
        bvec[i] = s
        tau[i] = 0.0
        for k in range(nw):
            W[i, k] = h * W[i, k]
    for _ in range(BRAKE_SWEEPS):
        changed = False
        for i in range(nw):
            limit = brake_torque[i]
            if limit <= 0.0:
                tau[i] = 0.0
                continue
            s = bvec[i]
            for k in range(nw):
                if k != i:
                    s += W[i, k] * tau[k]
            t_new = min(limit, max(-limit, -s / W[i, i]))
            changed = changed or t_new != tau[i]
            tau[i] = t_new
        # a sweep that changes nothing is the fixed point: further sweeps repeat it
        if nw == 1 or not changed:
            break


@njit(inline='always')
def _brake_acts_on(model, k, b):
    """Return True if wheelset k's brake torque acts on body b: its wheelset or its frame.

    ``Bq[k]`` (:func:`model_bodies.brake_generalised_force`) is zero on every other body, so
    is the solution of a block for it: those right-hand sides are left out of the block.
    """
    return k == b or model.wheelset_parent[k] == b


@njit
def _body_block(h, model, work, D, Q, u, b):
    """Fill ``work.blk`` with body b's block of Eq. (4) and ``work.X`` with its right-hand sides.

    Block ``M + h D + h^2 K``; right-hand sides in the order of
    :func:`_body_blocks_and_schur`. Returns the body's constraint rows ``rc, rp``
    (:func:`body_constraint_rows`), their count and the column of the first constraint
    right-hand side (1 + the number of brakes acting on the body).
    """
    M, K, C, Bq, X, blk = work.M, work.K, work.C, work.Bq, work.X, work.blk
    o = NQB * b
    rc, rp = body_constraint_rows(Bq.shape[0], model.body_pitch_fixed, b)
    cnt = (2 if rc >= 0 else 0) + (1 if rp >= 0 else 0)
    for i in range(NQB):
        ku = 0.0
        for j in range(NQB):
            blk[i, j] = M[o + i, o + j] + h * (D[o + i, o + j] + h * K[o + i, o + j])
            ku += K[o + i, o + j] * u[o + j]
        X[o + i, 0] = Q[o + i] - h * ku
    nc = 1
    for k in range(Bq.shape[0]):
        if _brake_acts_on(model, k, b):
            for i in range(NQB):
                X[o + i, nc] = Bq[k, o + i]
            nc += 1
    for t in range(cnt):
        r = nth_row(t, rc, rp)
        for i in range(NQB):
            X[o + i, nc + t] = C[r, o + i]
    return rc, rp, cnt, nc


@njit
def _body_blocks_and_schur(h, model, work, D, Q, u):
    """Solve each body's block of Eq. (4), fill the Schur complement (:func:`_velocity_update`).

    Each body's 6x6 block ``M + h D + h^2 K`` is solved for its right-hand sides into
    ``work.X``, in this order: ``Q - h K u``, the unit torques of the brakes that act on the
    body (:func:`_brake_acts_on`, by wheelset), its own constraint rows' columns of ``C_q^T``.
    Its constraint rows of ``S = C_q A^-1 C_q^T`` and of ``C X_rhs - [Q_d, 0...]`` (one column
    per right-hand side of the whole system: Q, then one unit brake torque per wheelset, zero
    where the brake does not act on the body) go to ``work.schur`` and ``work.lam``. Returns
    False on a singular block.
    """
    C, Qd, X, S, L = work.C, work.Qd, work.X, work.schur, work.lam
    nw = work.Bq.shape[0]
    m = C.shape[0]
    for r in range(m):
        for c in range(m):
            S[r, c] = 0.0
    for b in range(model.body_mass.shape[0]):
        o = NQB * b
        rc, rp, cnt, nc = _body_block(h, model, work, D, Q, u, b)
        if not solve_block(work.blk, 0, X, o, NQB, nc + cnt):
            return False
        # this body's rows of the Schur complement S lambda = C X_rhs - [Q_d, 0...]
        for t in range(cnt):
            r = nth_row(t, rc, rp)
            for t2 in range(cnt):
                acc = 0.0
                for j in range(o, o + NQB):
                    acc += C[r, j] * X[j, nc + t2]
                S[r, nth_row(t2, rc, rp)] = acc
            acc = 0.0
            for j in range(o, o + NQB):
                acc += C[r, j] * X[j, 0]
            L[r, 0] = acc - Qd[r]
            c = 1
            for k in range(nw):
                if _brake_acts_on(model, k, b):
                    acc = 0.0
                    for j in range(o, o + NQB):
                        acc += C[r, j] * X[j, c]
                    L[r, 1 + k] = acc
                    c += 1
                else:
                    L[r, 1 + k] = 0.0
    return True


@njit
def _accelerations(model, X, L, acc_cols):
    """Fill ``acc_cols`` with the accelerations per right-hand side, ``a = X_rhs - X_C lambda``.

    Body by body: :func:`_body_blocks_and_schur` gave X (its column order), the Schur solve
    lambda in L; a brake that does not act on a body gives it no acceleration.
    """
    nw, pitch_fixed = model.wheelset_parent.shape[0], model.body_pitch_fixed
    for b in range(model.body_mass.shape[0]):
        o = NQB * b
        rc, rp = body_constraint_rows(nw, pitch_fixed, b)
        cnt = (2 if rc >= 0 else 0) + (1 if rp >= 0 else 0)
        nc = 1
        for k in range(nw):
            if _brake_acts_on(model, k, b):
                nc += 1
        for j in range(o, o + NQB):
            v = X[j, 0]
            for t in range(cnt):
                v -= X[j, nc + t] * L[nth_row(t, rc, rp), 0]
            acc_cols[j, 0] = v
        c = 1
        for k in range(nw):
            if _brake_acts_on(model, k, b):
                for j in range(o, o + NQB):
                    v = X[j, c]
                    for t in range(cnt):
                        v -= X[j, nc + t] * L[nth_row(t, rc, rp), 1 + k]
                    acc_cols[j, 1 + k] = v
                c += 1
            else:
                for j in range(o, o + NQB):
                    acc_cols[j, 1 + k] = 0.0


@njit
def _tread_loads(L, tau, nmap, loads):
    """Fill ``loads`` with the tread normal loads (N) from each wheelset's two multipliers.

    ``L``: the multipliers per right-hand side (Q, then one unit brake torque per wheelset);
    ``tau``: the brake torques the brakes' friction problem gave.
    """
    nw = tau.shape[0]
    for i in range(nw):
        l0 = L[2 * i, 0]
        l1 = L[2 * i + 1, 0]
        for b in range(nw):
            l0 += L[2 * i, 1 + b] * tau[b]
            l1 += L[2 * i + 1, 1 + b] * tau[b]
        left, right = loads_from_multipliers(nmap[i], l0, l1)
        loads[i, 0] = left
        loads[i, 1] = right


@njit
def _velocity_update(h, model, commands, state, work, D, Q, project):
    """Solve Eq. (4) linearly implicitly for one step of h and update the state in place.

    ``(M + h D + h^2 K) a + C_q^T lambda = Q - h K u``, ``C_q a = Q_d`` (D: secant creep and
    flange damping, K: flange stiffness; implicit Euler in the velocities for both). The matrix
    is block diagonal (one 6x6 block per body: those forces act within a body), and so is the
    m x m Schur complement ``C_q A^-1 C_q^T`` (each constraint acts within one body,
    :func:`model_bodies.body_constraint_rows`): the system is solved by blocks, each block's
    products over its own coordinates and rows (the products with the zeros elsewhere are left
    out, not changed). The right-hand side carries one extra column per brake (unit brake
    torque), for the brakes' friction problem (:func:`_brake_friction_torques`); a body's block
    is solved for the columns of the brakes that act on it only. Then
    ``q += h u_new`` (symplectic Euler), the dependent coordinates are projected onto the
    constraints (if ``project``) and the multipliers mapped to the tread normal loads (N).

    Parameters
    ----------
    h : float
        Step, s.
    model : ModelData
    commands : Commands
    state : State
        Updated in place (q, u, tread_normal_loads, out).
    work : Work
        An assembly of Eq. (4) at the state (:func:`model.assemble`), read only; its solve
        and projection storage is written.
    D, Q : ndarray
        The secant damping and the forces to solve with: ``work.D``, ``work.Q``, or those of a
        re-evaluated secant (:func:`_creep_limited_update`).
    project : bool
        Project onto the constraints (:func:`model.project_dependent`); False where the caller
        projects a combination of this solution (:func:`extrapolated_step`).

    Returns
    -------
    int
        Status code ST_*.
    """
    q, u, out = state.q, state.u, state.out
    Bq = work.Bq
    nw = Bq.shape[0]
    nb = model.body_mass.shape[0]
    n = NQB * nb
    X, L, acc_cols = work.X, work.lam, work.acc
    if not _body_blocks_and_schur(h, model, work, D, Q, u):
        return ST_NONFINITE
    if not constraint_block_solve(model, work.schur, L):
        return ST_NONFINITE
    _accelerations(model, X, L, acc_cols)
    tau = work.tau
    _brake_friction_torques(h, u, Bq, acc_cols, commands.brake_torque, tau, work.delassus,
                            work.bvec)
    for i in range(nw):
        out[i, O_TB] = abs(tau[i])
    for j in range(n):
        v = acc_cols[j, 0]
        for b in range(nw):
            v += acc_cols[j, 1 + b] * tau[b]
        u[j] += h * v
    _tread_loads(L, tau, work.nmap, state.tread_normal_loads)
    for j in range(n):
        q[j] += h * u[j]
    status = ST_OK
    if project:
        if project_dependent(q, u, model, work) != 0:
            status = ST_TABLE_RANGE
    elif outside_table(q, model) != 0:
        # not projected: the range test of the projection alone (a step that crosses the
        # table's edge in one of its solutions halts there)
        status = ST_TABLE_RANGE
    v_min = model.P[P_VMIN]
    for i in range(nw):
        base = NQB * i
        V = u[base + IX]
        r_mean = 0.5 * (out[i, O_R] + out[i, O_R + 1])
        out[i, O_SLIP] = (V - u[base + ISPIN] * r_mean) / math.sqrt(V * V + v_min * v_min)
    for j in range(n):
        if not (math.isfinite(q[j]) and math.isfinite(u[j])):
            return ST_NONFINITE
    return status


@njit
def _creep_over_limit(model, state, D):
    """Return True if the creep force the step applied exceeds friction.

    The creep force is ``-D u_new`` per wheelset (D at the start of the step); it exceeds
    friction along x beyond ``sum mu N`` of the wheelset's contacts, or about the axle beyond
    ``sum mu N r`` (the contacts' normal loads and radii of the assembly, ``state.out``;
    flanges at their side's tread radius bound above by the largest).
    """
    u, out = state.u, state.out
    nw = model.wheelset_parent.shape[0]
    for i in range(nw):
        base = NQB * i
        limit = 0.0
        r_max = max(out[i, O_R], out[i, O_R + 1])
        for side in range(2):
            limit += out[i, O_MU + side] * (out[i, O_N + side] + out[i, O_NF + side])
        limit *= 1.0 + CREEP_LIMIT_MARGIN
        fx = 0.0
        t_spin = 0.0
        for j in range(NQB):
            fx -= D[base + IX, base + j] * u[base + j]
            t_spin -= D[base + ISPIN, base + j] * u[base + j]
        if abs(fx) > limit or abs(t_spin) > limit * r_max:
            return True
    return False


@njit
def _creep_limited_update(h, model, commands, state, work, scratch, project):
    """:func:`_velocity_update`, with the creep force implicit where it saturates.

    The linearly implicit step applies the creep force ``-D(u_0) u_new``: the secant at the
    start of the step. From rest that is Kalker's initial slope, and a slip reached within the
    step would get a force far above mu N (a wheelset pulling away at full traction would gain
    in one step ten times the speed friction allows). Where the applied force exceeds the
    friction limit (:func:`_creep_over_limit`), the secant is evaluated again at the new
    velocities, ``D_k = D(q_0, u_k)`` (an assembly at u_k), and the step solved again with
    ``-D_k u_{k+1}`` in place of ``-D(u_0) u_new`` (the other forces stay at the start of the
    step): a fixed point on the secant, which for a saturating law converges monotonically to
    the step with the creep force at the end of the step (backward Euler in the creep; scalar
    model ``u_{k+1} = A / (B + mu N / u_k)``, contraction mu N / A < 1). Steps within friction
    (rolling, braking at a sliding slip that falls) take the one solve as before.

    ``scratch`` (a Work) holds the assemblies at u_k (and the start and trial states in its
    state storage): ``work`` is read again by the caller. ``project``: as
    :func:`_velocity_update`.
    """
    start = start_state(scratch)
    copy_state_into(state, start)
    st = _velocity_update(h, model, commands, state, work, work.D, work.Q, project)
    if st == ST_NONFINITE or not _creep_over_limit(model, state, work.D):
        return st
    n = state.u.shape[0]
    Q2 = scratch.Q2
    trial = trial_state(scratch)
    copy_state_into(start, trial)
    u_k = scratch.uk
    copy_vector(state.u, u_k)
    for _ in range(SECANT_ITERATIONS):
        copy_vector(start.q, trial.q)
        copy_vector(u_k, trial.u)
        copy_matrix(start.tread_normal_loads, trial.tread_normal_loads)
        copy_matrix(start.out, trial.out)
        assemble(model, commands, trial, scratch)
        # forces of the start of the step with the creep term -D_0 u_0 swapped for -D_k u_0
        # (the solve then applies -D_k u_new); D is block diagonal by body
        # (:func:`_velocity_update`): each row's sum runs over its body's block
        D_k, D_0, Q_0, u_0 = scratch.D, work.D, work.Q, start.u
        for r_ in range(n):
            acc = Q_0[r_]
            o = NQB * (r_ // NQB)
            for c_ in range(o, o + NQB):
                acc -= (D_k[r_, c_] - D_0[r_, c_]) * u_0[c_]
            Q2[r_] = acc
        copy_vector(start.q, state.q)
        copy_vector(start.u, state.u)
        copy_matrix(start.tread_normal_loads, state.tread_normal_loads)
        copy_matrix(trial.out, state.out)       # the contacts' outputs at u_k: the forces applied
        st = _velocity_update(h, model, commands, state, work, scratch.D, Q2, project)
        if st == ST_NONFINITE:
            return st
        change = 0.0
        for j in range(n):
            change = max(change, abs(state.u[j] - u_k[j]))
            u_k[j] = state.u[j]
        # done when the force applied, -D_k u_new, is within friction (or the fixed point is
        # reached): one re-solve in most steps, so pulling away costs little more than rolling
        if change < SECANT_TOL or not _creep_over_limit(model, state, scratch.D):
            break
    return st


@njit
def semi_implicit_step(h, model, commands, state, work, scratch):
    """One fixed step of the linearly implicit (semi-implicit) Euler scheme.

    Velocities: ``(M + h D) a + C_q^T lambda = Q`` with the secant creep damping ``D``
    (stable through the 1/V stiffness of the creep coupling down to standstill, and it never
    lets a slip velocity change sign within a step by the creep force alone), ``C_q a = Q_d``.
    Brakes are friction torques (see :func:`_velocity_update`): a brake never drives a wheel
    backwards and holds it at standstill. Positions: ``q += h u_new``, then the dependent
    coordinates are projected onto the constraints. Returns the status code. ``work`` holds the
    assembly, ``scratch`` (a second Work) the re-evaluated secants of a saturating creep force.
    """
    return _semi_implicit(h, model, commands, state, work, scratch, True)


@njit
def _semi_implicit(h, model, commands, state, work, scratch, project):
    """:func:`semi_implicit_step`, projected onto the constraints if ``project``."""
    status = assemble(model, commands, state, work)
    st = _creep_limited_update(h, model, commands, state, work, scratch, project)
    return st if st != ST_OK else status


@njit
def brake_regime_changed(brake_torque, out_a, out_b):
    """Return True if a brake sticks in one of two solutions of a step and slides in the other.

    ``out_a``, ``out_b``: the outputs (``State.out``) of the two; a brake sticks where its
    friction torque (O_TB) is below its limit. Across that switch the friction torque is not
    smooth and the two solutions are not comparable: Richardson extrapolation
    (:func:`extrapolated_step`, :class:`AdaptiveIntegrator`) is not applied to the step.
    """
    for i in range(brake_torque.shape[0]):
        limit = brake_torque[i] * (1.0 - 1e-12)
        if brake_torque[i] > 0.0 and ((out_a[i, O_TB] < limit) != (out_b[i, O_TB] < limit)):
            return True
    return False


@njit
def extrapolated_step(h, model, commands, state, work, scratch):
    """One fixed step of length h, second order: Richardson extrapolation of the Euler step.

    The semi-implicit step is extrapolated as ``2 y(h/2 + h/2) - y(h)`` (the first extrapolated
    column of Deuflhard's linearly implicit Euler extrapolation, a Rosenbrock-type method; stiff
    decay is kept: the stability function tends to 0 for z -> -inf). The step of h and the
    first step of h/2 start from the same state and share one assembly of Eq. (4). Only the
    state the second half step starts from and the extrapolated state are projected onto the
    constraints: the projected coordinates (z, roll, a fixed pitch) of the two solutions
    combined are set again by the last projection, and their velocity corrections (removing
    an O(h^2) drift normal to constraints that differ by O(h^2) from the final ones) would
    change the projected result by O(h^4) only.

    Where a brake changes between sticking and sliding within the step the two solutions
    are not comparable (the friction torque is non-smooth there) and the two half steps are
    taken as they are (first order for that one step), so a brake never drives a wheel
    backwards. Returns the status code.
    """
    status = assemble(model, commands, state, work)
    full = start_state(work)     # work's state storage: the solution of the full step
    copy_state_into(state, full)
    st1 = _creep_limited_update(h, model, commands, full, work, scratch, False)
    st = _creep_limited_update(0.5 * h, model, commands, state, work, scratch, True)
    if st == ST_OK:
        st = _semi_implicit(0.5 * h, model, commands, state, work, scratch, False)
    if st != ST_OK or st1 != ST_OK:
        return st if st != ST_OK else st1
    q, u = state.q, state.u
    if brake_regime_changed(commands.brake_torque, state.out, full.out):
        # the two half steps as they are
        if project_dependent(q, u, model, work) != 0:
            return ST_TABLE_RANGE
        return status
    for j in range(q.shape[0]):
        q[j] = 2.0 * q[j] - full.q[j]
        u[j] = 2.0 * u[j] - full.u[j]
    if project_dependent(q, u, model, work) != 0:
        return ST_TABLE_RANGE
    return status


# The arrays of a run are the same from step to step (changed in place): they are bound once
# into one bundle (bundle.py: one pointer for numba to unbox per call, where the ~70 arrays
# given one by one would each be typed and unboxed at every call from Python), and the step
# loop takes that bundle.
STEP_ARGS_FIELDS = (
    'model',        # ModelData
    'commands',     # Commands
    'state',        # State
    'work',         # Work: the assembly of the step
    'scratch',      # Work: the re-evaluated secants of a saturating creep force
    'plant',        # PlantData (plant.py): brake actuators and speed sensors
    'adhesion',     # AdhesionData (adhesion.py): friction along the track, rail memory
)
_STEP_ARGS_DOC = 'The arrays of a run that the step loop takes (STEP_ARGS_FIELDS).'
if JIT_ENABLED:
    class StepArgsType(BundleType):
        """numba type of :class:`StepArgs`."""

    class StepArgs(ArrayBundle):
        """The arrays of a run that the step loop takes (STEP_ARGS_FIELDS)."""

    @njit
    def _new_step_args(*bundles):
        return StepArgs(*uncounted(bundles))

    define_bundle(StepArgs, StepArgsType, STEP_ARGS_FIELDS, _new_step_args)
else:
    StepArgs = namedtuple_bundle('StepArgs', STEP_ARGS_FIELDS, _STEP_ARGS_DOC)


@njit
def run_steps(nsteps, order, h, args, time, lift_in, lift_stride):
    """Run the step loop: up to ``nsteps`` fixed steps of h, to the first bad status.

    ``order`` 1: semi-implicit Euler, 2: extrapolated. ``args`` is the run's
    :class:`StepArgs`; ``time`` the time (s of the run) at the first step. The wheel-lift
    check (simulation.py) comes after step ``lift_in`` and then every ``lift_stride`` steps
    (``lift_stride`` 0: none): the loop also stops after a check step whose tread normal loads
    are not all >= 0, for the caller to judge.

    Per-step add-ons are called here, inside the compiled loop, at the marked points; each is
    an njit kernel over its own state arrays (the plant's and the adhesion's bundles).

    Returns (steps done, status of the last step).
    """
    model, commands, state = args.model, args.commands, args.state
    work, scratch, plant, adhesion = args.work, args.scratch, args.plant, args.adhesion
    # the arrays the hooks take, read once (the bundles' fields and the column views of
    # state.out are the same arrays at every step)
    q, u, loads = state.q, state.u, state.tread_normal_loads
    brake_torque, mu, falling = (commands.brake_torque, commands.friction_coefficient,
                                 commands.falling_friction)
    track_x = state.out[:, O_TRACK_X:O_TRACK_X + 2]
    power = state.out[:, O_POWER:O_POWER + 2]
    status = ST_OK
    done = 0
    for _ in range(nsteps):
        # --- before the step -------------------------------------------------------------
        # brake actuator (brake_actuator.py): advance the actuator by h and write the
        #   torque it applies into commands.brake_torque[i] (N m, a friction-torque limit).
        plant_before_step(h, plant, u, q, brake_torque)
        # adhesion (adhesion.py): friction coefficient per contact at the contacts'
        #   track x (state.out[:, O_TRACK_X]) into commands.friction_coefficient[i, side].
        adhesion_before_step(adhesion, track_x, time + done * h, mu, falling)
        if order == 2:
            status = extrapolated_step(h, model, commands, state, work, scratch)
        else:
            status = semi_implicit_step(h, model, commands, state, work, scratch)
        done += 1
        # --- after the step --------------------------------------------------------------
        # adhesion: deposit the step's frictional energy, state.out[:, O_POWER] * h (J)
        #   per contact, at state.out[:, O_TRACK_X] (rail cleaning).
        adhesion_after_step(adhesion, track_x, power, h)
        # speed sensor (speed_sensor.py): tooth-wheel edges from the spin angle
        #   state.q[NQB * i + ISPIN] over the step, samples due by time + h.
        plant_after_step(h, plant, q)
        if status != ST_OK:
            break
        if lift_stride > 0 and done == lift_in:
            lift_in += lift_stride
            if _any_load_negative(loads):
                break
    return done, status


@njit(inline='always')
def _any_load_negative(loads):
    for i in range(loads.shape[0]):
        for k in range(loads.shape[1]):
            if loads[i, k] < 0.0:
                return True
    return False


def _compiled_entry(dispatcher, args):
    """Return the compiled entry point of ``dispatcher`` for the types of ``args``.

    Calling it skips the dispatcher's type resolution of every argument (a microsecond a
    call, per step of the real-time node); the bound arrays keep their types. The dispatcher
    itself where there is no compiled overload for those types (numba disabled).
    """
    if not JIT_ENABLED:
        return dispatcher
    types = tuple(dispatcher.typeof_pyval(a) for a in args)
    compiled = dispatcher.overloads.get(types)
    return dispatcher if compiled is None else compiled.entry_point


class _Base:
    """What both steppers share: the model, the work storage, the plant, a step counter."""

    def __init__(self, model, plant):
        self.model = model
        self.work = model.new_work()
        self.scratch = model.new_work()
        self.plant = plant      # PlantData (plant.py), run at the loop's add-on points
        self.nstep = 0

    def bind(self, state, commands, adhesion):
        """Return the :class:`StepArgs` of a run on these arrays (for :func:`run_steps`)."""
        return StepArgs(self.model.data, commands, state, self.work, self.scratch, self.plant,
                        adhesion)

    #: True if run() stops after a wheel-lift check step with a negative load (run_steps)
    stops_at_lift = False

    def run(self, state, commands, nsteps, time, adhesion, lift_in=0, lift_stride=0):
        """Advance ``state`` in place by ``nsteps`` physics steps from ``time`` (s of the run).

        ``adhesion``: the adhesion hooks' arrays (AdhesionData). Returns (steps done, status
        of the last step); it stops at the first status other than ST_OK, and where
        :attr:`stops_at_lift`, after a wheel-lift check step (``lift_in``, ``lift_stride``:
        :func:`run_steps`) with a negative tread normal load.
        """
        raise NotImplementedError


class FixedStepIntegrator(_Base):
    """Fixed step 1 / physics_rate (real-time mode).

    ``order`` 2 (default, integrator ``extrapolated``): Richardson-extrapolated semi-implicit
    Euler, three kernel calls per step; ``order`` 1 (``semi_implicit``): one call.
    """

    stops_at_lift = True

    def __init__(self, model, dt, order=2, *, plant):
        super().__init__(model, plant)
        self.dt = float(dt)
        self.order = int(order)
        self._bound = None      # [state, commands, adhesion, their StepArgs, loop to call]

    def run(self, state, commands, nsteps, time, adhesion, lift_in=0, lift_stride=0):
        """Advance by ``nsteps`` steps in one compiled loop (:func:`run_steps`).

        The arrays are bound once per (state, commands, adhesion): the bundles are immutable,
        so the same objects hold the same arrays; after the first call the loop is called
        through its compiled entry point (:func:`_compiled_entry`). Returns (steps done,
        status).
        """
        b = self._bound
        if b is None or b[0] is not state or b[1] is not commands or b[2] is not adhesion:
            b = self._bound = [state, commands, adhesion, self.bind(state, commands, adhesion),
                               run_steps]
        call = (int(nsteps), self.order, self.dt, b[3], float(time), int(lift_in),
                int(lift_stride))
        done, st = b[4](*call)
        if b[4] is run_steps:
            b[4] = _compiled_entry(run_steps, call)
        self.nstep += done
        return done, st


class AdaptiveIntegrator(_Base):
    """Richardson-extrapolated semi-implicit Euler with error control (offline mode).

    ``rtol`` applies to each independent coordinate and velocity, scaled by
    ``max(|value|, scale)``, the scales being :attr:`Model.error_scale`: 0.1 mm (rad) for the
    coordinates, 1 mm/s (rad/s) for the velocities. A physics step of ``dt`` is made of as
    many error-controlled sub-steps as it needs; the plant and adhesion hooks run at the
    physics step around them (the kernels the compiled loop calls).
    """

    def __init__(self, model, dt, rtol=1e-6, h_min=1e-7, *, plant):
        super().__init__(model, plant)
        self.dt = float(dt)
        self.rtol = float(rtol)
        self.h_max = self.dt
        self.h_min = float(h_min)
        self.h = self.h_max
        self.nreject = 0

    def run(self, state, commands, nsteps, time, adhesion, lift_in=0, lift_stride=0):
        """Advance by ``nsteps`` physics steps of ``dt``; returns (steps done, status).

        The wheel-lift check is the caller's (:attr:`stops_at_lift` False).
        """
        dt = self.dt
        for k in range(int(nsteps)):
            t = time + k * dt
            plant_before_step(dt, self.plant, state.u, state.q, commands.brake_torque)
            out = state.out
            adhesion_before_step(adhesion, out[:, O_TRACK_X:O_TRACK_X + 2], t,
                                 commands.friction_coefficient, commands.falling_friction)
            st = self.advance_to(state, commands, t, t + dt)
            out = state.out
            adhesion_after_step(adhesion, out[:, O_TRACK_X:O_TRACK_X + 2],
                                out[:, O_POWER:O_POWER + 2], dt)
            plant_after_step(dt, self.plant, state.q)
            if st != ST_OK:
                return k + 1, st
        return int(nsteps), ST_OK

    def _one(self, state, commands, h):
        return semi_implicit_step(h, self.model.data, commands, state, self.work, self.scratch)

    def advance_to(self, state, commands, t_from, t_to):
        """Integrate from ``t_from`` to ``t_to`` exactly; returns the kernel status code."""
        t = t_from
        scale_q, scale_u = self.model.error_scale
        while t < t_to - 1e-12:
            h = min(self.h, t_to - t)
            full = copy_state(state)
            st = self._one(full, commands, h)
            half = copy_state(state)
            st2 = self._one(half, commands, 0.5 * h)
            if st2 == ST_OK:
                st2 = self._one(half, commands, 0.5 * h)
            if st != ST_OK or st2 != ST_OK:
                if h <= self.h_min:
                    return st if st != ST_OK else st2
                self.h = max(self.h_min, 0.25 * h)
                self.nreject += 1
                continue
            eq = np.max(np.abs(half.q - full.q) / (self.rtol * np.maximum(np.abs(half.q),
                                                                           scale_q)))
            eu = np.max(np.abs(half.u - full.u) / (self.rtol * np.maximum(np.abs(half.u),
                                                                           scale_u)))
            err = max(eq, eu)
            if err <= 1.0 or h <= self.h_min:
                # local extrapolation: 2 * y(h/2) - y(h), second order - except where a brake
                # changed between sticking and sliding within the step (as extrapolated_step)
                if brake_regime_changed(commands.brake_torque, half.out, full.out):
                    state.q[:], state.u[:] = half.q, half.u
                else:
                    state.q[:] = 2.0 * half.q - full.q
                    state.u[:] = 2.0 * half.u - full.u
                state.tread_normal_loads[:] = half.tread_normal_loads
                state.out[:] = half.out
                if self.model.project(state) != 0:
                    return ST_TABLE_RANGE
                t += h
                self.nstep += 1
                factor = 2.0 if err == 0.0 else min(2.0, max(0.3, 0.9 / np.sqrt(err)))
                self.h = min(self.h_max, h * factor)
            else:
                self.nreject += 1
                self.h = max(self.h_min, h * max(0.2, 0.9 / np.sqrt(err)))
        return ST_OK
