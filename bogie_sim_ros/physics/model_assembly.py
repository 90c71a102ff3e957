"""The assembly of Eq. (4) and the projection onto the constraints.

The spring-dampers between bodies (:func:`spring_forces`), :func:`assemble` (bodies,
wheelsets, springs in that order), the dependent coordinates' projection
(:func:`project_dependent`) and the normal loads from the constraint multipliers.
"""

import numpy as np

from ._jit import njit
from .linalg import gauss_solve, solve_block
from .model_bodies import (
    add_point_force,
    body_constraint_rows,
    body_inertia,
    body_kinematics,
    body_mass_block,
    body_rotation,
    brake_generalised_force,
    constraint_rows,
    loads_from_multipliers,
    normal_load_map,
    nth_row,
    point_jacobian,
    table_interp,
    table_interp_held,
    table_outside,
    track_shift,
    wheelset_constraints,
)
from .model_contacts import (
    wheelset_contacts,
)
from .model_layout import (
    IROLL,
    ISPIN,
    IX,
    IY,
    IYAW,
    IZ,
    NQB,
    ST_OK,
    ST_TABLE_RANGE,
    T_PHI,
    T_Z,
    State,
)
from .model_table import (
    N_MODEL_FIELDS,
)


@njit(inline='always')
def spring_state(k, spring_body, spring_point, spring_offset, q, u, Ra, omega_a, pa, pb,
                 deflection, rate):
    """Attachment points, deflection and deflection rate of spring-damper element k.

    The element joins the point ``pa = Ra[a] point_a`` of body a to ``pb = Ra[b] point_b`` of
    body b (offsets in track axes, m); ``deflection = (x_b + pb) - (x_a + pa) - offset`` (m)
    and ``rate`` its time derivative (m/s), the points moving with ``omega_a``. The force on a
    is ``K deflection + C rate - preload e_z`` (on b the opposite): ``d(deflection)/dx_a = -1``
    gives the potential ``1/2 sum K_j d_j^2 - preload d_z``. ``spring_body``,
    ``spring_point``, ``spring_offset``: the model's (ModelData) fields of those names.
    """
    a = spring_body[k, 0]
    b = spring_body[k, 1]
    for r_ in range(3):
        pa[r_] = 0.0
        pb[r_] = 0.0
        for c_ in range(3):
            pa[r_] += Ra[a, r_, c_] * spring_point[k, 0, c_]
            pb[r_] += Ra[b, r_, c_] * spring_point[k, 1, c_]
    ua, ub = NQB * a, NQB * b
    for r_ in range(3):
        deflection[r_] = q[ub + r_] + pb[r_] - q[ua + r_] - pa[r_] - spring_offset[k, r_]
    rate[0] = ((u[ub] + omega_a[b, 1] * pb[2] - omega_a[b, 2] * pb[1])
               - (u[ua] + omega_a[a, 1] * pa[2] - omega_a[a, 2] * pa[1]))
    rate[1] = ((u[ub + 1] + omega_a[b, 2] * pb[0] - omega_a[b, 0] * pb[2])
               - (u[ua + 1] + omega_a[a, 2] * pa[0] - omega_a[a, 0] * pa[2]))
    rate[2] = ((u[ub + 2] + omega_a[b, 0] * pb[1] - omega_a[b, 1] * pb[0])
               - (u[ua + 2] + omega_a[a, 0] * pa[1] - omega_a[a, 1] * pa[0]))


@njit(inline='always')
def spring_forces(model, q, u, work):
    """Generalised forces of every spring-damper element into ``work.Q``: explicit in the step.

    Section 5.1's primary spring, or any suspension element between two bodies.

    A wheelset's attachment does not spin with the wheel: the spin column of its point
    Jacobian is zero.
    """
    nw = model.wheelset_parent.shape[0]
    # the fields and the scratch rows taken once: a field read or a row view inside the loop
    # is a reference count taken and dropped per element
    spring_body, point, offset = model.spring_body, model.spring_point, model.spring_offset
    stiffness, damping = model.spring_stiffness, model.spring_damping
    preload = model.spring_preload
    Q, Ra, omega_a, E, J = work.Q, work.Ra, work.omega_a, work.E, work.jac
    vec = work.vec
    pa, pb, d, v, F = vec[0], vec[1], vec[2], vec[3], vec[4]
    for k in range(spring_body.shape[0]):
        spring_state(k, spring_body, point, offset, q, u, Ra, omega_a, pa, pb, d, v)
        for r_ in range(3):
            F[r_] = stiffness[k, r_] * d[r_] + damping[k, r_] * v[r_]
        F[2] -= preload[k]
        a = spring_body[k, 0]
        b = spring_body[k, 1]
        point_jacobian(pa, E, a, J)
        if a < nw:
            for r_ in range(3):
                J[r_, ISPIN] = 0.0
        add_point_force(Q, NQB * a, J, F)
        point_jacobian(pb, E, b, J)
        if b < nw:
            for r_ in range(3):
                J[r_, ISPIN] = 0.0
        for r_ in range(3):
            F[r_] = -F[r_]
        add_point_force(Q, NQB * b, J, F)


@njit(inline='always')
def zero_work(work):
    """Clear the parts of ``work`` an assembly writes (see the comment)."""
    # M, D and K are block diagonal (6x6 per body: inertia, the yaw restraint and the contacts
    # act within a body; the suspension is explicit, in Q): only the blocks are ever written,
    # the rest stays the zero of new_work, so only the blocks are cleared (a four-axle
    # vehicle's matrices are 42 x 42, seven blocks of 6 x 6)
    M, D, K, Q, C, Qd, Bq = work.M, work.D, work.K, work.Q, work.C, work.Qd, work.Bq
    n = M.shape[0]
    for i in range(n):
        Q[i] = 0.0
        o = NQB * (i // NQB)
        for j in range(o, o + NQB):
            M[i, j] = 0.0
            D[i, j] = 0.0
            K[i, j] = 0.0
    for i in range(C.shape[0]):
        Qd[i] = 0.0
        for j in range(n):
            C[i, j] = 0.0
    for i in range(Bq.shape[0]):
        for j in range(n):
            Bq[i, j] = 0.0


@njit
def assemble(model, commands, state, work):
    """Assemble Eq. (4) at (q, u) into ``work``.

    Mass matrix, forces, secant creep damping, flange stiffness, constraints.

    The creep forces use ``state.tread_normal_loads`` (previous step). ``work.D`` is the
    secant damping: the creep forces are ``-D @ u`` exactly at this state, which the
    integrator treats implicitly; ``work.K`` the stiffness ``-dQ/dq`` of the elastic flange
    contacts (and the yaw restraints), also implicit. ``work.Bq[i]`` is the generalised force
    of a unit brake torque on wheelset i (with its reaction); ``work.nmap[i]`` maps its normal
    loads to its constraint forces. Per-wheelset outputs go to ``state.out``.

    Parameters
    ----------
    model : ModelData
    commands : Commands
    state : State
    work : Work

    Returns
    -------
    int
        ST_OK, or ST_TABLE_RANGE if a wheelset is outside the contact table.
    """
    q, u, loads, out = state.q, state.u, state.tread_normal_loads, state.out
    Q, Bq, C, Qd = work.Q, work.Bq, work.C, work.Qd
    # the fields read once: a field read inside the loops is a reference count per wheelset
    traction_torque, lateral_force = commands.traction_torque, commands.lateral_force
    mu, falling = commands.friction_coefficient, commands.falling_friction
    pitch_fixed = model.body_pitch_fixed
    nw = model.wheelset_parent.shape[0]
    status = ST_OK
    zero_work(work)
    body_kinematics(model, q, u, work)
    body_inertia(model, q, u, work)
    row = 0
    for i in range(nw):
        if wheelset_constraints(i, model, q, u, work, row) != 0:
            status = ST_TABLE_RANGE
        row += 2
        brake_generalised_force(i, model, work)
        traction = traction_torque[i]
        for j in range(Q.shape[0]):
            Q[j] += Bq[i, j] * traction
        Q[NQB * i + IY] += lateral_force[i]
    # the contacts of a wheelset add to its own coordinates only, where the traction of the
    # others adds exact zeros: their sums are those of contacts taken wheelset by wheelset
    wheelset_contacts(model, q, u, loads, mu, falling, work, out)
    spring_forces(model, q, u, work)
    for b in range(pitch_fixed.shape[0]):
        if pitch_fixed[b] != 0.0:
            C[row, NQB * b + ISPIN] = 1.0
            Qd[row] = 0.0
            row += 1
    return status


@njit
def normal_loads_from_multipliers(q, model, lam, tread_normal_loads):
    """Map the constraint multipliers of each wheelset to left/right tread normal loads (N).

    ``lam`` (m,): multipliers of C_q's rows (two per wheelset first); ``tread_normal_loads``
    (nw, 2): output. See :func:`normal_load_map`.
    """
    vals = np.empty(N_MODEL_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    nmap = np.empty((2, 2))
    for i in range(model.wheelset_parent.shape[0]):
        base = NQB * i
        yt, _, _ = track_shift(q[base + IX], model.P)
        table_interp(model.table_meta, model.table_data, q[base + IY] - yt, q[base + IYAW],
                     vals, dz, dphi)
        normal_load_map(vals, q[base + IYAW], nmap)
        left, right = loads_from_multipliers(nmap, lam[2 * i], lam[2 * i + 1])
        tread_normal_loads[i, 0] = left
        tread_normal_loads[i, 1] = right


@njit
def constraint_block_solve(model, S, L):
    """Solve ``S lambda = L`` in place (L becomes lambda), body by body where S allows it.

    S is a matrix over the constraint rows ``C_q A^-1 C_q^T`` with A block diagonal by body
    and each constraint acting within one body (:func:`body_constraint_rows`): S is block
    diagonal, one block per body over its rows (the integrator's Schur complement, the
    projection's ``C_q M^-1 C_q^T``). Where every body's rows are consecutive, each block is
    solved alone: the same elimination as on the whole of S, whose other rows and columns
    are zeros that the whole solve passes over (no pivot among them, no multiple of them
    added). Otherwise (a body with contact rows and a fixed-pitch row) S is solved whole.
    Returns False on a singular block.
    """
    nb = model.body_mass.shape[0]
    nw, pitch_fixed = model.wheelset_parent.shape[0], model.body_pitch_fixed
    for b in range(nb):
        rc, rp = body_constraint_rows(nw, pitch_fixed, b)
        if rc >= 0 and rp >= 0 and rp != rc + 2:
            return gauss_solve(S, L)
    for b in range(nb):
        rc, rp = body_constraint_rows(nw, pitch_fixed, b)
        r0 = rc if rc >= 0 else rp
        if r0 < 0:
            continue
        r1 = rp + 1 if rp >= 0 else rc + 2
        if not solve_block(S, r0, L, r0, r1 - r0, L.shape[1]):
            return False
    return True


@njit
def project_dependent(q, u, model, work):  # noqa: C901, PLR0912 - one kernel: positions and velocities
    """Put the state back on the constraints after a step (coordinate partitioning).

    Positions: the wheelset's vertical position and roll follow from its lateral displacement
    and yaw through the contact constraints (the table holds their Newton-Raphson solution,
    Eq. 7-8); a constrained pitch is zero.

    Velocities: the smallest change in the mass metric that satisfies ``C_q u = 0``,
    ``u -= M^-1 C_q^T (C_q M^-1 C_q^T)^-1 C_q u`` - an impulsive constraint force. Where the
    constraints are smooth it only removes the O(h^2) drift of the velocity constraint (and
    equals solving the dependent velocities from the independent ones); where they have a kink
    - S1002's contact jump toward the flange root - it is the inelastic impact that a rigid
    contact makes, where recomputing only the dependent velocities would create energy.

    Each constraint acts within one body (:func:`model_bodies.body_constraint_rows`) and M is
    block diagonal, so ``M^-1 C_q^T`` and ``C_q M^-1 C_q^T`` are formed body by body over the
    body's own rows (the products with the zeros elsewhere are left out, not changed). ``work``
    gives the storage (its fields pC, pX, pS, pmu, rot, rvec, blk) and holds the table
    look-ups (vals, dz, dphi, tkey: the next assembly at this position reuses them); the
    assembly's own fields are not touched. Returns 1 if a wheelset left the table range.
    """
    nw = model.wheelset_parent.shape[0]
    nb = model.body_mass.shape[0]
    m = work.pS.shape[0]
    C, X, S, mu, blk = work.pC, work.pX, work.pS, work.pmu, work.blk
    # fields read once, outside the loops over bodies (a read inside is a reference count each)
    P, pitch_fixed, body_mass, inertia = (model.P, model.body_pitch_fixed, model.body_mass,
                                          model.body_inertia)
    table_meta, table_data = model.table_meta, model.table_data
    tkey, vals, dz, dphi = work.tkey, work.vals, work.dz, work.dphi
    # C's non-zero pattern is the same at every call (constraint_rows writes the same entries),
    # the rest stays the zero of new_work
    status = 0
    for i in range(nw):
        base = NQB * i
        yt, yt1, _ = track_shift(q[base + IX], P)
        if table_interp_held(table_meta, table_data, tkey[i], vals[i], dz[i], dphi[i],
                             q[base + IY] - yt, q[base + IYAW]) != 0:
            status = 1
        q[base + IZ] = vals[i, T_Z]
        q[base + IROLL] = vals[i, T_PHI]
        constraint_rows(base, yt1, dz[i], dphi[i], C, 2 * i)
    row = 2 * nw
    for b in range(nb):
        if pitch_fixed[b] != 0.0:
            q[NQB * b + ISPIN] = 0.0
            C[row, NQB * b + ISPIN] = 1.0
            row += 1
    for r_ in range(m):
        for c_ in range(m):
            S[r_, c_] = 0.0
    rot = work.rot
    # one body's rotation at a time, at zero rates (body_rotation writes body 0 of these)
    R, Rzx, E, Gb = rot[0:1], rot[1:2], rot[2:3], rot[3:4]
    Gb0, gdr = rot[3], work.rvec
    for b in range(nb):
        rc, rp = body_constraint_rows(nw, pitch_fixed, b)
        cnt = (2 if rc >= 0 else 0) + (1 if rp >= 0 else 0)
        if cnt == 0:
            continue      # no constraint acts on this body: its block of M^-1 C^T is zero
        o = NQB * b
        # X = M^-1 C^T for the body's rows (M at the new position)
        for r_ in range(NQB):
            for t in range(cnt):
                X[o + r_, t] = C[nth_row(t, rc, rp), o + r_]
        body_rotation(q[o + IROLL], q[o + ISPIN], q[o + IYAW], 0.0, 0.0, 0.0, R, Rzx, E, Gb, gdr,
                      0)
        body_mass_block(body_mass[b], inertia[b], Gb0, blk, 0)
        solve_block(blk, 0, X, o, NQB, cnt)
        for t in range(cnt):
            r_ = nth_row(t, rc, rp)
            acc = 0.0
            for j in range(o, o + NQB):
                acc += C[r_, j] * u[j]
            mu[r_, 0] = acc
            for t2 in range(cnt):
                acc = 0.0
                for j in range(o, o + NQB):
                    acc += C[r_, j] * X[j, t2]
                S[r_, nth_row(t2, rc, rp)] = acc
    if constraint_block_solve(model, S, mu):
        for b in range(nb):
            rc, rp = body_constraint_rows(nw, pitch_fixed, b)
            cnt = (2 if rc >= 0 else 0) + (1 if rp >= 0 else 0)
            if cnt == 0:
                continue
            o = NQB * b
            for j in range(o, o + NQB):
                acc = 0.0
                for t in range(cnt):
                    acc += X[j, t] * mu[nth_row(t, rc, rp), 0]
                u[j] -= acc
    return status


@njit
def outside_table(q, model):
    """Return 1 if a wheelset at q is outside the contact table (the projection's flag)."""
    for i in range(model.wheelset_parent.shape[0]):
        base = NQB * i
        yt, _, _ = track_shift(q[base + IX], model.P)
        if table_outside(model.table_meta, q[base + IY] - yt, q[base + IYAW]) != 0:
            return 1
    return 0


@njit
def copy_state(state):
    """Return a copy of a :class:`State` (new arrays)."""
    return State(state.q.copy(), state.u.copy(), state.tread_normal_loads.copy(),
                 state.out.copy())


@njit(inline='always')
def copy_vector(src, dst):
    """Copy the 1-D array ``src`` into ``dst`` (same length).

    An element loop: numba's slice assignment ``dst[:] = src`` first checks the two for
    overlap (and would copy the source through a new array), a cost at every call of the step.
    """
    for j in range(src.shape[0]):
        dst[j] = src[j]


@njit(inline='always')
def copy_matrix(src, dst):
    """Copy the 2-D array ``src`` into ``dst`` (same shape), as :func:`copy_vector`."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@njit(inline='always')
def copy_state_into(src, dst):
    """Copy the arrays of State ``src`` into those of State ``dst`` (no allocation)."""
    copy_vector(src.q, dst.q)
    copy_vector(src.u, dst.u)
    copy_matrix(src.tread_normal_loads, dst.tread_normal_loads)
    copy_matrix(src.out, dst.out)


@njit(inline='always')
def start_state(work):
    """Return the State on the start-of-step storage of ``work`` (sq, su, sloads, sout)."""
    return State(work.sq, work.su, work.sloads, work.sout)


@njit(inline='always')
def trial_state(work):
    """Return the State on the trial storage of ``work`` (tq, tu, tloads, tout)."""
    return State(work.tq, work.tu, work.tloads, work.tout)
