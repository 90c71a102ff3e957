"""The wheel-rail contacts of the assembly of Eq. (4): creep and flange forces per wheelset.

Per contact slot of the table (left, right tread; left, right flange): the contact frame, the
creep force by the chosen law with its secant damping (:func:`creep_contact`, paper section
3) and the elastic flange contact (:func:`flange_contact`); :func:`wheelset_contacts` adds
them to the generalised forces and writes the wheelset's outputs.
"""
import math

from ._jit import njit
from .creep import creepages, kalker_she_creep_force, polach_creep_force
from .hertz import hertz_force_and_slope, semi_axes_from_coefficients
from .model_bodies import (
    add_point_force,
    cross3,
    point_jacobian,
)
from .model_layout import (
    IX,
    NQB,
    O_DELTA,
    O_FVEC,
    O_FX,
    O_FY,
    O_GAP,
    O_MU,
    O_N,
    O_NF,
    O_POWER,
    O_R,
    O_TRACK_X,
    O_XI,
    P_FLZETA,
    P_GMOD,
    P_KA,
    P_KS,
    P_LAW,
    P_VMIN,
    R_FORCE,
    R_FX,
    R_FY,
    R_POWER,
)
from .model_table import (
    M_C11,
    M_C22,
    M_C23,
    M_CA,
    M_CB,
    M_KH,
    SLOT_ANGLE,
    SLOT_GAP,
    SLOT_MECH,
    SLOT_NORMAL,
    SLOT_POINT,
    SLOT_RADIUS,
)


@njit(inline='always')
def _contact_frame(vals, slot, E, i, u, p, nrm, J, wv):
    """Point p, unit normal n, point Jacobian J and velocity J u of a contact slot of wheelset i.

    ``vals`` (nw, N_MODEL_FIELDS): the wheelsets' contact table values; ``E`` (nb, 3, 3): the
    bodies' angular-velocity maps; ``u`` (n,): the velocities.
    """
    base = NQB * i
    for k in range(3):
        p[k] = vals[i, SLOT_POINT[slot] + k]
        nrm[k] = vals[i, SLOT_NORMAL[slot] + k]
    nn = math.sqrt(nrm[0] ** 2 + nrm[1] ** 2 + nrm[2] ** 2)
    for k in range(3):
        nrm[k] /= nn
    point_jacobian(p, E, i, J)
    for k in range(3):
        acc = 0.0
        for j in range(6):
            acc += J[k, j] * u[base + j]
        wv[k] = acc


@njit(inline='always')
def flange_contact(base, mass, zeta, gap, kh, nrm, J, wv, K, D):
    """Elastic flange contact: Hertz force ``N = K_H pen^1.5`` plus a damper.

    The force from :func:`hertz.hertz_force_and_slope`, the damper ``zeta`` times critical for
    the wheelset mass, along n at the point.

    The linearised spring and damper ``J^T n n^T J`` (slope ``dN/dpen``) go into the implicit
    K and D (the assembly's ``Work.K``, ``Work.D``): a flange impact is far too stiff for an
    explicit step (h sqrt(k/m) reaches 3 at 1 kHz). Returns the normal force (N, >= 0).
    """
    if gap >= 0.0:
        return 0.0
    force, k_eff = hertz_force_and_slope(-gap, kh)
    approach = -(nrm[0] * wv[0] + nrm[1] * wv[1] + nrm[2] * wv[2])
    c_f = 2.0 * zeta * math.sqrt(k_eff * mass)
    normal = force + c_f * approach
    if normal <= 0.0:
        return 0.0
    for r_ in range(6):
        gr = J[0, r_] * nrm[0] + J[1, r_] * nrm[1] + J[2, r_] * nrm[2]
        for c_ in range(6):
            gc = J[0, c_] * nrm[0] + J[1, c_] * nrm[1] + J[2, c_] * nrm[2]
            K[base + r_, base + c_] += k_eff * gr * gc
            D[base + r_, base + c_] += c_f * gr * gc
    return normal


@njit(inline='always')
def creep_contact(P, i, V, normal, vals, mech, mu, fall_A, fall_B, nrm, E, omega, J, wv, t1, t2,
                  S, Q, D, result):
    """Creep forces of one contact, with their secant damping in D.

    Creepages from :func:`creep.creepages` (slip velocity along t1 = rolling direction in the
    contact plane, t2 = n x t1, spin about n, over ``v_ref = sqrt(V^2 + v_min^2)``); forces from
    :func:`creep.polach_creep_force` or :func:`creep.kalker_she_creep_force`, whose secant form
    ``F = -K xi`` gives ``D += S^T K S / v_ref`` with ``S = [t1^T J; t2^T J; n^T E]``: the
    integrator treats them implicitly (stiff as 1/V at low speed).

    Parameters
    ----------
    P : ndarray (P_SIZE,)
    i : int
        The wheelset.
    V : float
        Forward speed of the wheelset, m/s.
    normal : float
        Normal load, N (> 0).
    vals : ndarray (nw, N_MODEL_FIELDS)
        The wheelsets' contact table values; ``vals[i, mech:mech + 6]`` the Hertz and Kalker
        fields of the slot (``M_*`` layout of model_table.py).
    mech : int
    mu : float
        Friction coefficient mu0 of this contact.
    fall_A, fall_B : float
        Polach's falling-friction A (1) and B (s/m) of this contact.
    nrm, E, omega, J, wv : ndarray
        Unit normal (3,), the bodies' angular-velocity maps (nb, 3, 3) and angular velocities
        (nb, 3), point Jacobian (3, 6) and point velocity (3,) of the wheel at the contact.
    t1, t2, S : ndarray (3,), (3,), (3, 6)
        Storage.
    Q, D : ndarray
        The assembly's forces and secant damping (``Work.Q``, ``Work.D``), added to.
    result : ndarray (6,)
        Output, layout ``R_*``: the force on the wheel in track axes (N), its components fx
        along t1 and fy along t2 (N), and the frictional power ``-(fx w1 + fy w2)`` (W, >= 0).

    Returns
    -------
    (xi_x, xi_y, xi_sp)
        Creepages (1, 1, 1/m).
    """
    base = NQB * i
    dot = nrm[0]
    for k in range(3):
        t1[k] = -dot * nrm[k]
    t1[0] += 1.0
    tn = math.sqrt(t1[0] ** 2 + t1[1] ** 2 + t1[2] ** 2)
    for k in range(3):
        t1[k] /= tn
    cross3(nrm, t1, t2)
    w1 = t1[0] * wv[0] + t1[1] * wv[1] + t1[2] * wv[2]
    w2 = t2[0] * wv[0] + t2[1] * wv[1] + t2[2] * wv[2]
    wsp = nrm[0] * omega[i, 0] + nrm[1] * omega[i, 1] + nrm[2] * omega[i, 2]
    xi_x, xi_y, xi_sp = creepages(w1, w2, wsp, V, P[P_VMIN])
    a_h, b_h = semi_axes_from_coefficients(normal, vals[i, mech + M_CA], vals[i, mech + M_CB])
    slip_v = math.sqrt(w1 * w1 + w2 * w2)
    if P[P_LAW] == 0.0:
        fx, fy, kxx, kyy, kysp = polach_creep_force(
            normal, a_h, b_h, vals[i, mech + M_C11], vals[i, mech + M_C22], vals[i, mech + M_C23],
            P[P_GMOD], mu, fall_A, fall_B, P[P_KA], P[P_KS], xi_x, xi_y, xi_sp, slip_v)
    else:
        fx, fy, kxx, kyy, kysp = kalker_she_creep_force(
            normal, a_h, b_h, vals[i, mech + M_C11], vals[i, mech + M_C22], vals[i, mech + M_C23],
            P[P_GMOD], mu, xi_x, xi_y, xi_sp)
    for k in range(3):
        result[R_FORCE + k] = fx * t1[k] + fy * t2[k]
    result[R_FX] = fx
    result[R_FY] = fy
    # power dissipated by the creep forces (W >= 0): the force opposes the slip velocity
    result[R_POWER] = -(fx * w1 + fy * w2)
    add_point_force(Q, base, J, result)
    # v_ref as in creep.creepages (the secant damping is force per slip velocity)
    v_ref = math.sqrt(V * V + P[P_VMIN] * P[P_VMIN])
    for j in range(6):
        S[0, j] = t1[0] * J[0, j] + t1[1] * J[1, j] + t1[2] * J[2, j]
        S[1, j] = t2[0] * J[0, j] + t2[1] * J[1, j] + t2[2] * J[2, j]
        S[2, j] = 0.0
    for j in range(3):
        S[2, 3 + j] = nrm[0] * E[i, 0, j] + nrm[1] * E[i, 1, j] + nrm[2] * E[i, 2, j]
    for r_ in range(6):
        for c_ in range(6):
            D[base + r_, base + c_] += (S[0, r_] * kxx * S[0, c_]
                                        + S[1, r_] * (kyy * S[1, c_] + kysp * S[2, c_])) / v_ref
    return xi_x, xi_y, xi_sp


@njit(inline='always')
def wheelset_contacts(model, q, u, tread_normal_loads, friction_coefficient, falling_friction,
                      work, out):
    """Assemble the four contacts of every wheelset; outputs into ``out``.

    Treads (rigid constraint, normal load of the previous step, creep) and flanges (elastic,
    :func:`flange_contact`, and creep).

    Parameters
    ----------
    model : ModelData
    q, u : ndarray (n,)
    tread_normal_loads : ndarray (nw, 2)
        Tread normal loads of the previous step, N (one step of lag, 1 ms at 1 kHz).
    friction_coefficient : ndarray (nw, 2)
        mu0 per contact (left, right); a flange uses its side's value.
    falling_friction : ndarray (nw, 2, 2)
        Polach's falling-friction A, B per contact (adhesion zones may set their own).
    work : Work
    out : ndarray (nw, O_SIZE)
    """
    # the fields and rows taken once, before the loops: a reference to an array taken inside
    # them (a field read, a row view) is counted and released at every pass, the calls into
    # the creep law keeping the compiler from removing the pair
    vals, E, omega, Q, K, D = work.vals, work.E, work.omega, work.Q, work.K, work.D
    vec = work.vec
    p, nrm, wv, t1, t2 = vec[0], vec[1], vec[2], vec[3], vec[4]
    J, S, result = work.jac, work.S, work.result
    P, body_mass = model.P, model.body_mass
    zeta = P[P_FLZETA]
    for i in range(model.wheelset_parent.shape[0]):
        base = NQB * i
        mass = body_mass[i]
        V = u[base + IX]
        for k in range(O_FVEC, O_FVEC + 6):
            out[i, k] = 0.0
        for side in range(2):
            out[i, O_POWER + side] = 0.0
            out[i, O_MU + side] = friction_coefficient[i, side]
        for slot in range(4):
            side = slot % 2
            mech = SLOT_MECH[slot]
            _contact_frame(vals, slot, E, i, u, p, nrm, J, wv)
            if slot < 2:
                normal = max(tread_normal_loads[i, side], 0.0)
                out[i, O_R + side] = vals[i, SLOT_RADIUS[slot]]
                out[i, O_DELTA + side] = vals[i, SLOT_ANGLE[slot]]
                out[i, O_N + side] = normal
                out[i, O_TRACK_X + side] = q[base + IX] + p[0]
                for k in range(3):
                    out[i, O_XI + 3 * side + k] = 0.0
                out[i, O_FX + side] = 0.0
                out[i, O_FY + side] = 0.0
            else:
                gap = vals[i, SLOT_GAP[slot]]
                out[i, O_GAP + side] = gap
                normal = flange_contact(base, mass, zeta, gap, vals[i, mech + M_KH], nrm, J, wv,
                                        K, D)
                out[i, O_NF + side] = normal
                if normal > 0.0:
                    for k in range(3):
                        result[k] = normal * nrm[k]
                        out[i, O_FVEC + 3 * side + k] += result[k]
                    add_point_force(Q, base, J, result)
            if normal <= 0.0:
                continue
            xi = creep_contact(P, i, V, normal, vals, mech, friction_coefficient[i, side],
                               falling_friction[i, side, 0], falling_friction[i, side, 1], nrm,
                               E, omega, J, wv, t1, t2, S, Q, D, result)
            for k in range(3):
                out[i, O_FVEC + 3 * side + k] += result[R_FORCE + k]
            out[i, O_FX + side] += result[R_FX]
            out[i, O_FY + side] += result[R_FY]
            out[i, O_POWER + side] += result[R_POWER]
            if slot < 2:
                for k in range(3):
                    out[i, O_XI + 3 * side + k] = xi[k]
