"""Rigid-body pieces of the assembly of Eq. (4): table look-up, kinematics, inertia, constraints.

The contact table look-up (:func:`table_interp`), the track's lateral shift, each body's
rotation and angular-velocity maps (:func:`body_kinematics`), the mass matrix and the forces of
Eq. 6 (:func:`body_inertia`), a wheelset's two contact constraints
(:func:`wheelset_constraints`) with the map from their multipliers to the normal loads, and the
generalised force of a brake torque. Paper section 4.1; :func:`model.assemble` calls them.
"""
import math

import numpy as np

from . import contact_geometry as cg
from ._jit import njit
from .contact_table import yaw_of_u
from .model_layout import (
    IROLL,
    ISPIN,
    IX,
    IY,
    IYAW,
    IZ,
    NQB,
    P_G,
    P_SHIFT,
    P_SHIFTL,
    P_SHIFTX,
    QD_LIMIT,
)
from .model_table import (
    SLOT_NORMAL,
    SLOT_POINT,
)


# ============================================================================ table look-up
@njit
def table_interp(meta, data, y, psi, vals, dz, dphi):
    """Interpolate the model contact table at (y, psi); 1 if clamped to the grid, else 0.

    ``meta``: the grid (ContactTable.meta); see contact_geometry.table_lookup_kernel.
    """
    if not (math.isfinite(y) and math.isfinite(psi)):
        # a non-finite state must not index the table (the caller reports the fault)
        cg.table_lookup_kernel(0.0, 0.0, meta[0], meta[1], int(meta[2]), meta[3], meta[4],
                               int(meta[5]), data, vals, dz, dphi, meta[6], meta[7])
        return 1
    return cg.table_lookup_kernel(y, psi, meta[0], meta[1], int(meta[2]), meta[3], meta[4],
                                  int(meta[5]), data, vals, dz, dphi, meta[6], meta[7])


@njit(inline='always')
def table_outside(meta, y, psi):
    """Return 1 if (y, psi) is outside the grid ``meta`` describes (where table_interp clamps)."""
    if not (math.isfinite(y) and math.isfinite(psi)):
        return 1
    y_hi = meta[0] + (int(meta[2]) - 1) * meta[1]
    psi_lo = yaw_of_u(meta[3], meta[6], meta[7])[0]
    psi_hi = yaw_of_u(meta[3] + (int(meta[5]) - 1) * meta[4], meta[6], meta[7])[0]
    return 1 if (y < meta[0] or y > y_hi or psi < psi_lo or psi > psi_hi) else 0


@njit(inline='always')
def table_interp_held(meta, data, key, vals, dz, dphi, y, psi):
    """:func:`table_interp` of one wheelset into its rows ``vals``, ``dz``, ``dphi`` of a Work.

    ``meta``, ``data``: the model's table (ModelData ``table_meta``, ``table_data``). A
    look-up at the point the wheelset's row ``key`` of ``Work.tkey`` holds is not repeated
    (the same inputs give the same values: the end-of-step projection's look-up serves the
    next assembly). Returns the clamp flag.
    """
    if key[0] == y and key[1] == psi:
        return int(key[2])
    flag = table_interp(meta, data, y, psi, vals, dz, dphi)
    key[0] = y
    key[1] = psi
    key[2] = flag
    return flag


# ============================================================================ kinematics
@njit
def track_shift(x, P):
    """Lateral position of the rails (m) at travel position x, and its x-derivatives.

    A raised-cosine step of height P[P_SHIFT] over P[P_SHIFTL] metres from P[P_SHIFTX]: the
    paper's "track lateral displacement" disturbance with bounded rail curvature.
    """
    a = P[P_SHIFT]
    if a == 0.0:
        return 0.0, 0.0, 0.0
    length = P[P_SHIFTL]
    xi = (x - P[P_SHIFTX]) / length
    if xi <= 0.0:
        return 0.0, 0.0, 0.0
    if xi >= 1.0:
        return a, 0.0, 0.0
    c = math.cos(math.pi * xi)
    s = math.sin(math.pi * xi)
    k = math.pi / length
    return 0.5 * a * (1.0 - c), 0.5 * a * k * s, 0.5 * a * k * k * c


@njit
def track_shifts(x, P):
    """Return the lateral position of the rails (m) at each travel position of x (m,), m.

    The first value of :func:`track_shift`, element by element.
    """
    shift = np.empty(x.shape[0])
    for k in range(x.shape[0]):
        shift[k] = track_shift(x[k], P)[0]
    return shift


@njit
def body_rotation(roll, spin, yaw, roll_rate, spin_rate, yaw_rate, R, Rzx, E, Gb, gdot_rates, b):
    """Rotation matrices and angular-velocity maps of R = Rz(yaw) Rx(roll) Ry(spin) of body b.

    Written into ``R[b]``, ``Rzx[b]`` (the 3x3 matrices of arrays (nb, 3, 3)) and the like:
    ``E[b]``: space angular velocity = E @ [roll_rate, spin_rate, yaw_rate] (rad/s);
    ``Gb[b]``: the same in body axes (G-bar of Eq. 6); ``gdot_rates[b]`` (of (nb, 3)) =
    d(Gb)/dt @ rates. The outputs are indexed rather than passed as views: a view costs a
    reference count, per body and assembly.
    """
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(spin), math.sin(spin)
    cp, sp = math.cos(yaw), math.sin(yaw)
    # Rz Rx
    Rzx[b, 0, 0] = cp
    Rzx[b, 0, 1] = -sp * cf
    Rzx[b, 0, 2] = sp * sf
    Rzx[b, 1, 0] = sp
    Rzx[b, 1, 1] = cp * cf
    Rzx[b, 1, 2] = -cp * sf
    Rzx[b, 2, 0] = 0.0
    Rzx[b, 2, 1] = sf
    Rzx[b, 2, 2] = cf
    # R = Rzx Ry
    for i in range(3):
        R[b, i, 0] = Rzx[b, i, 0] * ct - Rzx[b, i, 2] * st
        R[b, i, 1] = Rzx[b, i, 1]
        R[b, i, 2] = Rzx[b, i, 0] * st + Rzx[b, i, 2] * ct
    # E columns: Rz e_x, Rz Rx e_y, e_z
    E[b, 0, 0] = cp
    E[b, 1, 0] = sp
    E[b, 2, 0] = 0.0
    E[b, 0, 1] = Rzx[b, 0, 1]
    E[b, 1, 1] = Rzx[b, 1, 1]
    E[b, 2, 1] = Rzx[b, 2, 1]
    E[b, 0, 2] = 0.0
    E[b, 1, 2] = 0.0
    E[b, 2, 2] = 1.0
    # body-axis map (derived from omega_bar = R^T omega)
    Gb[b, 0, 0] = ct
    Gb[b, 0, 1] = 0.0
    Gb[b, 0, 2] = -st * cf
    Gb[b, 1, 0] = 0.0
    Gb[b, 1, 1] = 1.0
    Gb[b, 1, 2] = sf
    Gb[b, 2, 0] = st
    Gb[b, 2, 1] = 0.0
    Gb[b, 2, 2] = ct * cf
    fd, td, pd = roll_rate, spin_rate, yaw_rate
    gdot_rates[b, 0] = -st * td * fd + (-ct * cf * td + st * sf * fd) * pd
    gdot_rates[b, 1] = cf * fd * pd
    gdot_rates[b, 2] = ct * td * fd + (-st * cf * td - ct * sf * fd) * pd


@njit(inline='always')
def cross3(a, b, out):
    """Write the cross product a x b of two 3-vectors into ``out``."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(inline='always')
def point_jacobian(p, E, b, J):
    """J (3x6): velocity of the point at offset p (track axes) of body b per generalised velocity.

    ``E`` (nb, 3, 3): the bodies' angular-velocity maps (:func:`body_rotation`).
    """
    for i in range(3):
        for j in range(6):
            J[i, j] = 0.0
        J[i, i] = 1.0
    # omega x p = -[p]x omega, omega = E rates
    for j in range(3):
        ex, ey, ez = E[b, 0, j], E[b, 1, j], E[b, 2, j]
        J[0, 3 + j] = ey * p[2] - ez * p[1]
        J[1, 3 + j] = ez * p[0] - ex * p[2]
        J[2, 3 + j] = ex * p[1] - ey * p[0]


@njit(inline='always')
def add_point_force(Q, base, J, F):
    """Add the generalised force J^T F of a force F at a body point (J: point_jacobian)."""
    for j in range(6):
        Q[base + j] += J[0, j] * F[0] + J[1, j] * F[1] + J[2, j] * F[2]


@njit(inline='always')
def body_kinematics(model, q, u, work):
    """Write the rotations and angular velocities of every body into ``work``.

    The fields R, Ra, E, Gb, gdr, omega, omega_a.

    ``Ra`` / ``omega_a`` are those of the frame the body's attachment points move with: for a
    wheelset the non-spinning axle frame ``Rz Rx`` (a suspension does not turn with the
    wheel), for any other body its own rotation.
    """
    nw = model.wheelset_parent.shape[0]
    # fields read once: a bundle's field read in a loop is a load through its pointer (and a
    # reference count) that the compiler cannot hoist past the loop's stores
    R, Ra, omega, omega_a = work.R, work.Ra, work.omega, work.omega_a
    E, Gb, gdr = work.E, work.Gb, work.gdr
    for b in range(model.body_mass.shape[0]):
        base = NQB * b
        r0, r1, r2 = u[base + 3], u[base + 4], u[base + 5]
        body_rotation(q[base + IROLL], q[base + ISPIN], q[base + IYAW], r0, r1, r2, R, Ra, E, Gb,
                      gdr, b)
        for k in range(3):
            omega[b, k] = E[b, k, 0] * r0 + E[b, k, 1] * r1 + E[b, k, 2] * r2
            if b < nw:
                omega_a[b, k] = E[b, k, 0] * r0 + E[b, k, 2] * r2
            else:
                omega_a[b, k] = omega[b, k]
        if b >= nw:
            for r_ in range(3):
                for c_ in range(3):
                    Ra[b, r_, c_] = R[b, r_, c_]


# ============================================================================ assembly pieces
@njit(inline='always')
def body_mass_block(mass, inertia, Gb, M, o):
    """Write the 6x6 mass block of one body into ``M[o:o + 6, o:o + 6]``.

    The block is ``diag(m, m, m, Gb^T diag(I) Gb)``.

    Parameters
    ----------
    mass : float
        kg.
    inertia : ndarray (3,)
        Principal moments, kg m^2.
    Gb : ndarray (3, 3)
        Body-axis angular-velocity map (:func:`body_rotation`).
    M : ndarray (n, n)
        Output (written in place: no array views, which cost more than the block itself).
    o : int
        First row and column of the block.
    """
    for r_ in range(NQB):
        for c_ in range(NQB):
            M[o + r_, o + c_] = 0.0
    for k in range(3):
        M[o + k, o + k] = mass
    for r_ in range(3):
        for c_ in range(3):
            acc = 0.0
            for k in range(3):
                acc += Gb[k, r_] * inertia[k] * Gb[k, c_]
            M[o + 3 + r_, o + 3 + c_] = acc


@njit(inline='always')
def body_inertia(model, q, u, work):
    """Mass matrix, gravity and the quadratic velocity vector (Eq. 6) of every body.

    Also the optional yaw restraint to ground.

    ``Q_v = -Gb^T (w x I w + I Gdot rates)`` (Eq. 6 in Shabana's Euler-angle form), with the
    body-axis angular velocity ``w = Gb rates``. The yaw restraint (a stiffness k and a damping
    c to ground, standing for a car body's secondary yaw restraint) adds
    ``-(k yaw + c yaw_rate)`` to Q and its k, c to the implicit K, D.

    Parameters
    ----------
    model : ModelData
    q, u : ndarray (n,)
        Coordinates and velocities.
    work : Work
        ``M``, ``Q``, ``K``, ``D`` are added to (zeroed by the caller); the kinematics fields
        are read (:func:`body_kinematics`).
    """
    g = model.P[P_G]
    # the fields taken once: a field read in the loop is a reference count per body
    body_mass, inertia = model.body_mass, model.body_inertia
    yaw_stiffness, yaw_damping = model.body_yaw_stiffness, model.body_yaw_damping
    M, Q, K, D, Gb_all, gdr = work.M, work.Q, work.K, work.D, work.Gb, work.gdr
    for b in range(body_mass.shape[0]):
        base = NQB * b
        mass = body_mass[b]
        i0, i1, i2 = inertia[b, 0], inertia[b, 1], inertia[b, 2]
        Gb = Gb_all[b]
        body_mass_block(mass, inertia[b], Gb, M, base)
        Q[base + IZ] -= mass * g
        r0, r1, r2 = u[base + 3], u[base + 4], u[base + 5]
        w0 = Gb[0, 0] * r0 + Gb[0, 1] * r1 + Gb[0, 2] * r2
        w1 = Gb[1, 0] * r0 + Gb[1, 1] * r1 + Gb[1, 2] * r2
        w2 = Gb[2, 0] * r0 + Gb[2, 1] * r1 + Gb[2, 2] * r2
        # w x (I w) + I Gdot rates
        a0 = w1 * i2 * w2 - w2 * i1 * w1 + i0 * gdr[b, 0]
        a1 = w2 * i0 * w0 - w0 * i2 * w2 + i1 * gdr[b, 1]
        a2 = w0 * i1 * w1 - w1 * i0 * w0 + i2 * gdr[b, 2]
        for r_ in range(3):
            Q[base + 3 + r_] -= Gb[0, r_] * a0 + Gb[1, r_] * a1 + Gb[2, r_] * a2
        k_yaw = yaw_stiffness[b]
        c_yaw = yaw_damping[b]
        if k_yaw != 0.0 or c_yaw != 0.0:
            Q[base + IYAW] -= k_yaw * q[base + IYAW] + c_yaw * u[base + IYAW]
            K[base + IYAW, base + IYAW] += k_yaw
            D[base + IYAW, base + IYAW] += c_yaw


@njit(inline='always')
def constraint_rows(base, yaw_slope_x, dz, dphi, C, row):
    """Rows ``row``, ``row + 1`` of C_q for one wheelset.

    The constraints ``z - Z(eta, yaw)`` and ``roll - Phi(eta, yaw)`` with
    ``eta = y - y_track(x)``.

    Parameters
    ----------
    base : int
        Index of the wheelset's first coordinate.
    yaw_slope_x : float
        dy_track/dx, the slope of the shifted track at the wheelset (1).
    dz, dphi : ndarray (5,)
        Derivatives of Z (m) and Phi (rad): [d/dy, d/dyaw, d2/dy2, d2/dy dyaw, d2/dyaw2].
    C : ndarray (m, n)
        Output rows (other entries of the rows must be zero).
    row : int
    """
    for c_ in range(2):
        dd = dz if c_ == 0 else dphi
        C[row + c_, base + (IZ if c_ == 0 else IROLL)] = 1.0
        C[row + c_, base + IY] = -dd[0]
        C[row + c_, base + IX] = dd[0] * yaw_slope_x
        C[row + c_, base + IYAW] = -dd[1]


@njit(inline='always')
def body_constraint_rows(nw, body_pitch_fixed, b):
    """Rows of C_q that act on body b: (first contact row or -1, fixed-pitch row or -1).

    ``nw``: the number of wheelsets; ``body_pitch_fixed``: the model's field of that name
    (ModelData; the callers read it once, outside their loops over the bodies). Each
    constraint acts within one body (assemble's order): wheelset i's two contact constraints
    are rows 2 i and 2 i + 1, then one row per body with a fixed pitch. The body's rows are
    ascending: ``rc, rc + 1, rp`` (those that exist).
    """
    rc = 2 * b if b < nw else -1
    rp = -1
    if body_pitch_fixed[b] != 0.0:
        rp = 2 * nw
        for k in range(b):
            if body_pitch_fixed[k] != 0.0:
                rp += 1
    return rc, rp


@njit(inline='always')
def nth_row(t, rc, rp):
    """Return the t-th of a body's constraint rows (:func:`body_constraint_rows`)."""
    if rc >= 0:
        return rc + t if t < 2 else rp
    return rp


@njit(inline='always')
def wheelset_constraints(i, model, q, u, work, row):
    """Table look-up, constraint rows (C_q, Q_d) and normal-load map of wheelset ``i``.

    ``Q_d`` is the curvature term of the constraints, ``d2Z/dt2`` at zero acceleration:
    ``Z_yy eta'^2 + 2 Z_ypsi eta' psi' + Z_psipsi psi'^2 - Z_y y_track'' V^2`` (likewise Phi).
    Returns 1 if the wheelset is outside the table (clamped), else 0.
    """
    base = NQB * i
    vals, dz, dphi = work.vals[i], work.dz[i], work.dphi[i]
    Qd = work.Qd
    yt, yt1, yt2 = track_shift(q[base + IX], model.P)
    flag = table_interp_held(model.table_meta, model.table_data, work.tkey[i], vals, dz, dphi,
                             q[base + IY] - yt, q[base + IYAW])
    constraint_rows(base, yt1, dz, dphi, work.C, row)
    V = u[base + IX]
    etad = u[base + IY] - yt1 * V
    psid = u[base + IYAW]
    for c_ in range(2):
        dd = dz if c_ == 0 else dphi
        qd = (dd[2] * etad * etad + 2.0 * dd[3] * etad * psid + dd[4] * psid * psid
              - dd[0] * yt2 * V * V)
        # At a contact jump (S1002: tread to flange root) Z and Phi have a kink, not a
        # curvature: the table's d2/dy2 there times the lateral speed squared asks for
        # thousands of m/s^2, and one step would throw the wheelset back. A rigid contact
        # makes an impact there; project_dependent applies it as an impulse. Smooth paths
        # stay far below the limit (Z_yy <= ~500 1/m at |y'| <= 0.3 m/s: <= 45 m/s^2).
        Qd[row + c_] = min(QD_LIMIT, max(-QD_LIMIT, qd))
    normal_load_map(vals, q[base + IYAW], work.nmap[i])
    return flag


@njit(inline='always')
def normal_load_map(vals, yaw, nmap):
    """Write the 2x2 map of a wheelset's tread normal loads to its forces on (z, roll).

    Normal loads N_k along the contact normals n_k at the points p_k act on (z, roll) as
    ``[n_z, n . (e_roll x p)]``, ``e_roll = Rz(yaw) e_x``:
    ``nmap @ (N_left, N_right) = -(lambda_z, lambda_roll)``.

    Parameters
    ----------
    vals : ndarray (N_MODEL_FIELDS,)
        Contact table values at the wheelset's position.
    yaw : float
        rad.
    nmap : ndarray (2, 2)
        Output.
    """
    cyaw, syaw = math.cos(yaw), math.sin(yaw)
    for side in range(2):
        ip, jn = SLOT_POINT[side], SLOT_NORMAL[side]
        px, py, pz = vals[ip], vals[ip + 1], vals[ip + 2]
        nmap[0, side] = vals[jn + 2]
        nmap[1, side] = (vals[jn] * syaw * pz - vals[jn + 1] * cyaw * pz
                         + vals[jn + 2] * (cyaw * py - syaw * px))


@njit
def loads_from_multipliers(nmap, lam_z, lam_roll):
    """Return the tread normal loads (N_left, N_right) in N from the constraint multipliers.

    The multipliers of the wheelset's two constraints: the solution of
    ``nmap @ N = -(lam_z, lam_roll)``.
    """
    a00, a01, a10, a11 = nmap[0, 0], nmap[0, 1], nmap[1, 0], nmap[1, 1]
    det = a00 * a11 - a01 * a10
    return (-lam_z * a11 + a01 * lam_roll) / det, (-a00 * lam_roll + a10 * lam_z) / det


@njit(inline='always')
def brake_generalised_force(i, model, work):
    """``Bq[i]``: generalised force of a unit torque about wheelset i's axle.

    With the reaction on its parent body (the frame the brake is mounted on).

    The torque acts along the axle direction ``E[:, 1]`` (the spin axis); on a body with rates
    r its virtual power is ``axle . (E r)``, hence the rows ``E^T axle`` and ``-E_p^T axle``.
    """
    base = NQB * i
    parent = model.wheelset_parent[i]
    pbase = NQB * parent
    E, Bq = work.E, work.Bq
    for j in range(3):
        Bq[i, base + 3 + j] = (E[i, 0, j] * E[i, 0, 1] + E[i, 1, j] * E[i, 1, 1]
                               + E[i, 2, j] * E[i, 2, 1])
        Bq[i, pbase + 3 + j] = -(E[parent, 0, j] * E[i, 0, 1] + E[parent, 1, j] * E[i, 1, 1]
                                 + E[parent, 2, j] * E[i, 2, 1])
