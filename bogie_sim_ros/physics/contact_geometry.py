"""Wheel-rail contact geometry of a rigid wheelset on two rails (paper section 4.2, Eq. 7-8).

Surfaces
--------
Wheel k (Eq. 7), in wheelset axes: ``u = (r(s2) sin s1, s2, -r(s2) cos s1)`` with
``r = r0 + F(S)``, ``s2 = sigma_k (y_tape + S)``, ``sigma = +1`` left (side 0),
``-1`` right (side 1),
``y_tape = flange_back_spacing / 2 + 0.070 m``; in track axes ``p = c + R u``, ``c = (0, y, z)``,
``R = Rz(yaw) Rx(roll)``. Rail k (Eq. 8), in track axes: ``(s1r, s2r, h(sigma_k s2r - g / 2))``
with h the rail profile (height above the top of rail, lateral coordinate from the gauge point).

Constraint equations (per wheel): coincident points (3) and parallel normals (2), unknowns
s1w, s2w, s1r, s2r, plus the dependent coordinates z and roll: 10 equations, 10 unknowns. Three
per wheel are solved in closed form -- x-coincidence gives s1r, y-coincidence gives s2r, and
the x-component of the wheel normal must vanish (the rail normal has none) which gives s1w from
``A sin s1 + B cos s1 = C`` -- and Newton-Raphson solves the remaining four,
``[e1_L, e2_L, e1_R, e2_R](S_L, S_R, z, roll) = 0`` with ``e1 = z_wheel - h`` (vertical gap) and
``e2 = n_y + h' n_z`` (normal parallelism), Jacobian by forward differences.
Tolerances: |e1| < 1e-11 m, |e2| < 1e-10, at most 40 iterations; otherwise
:class:`~bogie_sim_ros.physics.errors.SimulationError`-like :class:`ContactSolveError`.

Initial guess and jumps
-----------------------
The locus of wheel points whose normal is perpendicular to x (closed form above) projects on the
track's y-z plane as the wheel's silhouette; the contact is where it touches the rail profile.
A scan of the vertical gap along that silhouette (0.1 mm steps over the whole profile, at the
actual yaw) gives, by a regula-falsi on the roll, a wheelset resting on both rails; all local
minima of the gap are candidates and NR starts from the lowest. After convergence every other
tread candidate is re-solved with z and roll fixed: if one penetrates, the contact has jumped and
NR restarts from it. Jumps (tread -> flange root) are thus found, not missed.

Tread / flange split (combined constraint / elastic approach, Shabana et al.)
---------------------------------------------------------------------------
Each wheel profile is split at the lateral position S_split where its slope first reaches
50 deg going from the tape circle toward the flange (``Profile.flange_split``; S1002:
S = -36.2 mm on the R13 root arc; conical wheel: on its root arc). The constraint contact is the
lowest gap minimum with S > S_split (tread including the flange root); the flange (S <= S_split)
is a second region whose minimum normal gap is reported (negative = penetration, the model
applies an elastic Hertzian force). The normal gap is ``e1 n_z`` (exact for locally parallel
surfaces). Where the flange region has no stationary point the gap at its lowest sample is
reported (positive, continuous in y). Profiles without a flange region report gap = +1 m.
Where the tread region has no stationary contact any more (S1002/UIC60: the flange-root contact
slides up to the 50 deg boundary once the flange penetrates by ~0.1 mm), the wheel rests on the
region's edge point S = S_split (coincidence only, rail normal); Z and roll stay continuous
because the minimum gap over a fixed region is continuous, and the flange penetration then grows
continuously from zero. ``ContactSolution.in_tread_region`` is False in that case.

Signs: contact angle delta_k > 0 when the normal (rail into wheel) leans toward the track centre
(flange contact is positive on both sides); curvatures are convex positive; rolling radius
difference ``delta_r = r_left - r_right`` (> 0 for y > 0, i.e. wheelset displaced to the left).
"""
from __future__ import annotations

from dataclasses import dataclass
import hashlib
import math
import os
import time

import numpy as np

from . import profiles as _prof
from . import progress
from ._jit import njit
from .cache import cache_root, load_arrays, save_arrays, source_digest
from .constants import TABLE_N_Y, TABLE_N_YAW, TABLE_Y_MAX, TABLE_YAW_MAX
from .errors import ConfigError
from .profiles import spline_eval

__all__ = [
    'FLANGE_FIELDS',
    'F_FLANGE_ANGLE',
    'F_FLANGE_CURV_RAIL',
    'F_FLANGE_CURV_WHEEL_LAT',
    'F_FLANGE_CURV_WHEEL_ROLL',
    'F_FLANGE_GAP',
    'F_FLANGE_NORMAL',
    'F_FLANGE_POINT',
    'F_FLANGE_RADIUS',
    'F_ROLL',
    'F_TREAD_ANGLE',
    'F_TREAD_CURV_RAIL',
    'F_TREAD_CURV_WHEEL_LAT',
    'F_TREAD_CURV_WHEEL_ROLL',
    'F_TREAD_NORMAL',
    'F_TREAD_POINT',
    'F_TREAD_RADIUS',
    'F_Z',
    'JUMP_CONTACT_TRAVEL',
    'NO_CONTACT_GAP',
    'N_FIELDS',
    'N_SIDE_FIELDS',
    'ContactSolution',
    'ContactSolveError',
    'ContactTable',
    'WheelsetGeometry',
    'cell_slopes',
    'equivalent_conicity',
    'field_index',
    'hermite_table_data',
    'jump_cells',
    'make_geometry',
    'solve_kernel',
    'table_lookup_kernel',
]

# --- field layout of ``values`` (per side k: index = k * N_SIDE_FIELDS + F_*) ------------------
F_TREAD_POINT = 0             # 3: tread contact point rel. to wheelset centre, track axes, m
F_TREAD_NORMAL = 3            # 3: unit normal from rail into wheel, track axes
F_TREAD_RADIUS = 6            # rolling radius, m
F_TREAD_ANGLE = 7             # contact angle, rad (> 0 normal leaning toward track centre)
F_TREAD_CURV_WHEEL_ROLL = 8   # wheel curvature along the rolling direction, 1/m
F_TREAD_CURV_WHEEL_LAT = 9    # wheel lateral (profile) curvature, 1/m, convex positive
F_TREAD_CURV_RAIL = 10        # rail lateral curvature, 1/m, convex positive
F_FLANGE_GAP = 11             # flange normal gap, m (negative = penetration; +1 m = none)
F_FLANGE_POINT = 12           # 3
F_FLANGE_NORMAL = 15          # 3
F_FLANGE_RADIUS = 18
F_FLANGE_ANGLE = 19
F_FLANGE_CURV_WHEEL_ROLL = 20
F_FLANGE_CURV_WHEEL_LAT = 21
F_FLANGE_CURV_RAIL = 22
N_SIDE_FIELDS = 23
F_Z = 2 * N_SIDE_FIELDS       # wheelset vertical displacement Z(y, yaw), Z(0, 0) = 0, m
F_ROLL = F_Z + 1              # wheelset roll Phi(y, yaw), rad
N_FIELDS = F_ROLL + 1
NO_CONTACT_GAP = 1.0

# --- per-node layout of the table data (C order (fields, n_y, n_yaw, _N_NODE)): value, then the
# slopes each adjacent cell uses. Corner (a, b) of a cell (a = 0 the lower-y node, b = 0 the
# lower-yaw node) reads the y-slope at K_DY + a, the yaw slope at K_DPSI + b and the cross
# derivative at K_DYPSI + 2 a + b.
K_VALUE = 0
K_DY = 1
K_DPSI = 3
K_DYPSI = 5
_N_NODE = 9

# auxiliary outputs of solve_kernel (after the N_FIELDS values)
_A_S_TREAD = N_FIELDS         # 2: wheel lateral coordinate S of the tread contact, m
_A_T_TREAD = N_FIELDS + 2     # 2: rail lateral coordinate t (from gauge point), m
_A_S_FLANGE = N_FIELDS + 4    # 2
_A_T_FLANGE = N_FIELDS + 6    # 2
_A_Z_ABS = N_FIELDS + 8       # wheelset centre height above the top-of-rail plane, m
_A_ITER = N_FIELDS + 9
_A_FLANGE_STAT = N_FIELDS + 10  # 2: 1 stationary flange contact found, 0 boundary / none
_N_OUT = N_FIELDS + 12

_TOL_GAP = 1e-11
_TOL_PAR = 1e-10
_MAX_ITER = 40
_SCAN_STEP = 0.1e-3

# slots of the silhouette point ``o`` that _point fills (16 floats); wheelset-centred track axes
_PT_POINT = 0        # 3: wheel point relative to the wheelset centre, m
_PT_GAP = 3          # e1: vertical gap wheel - rail, m (negative = penetration)
_PT_PARALLEL = 4     # e2: normal parallelism residual n_y + h' n_z
_PT_RADIUS = 5       # wheel radius r at S, m
_PT_DRADIUS = 6      # dr/ds2 (profile slope, signed by side)
_PT_DDRADIUS = 7     # d2r/ds2^2, 1/m
_PT_RAIL_SLOPE = 8   # rail dh/dy in track axes
_PT_RAIL_CURV = 9    # rail h'', 1/m
_PT_RAIL_T = 10      # rail lateral coordinate t (from the gauge point), m
_PT_RAIL_NORMAL = 11  # 3: rail unit normal (into the wheel), track axes
_PT_WHEEL_NX = 14    # x component of the wheel normal (zero by construction: a check)
_PT_S1 = 15          # wheel angular coordinate s1 of the silhouette point, rad
_N_PT = 16

# columns of the candidate rows that _local_minima fills
_C_GAP = 0           # vertical gap at the minimum, m
_C_S = 1             # profile coordinate S of the minimum, m
_C_INTERIOR = 2      # 1.0 an interior minimum, 0.0 an end point of the scanned region


def field_index(side: int, field: int) -> int:
    """Index into ``values`` of per-side ``field`` (an ``F_*`` below ``N_SIDE_FIELDS``)."""
    return side * N_SIDE_FIELDS + field


class ContactSolveError(RuntimeError):
    """Newton-Raphson of the contact constraints did not converge."""


# =============================================================================================
# jitted kernels
@njit
def _spl(c, s0, ds, s):
    return spline_eval(c, s0, ds, s)


@njit
def _point(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o):
    """Silhouette point of wheel k at profile coordinate S; fills o (slots ``_PT_*``)."""
    sig = 1.0 if k == 0 else -1.0
    F, dF, ddF = _spl(wc, ws0, wds, S)
    r = gp[2] + F
    yb = sig * (gp[0] + S)
    rp = sig * dF
    cph, sph = math.cos(phi), math.sin(phi)
    cps, sps = math.cos(psi), math.sin(psi)
    a = cps
    b = -sps * sph
    cc = -sps * rp * cph
    rho = math.sqrt(a * a + b * b)
    s1 = math.asin(cc / rho) - math.atan2(b, a)
    ss1, cs1 = math.sin(s1), math.cos(s1)
    ux, uy, uz = r * ss1, yb, -r * cs1
    nn = math.sqrt(1.0 + rp * rp)
    nx, ny, nz = -ss1 / nn, rp / nn, cs1 / nn
    uy2 = cph * uy - sph * uz
    uz2 = sph * uy + cph * uz
    ny2 = cph * ny - sph * nz
    nz2 = sph * ny + cph * nz
    px = cps * ux - sps * uy2
    py = sps * ux + cps * uy2
    pz = uz2
    wnx = cps * nx - sps * ny2
    wny = sps * nx + cps * ny2
    wnz = nz2
    t = sig * (y + py) - gp[1]
    h, dh, ddh = _spl(rc, rs0, rds, t)
    dhdy = sig * dh
    o[_PT_POINT] = px
    o[_PT_POINT + 1] = py
    o[_PT_POINT + 2] = pz
    o[_PT_GAP] = z + pz - h
    o[_PT_PARALLEL] = wny + dhdy * wnz
    o[_PT_RADIUS] = r
    o[_PT_DRADIUS] = rp
    o[_PT_DDRADIUS] = ddF
    o[_PT_RAIL_SLOPE] = dhdy
    o[_PT_RAIL_CURV] = ddh
    o[_PT_RAIL_T] = t
    m = math.sqrt(1.0 + dhdy * dhdy)
    o[_PT_RAIL_NORMAL] = 0.0
    o[_PT_RAIL_NORMAL + 1] = -dhdy / m
    o[_PT_RAIL_NORMAL + 2] = 1.0 / m
    o[_PT_WHEEL_NX] = wnx
    o[_PT_S1] = s1


@njit
def _scan(k, y, z, phi, psi, s_lo, s_hi, step, wc, ws0, wds, rc, rs0, rds, gp, gaps, ss):
    """Vertical gap along the silhouette of wheel k for S in [s_lo, s_hi]; returns count."""
    o = np.empty(_N_PT)
    n = int((s_hi - s_lo) / step) + 1
    if n > gaps.shape[0]:
        n = gaps.shape[0]
    t_lo = rs0
    t_hi = rs0 + rc.shape[0] * rds
    for i in range(n):
        S = s_lo + i * step
        _point(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
        ss[i] = S
        # off the rail profile (beyond a near-vertical flank) there is no rail below: no contact
        gaps[i] = o[_PT_GAP] if (o[_PT_RAIL_T] >= t_lo and o[_PT_RAIL_T] <= t_hi) else 1.0
    return n


@njit
def _min_gap(k, y, phi, psi, s_lo, s_hi, step, wc, ws0, wds, rc, rs0, rds, gp, gaps, ss):
    n = _scan(k, y, 0.0, phi, psi, s_lo, s_hi, step, wc, ws0, wds, rc, rs0, rds, gp, gaps, ss)
    best = 1e9
    for i in range(n):
        if gaps[i] < best:
            best = gaps[i]
    return best


@njit
def _rest_roll(y, psi, s_lo, s_hi, wc, ws0, wds, rc, rs0, rds, gp, gaps, ss):
    """Roll at which the wheelset rests on both tread regions (coarse scan); returns (phi, z)."""
    step = 0.25e-3
    lo, hi = -0.05, 0.05
    hlo = (_min_gap(0, y, lo, psi, s_lo[0], s_hi[0], step, wc, ws0, wds, rc, rs0, rds, gp,
                    gaps, ss)
           - _min_gap(1, y, lo, psi, s_lo[1], s_hi[1], step, wc, ws0, wds, rc, rs0, rds, gp,
                      gaps, ss))
    hhi = (_min_gap(0, y, hi, psi, s_lo[0], s_hi[0], step, wc, ws0, wds, rc, rs0, rds, gp,
                    gaps, ss)
           - _min_gap(1, y, hi, psi, s_lo[1], s_hi[1], step, wc, ws0, wds, rc, rs0, rds, gp,
                      gaps, ss))
    phi = 0.0
    g0 = 0.0
    side = 0
    if not (hlo < 0.0 < hhi):
        # no rest position in +-50 mrad of roll: a wheel misses its rail (all gaps the
        # off-rail value) or the profiles cannot carry the wheelset
        return math.nan, math.nan
    for _ in range(60):   # Illinois regula falsi: h(phi) = G_L - G_R is continuous, increasing
        if hhi == hlo:
            return math.nan, math.nan
        phi = hi - hhi * (hi - lo) / (hhi - hlo)
        g0 = _min_gap(0, y, phi, psi, s_lo[0], s_hi[0], step, wc, ws0, wds, rc, rs0, rds, gp,
                      gaps, ss)
        g1 = _min_gap(1, y, phi, psi, s_lo[1], s_hi[1], step, wc, ws0, wds, rc, rs0, rds, gp,
                      gaps, ss)
        h = g0 - g1
        if abs(h) < 1e-9 or hi - lo < 1e-10:
            return phi, -g0
        if h * hhi > 0:
            hi, hhi = phi, h
            if side == 1:
                hlo *= 0.5
            side = 1
        else:
            lo, hlo = phi, h
            if side == -1:
                hhi *= 0.5
            side = -1
    return phi, -g0


@njit
def _local_minima(gaps, ss, n, cand, max_c):
    """Local minima of gaps[0:n] (endpoints included), sorted ascending by gap; returns count."""
    m = 0
    for i in range(n):
        left = gaps[i - 1] if i > 0 else 1e9
        right = gaps[i + 1] if i < n - 1 else 1e9
        if gaps[i] <= left and gaps[i] < right and gaps[i] < 0.5:
            if m < max_c:
                cand[m, _C_GAP] = gaps[i]
                cand[m, _C_S] = ss[i]
                cand[m, _C_INTERIOR] = 1.0 if (i > 0 and i < n - 1) else 0.0
                m += 1
    # insertion sort on gap
    for i in range(1, m):
        j = i
        while j > 0 and cand[j, _C_GAP] < cand[j - 1, 0]:
            for q in range(3):
                tmp = cand[j, q]
                cand[j, q] = cand[j - 1, q]
                cand[j - 1, q] = tmp
            j -= 1
    return m


@njit
def _stationary(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi):
    """1-D NR for e2(S) = 0 with z, roll fixed; returns (S, converged)."""
    o = np.empty(_N_PT)
    hs = 1e-7
    for _ in range(_MAX_ITER):
        _point(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
        e = o[_PT_PARALLEL]
        if abs(e) < _TOL_PAR:
            return S, True
        _point(k, S + hs, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
        de = (o[_PT_PARALLEL] - e) / hs
        if de == 0.0:
            return S, False
        dS = -e / de
        if dS > 1e-3:
            dS = 1e-3
        elif dS < -1e-3:
            dS = -1e-3
        S += dS
        if S < s_lo - 2e-3 or S > s_hi + 2e-3:
            return S, False
    return S, False


@njit
def _newton(y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp):
    """NR on x = [S_L, S_R, z, roll]; returns iterations (negative if not converged).

    ``mode[k]`` 0: stationary contact (e1 = e2 = 0); 1: edge contact of the tread region at the
    fixed S = x[k] (e1 = 0 only; the wheel rests on the region boundary).
    """
    o = np.empty(_N_PT)
    res = np.empty(4)
    r2 = np.empty(4)
    jac = np.empty((4, 4))
    hstep = 1e-8
    lim = np.array([1e-3, 1e-3, 1e-3, 2e-3])
    sfix = np.array([x[0], x[1]])
    for it in range(_MAX_ITER):
        for k in range(2):
            _point(k, x[k], y, x[2], x[3], psi, wc, ws0, wds, rc, rs0, rds, gp, o)
            res[2 * k] = o[_PT_GAP]
            res[2 * k + 1] = o[_PT_PARALLEL] if mode[k] == 0 else x[k] - sfix[k]
        if (abs(res[0]) < _TOL_GAP and abs(res[2]) < _TOL_GAP and abs(res[1]) < _TOL_PAR
                and abs(res[3]) < _TOL_PAR):
            return it
        for j in range(4):
            xs = x.copy()
            xs[j] += hstep
            for k in range(2):
                _point(k, xs[k], y, xs[2], xs[3], psi, wc, ws0, wds, rc, rs0, rds, gp, o)
                r2[2 * k] = o[_PT_GAP]
                r2[2 * k + 1] = o[_PT_PARALLEL] if mode[k] == 0 else xs[k] - sfix[k]
            for i in range(4):
                jac[i, j] = (r2[i] - res[i]) / hstep
        dx = np.linalg.solve(jac, -res)
        scale = 1.0
        for j in range(4):   # limit steps (S, z: 1 mm; roll 2 mrad) so NR stays on its branch
            if abs(dx[j]) * scale > lim[j]:
                scale = lim[j] / abs(dx[j])
        for j in range(4):
            x[j] += scale * dx[j]
    return -1


@njit
def _fill_side(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, out, base):
    o = np.empty(_N_PT)
    _point(k, S, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
    out[base + F_TREAD_POINT] = o[_PT_POINT]
    out[base + F_TREAD_POINT + 1] = o[_PT_POINT + 1]
    out[base + F_TREAD_POINT + 2] = o[_PT_POINT + 2]
    out[base + F_TREAD_NORMAL] = o[_PT_RAIL_NORMAL]
    out[base + F_TREAD_NORMAL + 1] = o[_PT_RAIL_NORMAL + 1]
    out[base + F_TREAD_NORMAL + 2] = o[_PT_RAIL_NORMAL + 2]
    out[base + F_TREAD_RADIUS] = o[_PT_RADIUS]
    sig = 1.0 if k == 0 else -1.0
    out[base + F_TREAD_ANGLE] = math.atan(sig * o[_PT_RAIL_SLOPE])
    rp = o[_PT_DRADIUS]
    out[base + F_TREAD_CURV_WHEEL_ROLL] = 1.0 / (o[_PT_RADIUS] * math.sqrt(1.0 + rp * rp))
    out[base + F_TREAD_CURV_WHEEL_LAT] = -o[_PT_DDRADIUS] / (1.0 + rp * rp) ** 1.5
    dh = o[_PT_RAIL_SLOPE]
    out[base + F_TREAD_CURV_RAIL] = -o[_PT_RAIL_CURV] / (1.0 + dh * dh) ** 1.5
    return o[_PT_GAP], o[_PT_RAIL_T], o[_PT_RAIL_NORMAL + 2]


@njit
def _start_contacts(y, psi, x0, use_x0, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi, gaps, ss,
                    cand, x, mode):
    """Start Newton-Raphson: the wheelset at rest on both treads, contacts at the gap minima.

    Each contact starts at the lowest gap minimum of its tread region.

    Parameters
    ----------
    y, psi : float
        Lateral displacement (m) and yaw (rad).
    x0 : ndarray, shape (4,)
        Warm start [S_L, S_R, z, roll] (m, m, m, rad), used if ``use_x0`` (no roll search).
    s_lo, s_hi : ndarray, shape (2,)
        Tread region of each wheel, profile coordinate S, m.
    gaps, ss : ndarray, shape (n_scan,)
        Scratch for the silhouette scan (gap m, S m).
    cand : ndarray, shape (16, 3)
        Scratch for the gap minima (gap, S, interior flag).
    x : ndarray, shape (4,)
        Filled: [S_L, S_R, z, roll].
    mode : ndarray of int64, shape (2,)
        Filled per wheel: 0 stationary contact, 1 edge contact on the region boundary.

    Returns
    -------
    bool
        False if there is no resting position (a wheel does not reach its rail).
    """
    if use_x0:
        phi, z = x0[3], x0[2]
    else:
        phi, z = _rest_roll(y, psi, s_lo, s_hi, wc, ws0, wds, rc, rs0, rds, gp, gaps, ss)
        if not (math.isfinite(phi) and math.isfinite(z)):
            return False
    # candidates on each tread at the resting (z, roll); NR from the lowest
    for k in range(2):
        n = _scan(k, y, z, phi, psi, s_lo[k], s_hi[k], _SCAN_STEP, wc, ws0, wds, rc, rs0, rds,
                  gp, gaps, ss)
        m = _local_minima(gaps, ss, n, cand, 16)
        x[k] = cand[0, _C_S] if m > 0 else (x0[k] if use_x0 else 0.0)
        mode[k] = 1 if (m > 0 and cand[0, _C_INTERIOR] == 0.0) else 0
    x[2] = z
    x[3] = phi
    return True


@njit
def _jumped_contact(k, y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi, gaps, ss,
                    cand, o):
    """Check wheel k for a contact jump at the converged (z, roll) = (x[2], x[3]).

    Does another tread candidate penetrate? If so x[k] and mode[k] take it (an edge contact on
    the region boundary, or the stationary point NR finds from the candidate) and True is
    returned. ``o`` (16,) is scratch for :func:`_point`.
    """
    n = _scan(k, y, x[2], x[3], psi, s_lo[k], s_hi[k], _SCAN_STEP, wc, ws0, wds, rc, rs0, rds,
              gp, gaps, ss)
    m = _local_minima(gaps, ss, n, cand, 16)
    for c in range(m):
        if abs(cand[c, _C_S] - x[k]) < 0.5e-3 or cand[c, _C_GAP] > 1e-6:
            continue
        if cand[c, _C_INTERIOR] == 0.0:      # region boundary: edge contact if it penetrates
            _point(k, cand[c, _C_S], y, x[2], x[3], psi, wc, ws0, wds, rc, rs0, rds, gp, o)
            if o[_PT_GAP] < -1e-9:
                x[k] = cand[c, _C_S]
                mode[k] = 1
                return True
            continue
        Sc, ok = _stationary(k, cand[c, _C_S], y, x[2], x[3], psi, wc, ws0, wds, rc, rs0, rds, gp,
                             s_lo[k], s_hi[k])
        if not ok or abs(Sc - x[k]) < 1e-5 or Sc < s_lo[k] or Sc > s_hi[k]:
            continue
        _point(k, Sc, y, x[2], x[3], psi, wc, ws0, wds, rc, rs0, rds, gp, o)
        if o[_PT_GAP] < -1e-9:
            x[k] = Sc
            mode[k] = 0
            return True
    return False


@njit
def _converge_tread_contacts(y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi, gaps,
                             ss, cand):
    """Solve x = [S_L, S_R, z, roll] by NR (:func:`_newton`) until no contact slides or jumps.

    NR restarts (at most 8 times) while a contact slides out of its tread region (it becomes
    an edge contact) or jumps (:func:`_jumped_contact`). Returns the total NR iterations, -1 if
    NR failed.
    """
    it_total = 0
    o = np.empty(_N_PT)
    for _restart in range(8):
        xs = x.copy()
        it = _newton(y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp)
        if it < 0:
            return -1
        it_total += it
        changed = False
        for k in range(2):   # a stationary contact that slid out of the tread region -> edge
            if mode[k] == 0 and (x[k] < s_lo[k] or x[k] > s_hi[k]):
                x[:] = xs
                x[k] = s_lo[k] if xs[k] < 0.5 * (s_lo[k] + s_hi[k]) else s_hi[k]
                mode[k] = 1
                changed = True
        if changed:
            continue
        for k in range(2):
            if _jumped_contact(k, y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi,
                               gaps, ss, cand, o):
                changed = True
        if not changed:
            break
    return it_total


@njit
def _fill_flange_region(k, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, split, s_min, out,
                        gaps, ss, cand):
    """Fill the second (flange) contact of wheel k: fields ``F_FLANGE_*`` of ``out``.

    The lowest of the region boundary (S = split[k], next to the tread) and every interior gap
    minimum that NR confirms as a stationary point inside the region; gap ``NO_CONTACT_GAP`` if
    the profile has no flange region.
    """
    fb = k * N_SIDE_FIELDS + F_FLANGE_GAP
    if split[k] <= s_min:
        out[fb] = NO_CONTACT_GAP
        for q in range(1, 12):
            out[fb + q] = 0.0
        out[_A_S_FLANGE + k] = math.nan
        out[_A_T_FLANGE + k] = math.nan
        out[_A_FLANGE_STAT + k] = 0.0
        return
    o = np.empty(_N_PT)
    n = _scan(k, y, z, phi, psi, s_min, split[k], _SCAN_STEP, wc, ws0, wds, rc, rs0, rds, gp,
              gaps, ss)
    m = _local_minima(gaps, ss, n, cand, 16)
    Sf = split[k]
    _point(k, Sf, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
    best = o[_PT_GAP]
    stat = 0.0
    for c in range(m):
        if cand[c, _C_INTERIOR] == 0.0:
            continue
        Sc, ok = _stationary(k, cand[c, _C_S], y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp,
                             s_min, split[k])
        if ok and Sc <= split[k] and Sc >= s_min:
            _point(k, Sc, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, o)
            if o[_PT_GAP] < best:
                best = o[_PT_GAP]
                Sf = Sc
                stat = 1.0
    e1, t, nz = _fill_side(k, Sf, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, out,
                           fb + 1 - F_TREAD_POINT)
    out[fb] = e1 * nz if e1 < 0.5 else NO_CONTACT_GAP
    out[_A_S_FLANGE + k] = Sf
    out[_A_T_FLANGE + k] = t
    out[_A_FLANGE_STAT + k] = stat


@njit
def solve_kernel(y, psi, x0, use_x0, wc, ws0, wds, rc, rs0, rds, gp, split, out):
    """Direct solve at lateral displacement y (m) and yaw psi (rad); fills ``out`` (_N_OUT).

    The start (:func:`_start_contacts`), NR with its restarts on slides and jumps
    (:func:`_converge_tread_contacts`), then the fields of each tread contact and of each
    flange region (:func:`_fill_flange_region`).

    Parameters
    ----------
    y, psi : float
        Lateral displacement (m) and yaw (rad) of the wheelset relative to the track.
    x0 : ndarray, shape (4,)
        Warm start [S_L, S_R, z, roll] if ``use_x0`` (skips the roll search, keeps the
        candidate scan).
    wc, ws0, wds : ndarray (n_w, 4), float, float
        Wheel profile spline: coefficients, first S (m), knot spacing (m).
    rc, rs0, rds : ndarray (n_r, 4), float, float
        Rail profile spline: coefficients, first t (m), knot spacing (m).
    gp : ndarray, shape (4,)
        [y_tape, half_gauge, r0, z_centred], m.
    split : ndarray, shape (2,)
        The wheel S of each tread/flange boundary, m (-inf: no flange region).
    out : ndarray, shape (_N_OUT,)
        Filled: the N_FIELDS values (``F_*``) and the auxiliary outputs (``_A_*``).

    Returns
    -------
    int
        0 on success, 1 if NR failed, 2 if a tread contact is an edge contact on the
        tread-region boundary (module docstring), 3 if there is no resting position (a wheel
        does not reach its rail).
    """
    s_min = ws0
    s_max = ws0 + wc.shape[0] * wds
    nmax = int((s_max - s_min) / _SCAN_STEP) + 3
    gaps = np.empty(nmax)
    ss = np.empty(nmax)
    cand = np.empty((16, 3))
    s_lo = np.empty(2)
    s_hi = np.empty(2)
    for k in range(2):
        s_lo[k] = max(split[k], s_min)
        s_hi[k] = s_max
    x = np.empty(4)
    mode = np.zeros(2, dtype=np.int64)
    if not _start_contacts(y, psi, x0, use_x0, wc, ws0, wds, rc, rs0, rds, gp, s_lo, s_hi,
                           gaps, ss, cand, x, mode):
        return 3
    it_total = _converge_tread_contacts(y, psi, x, mode, wc, ws0, wds, rc, rs0, rds, gp, s_lo,
                                        s_hi, gaps, ss, cand)
    if it_total < 0:
        return 1
    status = 0
    for k in range(2):
        if mode[k] == 1:
            status = 2
    z, phi = x[2], x[3]
    for k in range(2):
        _e1, t, _nz = _fill_side(k, x[k], y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, out,
                                 k * N_SIDE_FIELDS)
        out[_A_S_TREAD + k] = x[k]
        out[_A_T_TREAD + k] = t
        _fill_flange_region(k, y, z, phi, psi, wc, ws0, wds, rc, rs0, rds, gp, split, s_min,
                            out, gaps, ss, cand)
    out[F_Z] = z - gp[3]
    out[F_ROLL] = phi
    out[_A_Z_ABS] = z
    out[_A_ITER] = it_total
    return status


# bicubic Hermite table look-up --------------------------------------------------------------
@njit(inline='always')
def _cell_sum(data, k0, k1, u0, du0, u1, du1, v0, dv0, v1, dv1):
    """Return the bicubic Hermite sum over the four corners of one cell of one field.

    Corner (0, 0) at ``data[k0]``, (1, 0) at ``data[k1]``, the (., 1) corners one node
    (``_N_NODE`` values) further; each corner reads the slopes its own cell uses (``K_DY + a``,
    ``K_DPSI + b``, ``K_DYPSI + 2 a + b``). ``u0, du0, u1, du1``: the y basis functions (or a
    derivative of them) of the values and slopes at the lower and upper y node, the slope
    ones times dy; ``v0, dv0, v1, dv1`` likewise in yaw.
    """
    n = _N_NODE
    return (u0 * (v0 * data[k0] + dv0 * data[k0 + K_DPSI]
                  + v1 * data[k0 + n] + dv1 * data[k0 + n + K_DPSI + 1])
            + du0 * (v0 * data[k0 + K_DY] + dv0 * data[k0 + K_DYPSI]
                     + v1 * data[k0 + n + K_DY] + dv1 * data[k0 + n + K_DYPSI + 1])
            + u1 * (v0 * data[k1] + dv0 * data[k1 + K_DPSI]
                    + v1 * data[k1 + n] + dv1 * data[k1 + n + K_DPSI + 1])
            + du1 * (v0 * data[k1 + K_DY + 1] + dv0 * data[k1 + K_DYPSI + 2]
                     + v1 * data[k1 + n + K_DY + 1] + dv1 * data[k1 + n + K_DYPSI + 3]))


@njit
def table_lookup_kernel(y, psi, y0, dy, ny, psi0, dpsi, npsi, data, values, dz, droll):
    """Interpolate every field at (y, psi); the njit kernel behind :meth:`ContactTable.lookup`.

    Parameters
    ----------
    y, psi : float
        Wheelset lateral displacement (m) and yaw (rad) relative to the track.
    y0, dy, ny, psi0, dpsi, npsi : float, float, int, float, float, int
        Grid: ``y_i = y0 + i dy`` (i < ny), ``psi_j = psi0 + j dpsi`` (j < npsi).
    data : ndarray, float64, flat
        Node data, C order (fields, ny, npsi, 9) (:func:`hermite_table_data`): per node the
        value, then the y slope, the yaw slope and the cross derivative that each adjacent cell
        uses (they differ only at the sides of a contact-jump cell).
    values : ndarray (N_FIELDS,)
        Output: interpolated fields (layout ``F_*``).
    dz, droll : ndarray (5,)
        Output: [d/dy, d/dpsi, d2/dy2, d2/dy dpsi, d2/dpsi2] of Z (m) and Phi (rad).

    Returns
    -------
    int
        0 inside the grid; 1 if (y, psi) was outside and clamped to the grid edge (the values
        and the derivatives are then those at the edge point).
    """
    flag = 0
    ymax = y0 + (ny - 1) * dy
    pmax = psi0 + (npsi - 1) * dpsi
    if y < y0:
        y = y0
        flag = 1
    elif y > ymax:
        y = ymax
        flag = 1
    if psi < psi0:
        psi = psi0
        flag = 1
    elif psi > pmax:
        psi = pmax
        flag = 1
    fi = (y - y0) / dy
    i = int(fi)
    if i > ny - 2:
        i = ny - 2
    u = fi - i
    fj = (psi - psi0) / dpsi
    j = int(fj)
    if j > npsi - 2:
        j = npsi - 2
    v = fj - j
    # cubic Hermite basis on [0, 1]: the functions of the value at 0, of the slope at 0, of the
    # value at 1 and of the slope at 1 (the slope functions times the cell size, as the node
    # data hold slopes per m and per rad), then their first and second derivatives per unit
    # u (v). Scalars, and each field one 16-term sum (:func:`_cell_sum`): 0.5 us a look-up
    # instead of 1.1 us with the basis in small arrays (benchmarks/step_pieces.py).
    u2 = u * u
    v2 = v * v
    a0, b0 = 2.0 * u2 * u - 3.0 * u2 + 1.0, (u2 * u - 2.0 * u2 + u) * dy
    a1, b1 = -2.0 * u2 * u + 3.0 * u2, (u2 * u - u2) * dy
    c0, d0 = 2.0 * v2 * v - 3.0 * v2 + 1.0, (v2 * v - 2.0 * v2 + v) * dpsi
    c1, d1 = -2.0 * v2 * v + 3.0 * v2, (v2 * v - v2) * dpsi
    s_f = ny * npsi * _N_NODE
    first = (i * npsi + j) * _N_NODE     # corner (0, 0) of the cell in field 0
    row = npsi * _N_NODE                 # from corner (0, b) to (1, b)
    # every field the caller asks for: the model appends its own fields to the geometry ones
    for f in range(values.shape[0]):
        k0 = f * s_f + first
        values[f] = _cell_sum(data, k0, k0 + row, a0, b0, a1, b1, c0, d0, c1, d1)
    # d/du, d2/du2 (and likewise v) of the basis
    ua0, ub0 = 6.0 * u2 - 6.0 * u, (3.0 * u2 - 4.0 * u + 1.0) * dy
    ua1, ub1 = -6.0 * u2 + 6.0 * u, (3.0 * u2 - 2.0 * u) * dy
    uc0, ud0 = 12.0 * u - 6.0, (6.0 * u - 4.0) * dy
    uc1, ud1 = -12.0 * u + 6.0, (6.0 * u - 2.0) * dy
    va0, vb0 = 6.0 * v2 - 6.0 * v, (3.0 * v2 - 4.0 * v + 1.0) * dpsi
    va1, vb1 = -6.0 * v2 + 6.0 * v, (3.0 * v2 - 2.0 * v) * dpsi
    vc0, vd0 = 12.0 * v - 6.0, (6.0 * v - 4.0) * dpsi
    vc1, vd1 = -12.0 * v + 6.0, (6.0 * v - 2.0) * dpsi
    for f, d in ((F_Z, dz), (F_ROLL, droll)):
        k0 = f * s_f + first
        k1 = k0 + row
        d[0] = _cell_sum(data, k0, k1, ua0, ub0, ua1, ub1, c0, d0, c1, d1) / dy
        d[1] = _cell_sum(data, k0, k1, a0, b0, a1, b1, va0, vb0, va1, vb1) / dpsi
        d[2] = _cell_sum(data, k0, k1, uc0, ud0, uc1, ud1, c0, d0, c1, d1) / (dy * dy)
        d[3] = _cell_sum(data, k0, k1, ua0, ub0, ua1, ub1, va0, vb0, va1, vb1) / (dy * dpsi)
        d[4] = _cell_sum(data, k0, k1, a0, b0, a1, b1, vc0, vd0, vc1, vd1) / (dpsi * dpsi)
    return flag


# =============================================================================================
@dataclass
class ContactSolution:
    """Result of :meth:`WheelsetGeometry.solve` (SI units; arrays indexed by side, 0 = left).

    ``values`` holds every field in the ``F_*`` layout (as a table look-up would).
    """

    lateral_displacement: float
    yaw: float
    z: float                      # wheelset centre height above the top-of-rail plane, m
    vertical_displacement: float  # Z = z - z(0, 0), m
    roll: float                   # rad, positive: left side up
    rolling_radius: np.ndarray
    contact_angle: np.ndarray
    contact_point: np.ndarray     # (2, 3) rel. wheelset centre, track axes
    normal: np.ndarray            # (2, 3) rail into wheel
    wheel_s: np.ndarray           # wheel profile coordinate S of the tread contact, m
    rail_t: np.ndarray            # rail profile coordinate t (from the gauge point), m
    curvatures: np.ndarray        # (2, 3): wheel rolling, wheel lateral, rail lateral, 1/m
    flange_gap: np.ndarray        # normal gap of the flange region, m (neg. = penetration)
    flange_wheel_s: np.ndarray
    flange_rail_t: np.ndarray
    flange_stationary: np.ndarray  # True where a stationary flange contact point was found
    in_tread_region: bool
    iterations: int
    values: np.ndarray

    @property
    def rolling_radius_difference(self) -> float:
        """r_left - r_right, m (> 0 for y > 0)."""
        return float(self.rolling_radius[0] - self.rolling_radius[1])


class WheelsetGeometry:
    """Wheel and rail profiles placed on a track: the contact geometry of one wheelset.

    Parameters
    ----------
    wheel, rail : Profile
        Wheel profile (both wheels, mirrored) and rail profile (both rails, mirrored).
    track_gauge : float
        Distance between the gauge points (14 mm below the rail top), m.
    flange_back_spacing : float
        Distance between the flange backs, m; the tape circles lie 70 mm outside them.
    wheel_radius : float
        Nominal rolling radius r0 at the tape circle, m.
    """

    def __init__(self, wheel, rail, track_gauge=1.435, flange_back_spacing=1.360,
                 wheel_radius=0.425):
        for name, v, lo, hi in (('track_gauge', track_gauge, 1.0, 2.0),
                                ('flange_back_spacing', flange_back_spacing, 0.9, 1.9),
                                ('wheel_radius', wheel_radius, 0.2, 0.8)):
            if not (lo <= v <= hi):
                raise ConfigError(f'{name}: {v} outside [{lo}, {hi}]')
        self.wheel = wheel
        self.rail = rail
        self.track_gauge = float(track_gauge)
        self.flange_back_spacing = float(flange_back_spacing)
        self.wheel_radius = float(wheel_radius)
        self.inclination = float(rail.meta.get('inclination', float('nan')))
        split = wheel.flange_split if wheel.flange_split is not None else -1e3
        self.split = np.array([split, split])
        self.gp = np.array([flange_back_spacing / 2 + _prof.TAPE_CIRCLE_FROM_FLANGE_BACK,
                            track_gauge / 2, wheel_radius, 0.0])
        self._out = np.empty(_N_OUT)
        self._x0 = np.zeros(4)
        self._check_overlap()
        st = solve_kernel(0.0, 0.0, self._x0, False, *self._arrays(), self._out)
        if st == 3:
            raise ContactSolveError('contact geometry: the centred wheelset does not rest on '
                                    'both rails')
        if st == 1:
            raise ContactSolveError('contact geometry: no converged centred position')
        gap = min(self._out[F_FLANGE_GAP], self._out[N_SIDE_FIELDS + F_FLANGE_GAP])
        if gap < 0.0:
            # no flangeway clearance (a gauge too narrow for the wheelset): the centred
            # wheelset would rest on its flanges, a geometry the tread constraint cannot hold
            raise ConfigError(
                f'wheel {self.wheel.name!r} on rail {self.rail.name!r}: the wheelset does not '
                f'fit the track (track_gauge {self.track_gauge} m, flange_back_spacing '
                f'{self.flange_back_spacing} m): its flanges penetrate the rails by '
                f'{-gap * 1e3:.1f} mm when centred')
        self.gp[3] = self._out[_A_Z_ABS]

    def _check_overlap(self):
        """ConfigError if, centred, a wheel's tread does not lie over its rail head.

        Track y of the tread region of the left wheel, y_tape + S for S in (split, s_max], and
        of the rail head, gauge / 2 + t for t in [t_min, t_max] (the right side mirrors it).
        With a gauge too wide for the flange-back spacing (1.8 m on a 1.360 m wheelset) or the
        reverse the wheel would fall between or outside the rails: no contact to solve for.
        """
        y_tape, half_gauge = self.gp[0], self.gp[1]
        w_lo = y_tape + max(self.split[0], self.wheel.s_min)
        w_hi = y_tape + self.wheel.s_max
        r_lo = half_gauge + self.rail.s_min
        r_hi = half_gauge + self.rail.s_max
        if w_hi <= r_lo or w_lo >= r_hi:
            raise ConfigError(
                f'wheel {self.wheel.name!r} on rail {self.rail.name!r}: with track_gauge '
                f'{self.track_gauge} m and flange_back_spacing {self.flange_back_spacing} m '
                f'the wheel treads (at {w_lo:.3f} ... {w_hi:.3f} m from the track centre) do '
                f'not reach the rail heads (at {r_lo:.3f} ... {r_hi:.3f} m): a standard '
                'wheelset (1.360 m) needs a gauge of about 1.435 m')

    def _arrays(self):
        w, r = self.wheel, self.rail
        return w.coeffs, w.s0, w.ds, r.coeffs, r.s0, r.ds, self.gp, self.split

    def digest(self) -> str:
        """Hash of profiles and parameters (cache key)."""
        h = hashlib.sha256()
        h.update(self.wheel.digest().encode())
        h.update(self.rail.digest().encode())
        h.update(np.asarray(self.gp[:3]).tobytes())
        return h.hexdigest()[:24]

    def solve_raw(self, lateral_displacement, yaw, out=None):
        """Kernel-level solve; returns (status, out array). Raises on non-convergence."""
        out = np.empty(_N_OUT) if out is None else out
        st = solve_kernel(float(lateral_displacement), float(yaw), self._x0, False,
                          *self._arrays(), out)
        if st == 3:
            raise ContactSolveError(
                f'contact geometry: no contact at y = {lateral_displacement * 1e3:.3f} mm, yaw '
                f'= {yaw * 1e3:.3f} mrad (a wheel does not rest on its rail)')
        if st == 1:
            raise ContactSolveError(
                f'contact geometry: Newton-Raphson did not converge at y = '
                f'{lateral_displacement * 1e3:.3f} mm, yaw = {yaw * 1e3:.3f} mrad '
                f'(tolerances {_TOL_GAP:g} m, {_TOL_PAR:g}; {_MAX_ITER} iterations)')
        return st, out

    def solve(self, lateral_displacement: float, yaw: float = 0.0) -> ContactSolution:
        """Solve the contact constraints (Eq. 7-8) at lateral displacement (m) and yaw (rad)."""
        st, o = self.solve_raw(lateral_displacement, yaw)
        sides = [k * N_SIDE_FIELDS for k in range(2)]
        return ContactSolution(
            lateral_displacement=float(lateral_displacement), yaw=float(yaw),
            z=float(o[_A_Z_ABS]), vertical_displacement=float(o[F_Z]), roll=float(o[F_ROLL]),
            rolling_radius=np.array([o[b + F_TREAD_RADIUS] for b in sides]),
            contact_angle=np.array([o[b + F_TREAD_ANGLE] for b in sides]),
            contact_point=np.array([o[b + F_TREAD_POINT:b + F_TREAD_POINT + 3] for b in sides]),
            normal=np.array([o[b + F_TREAD_NORMAL:b + F_TREAD_NORMAL + 3] for b in sides]),
            wheel_s=o[_A_S_TREAD:_A_S_TREAD + 2].copy(),
            rail_t=o[_A_T_TREAD:_A_T_TREAD + 2].copy(),
            curvatures=np.array([o[b + F_TREAD_CURV_WHEEL_ROLL:b + F_TREAD_CURV_RAIL + 1]
                                 for b in sides]),
            flange_gap=np.array([o[b + F_FLANGE_GAP] for b in sides]),
            flange_wheel_s=o[_A_S_FLANGE:_A_S_FLANGE + 2].copy(),
            flange_rail_t=o[_A_T_FLANGE:_A_T_FLANGE + 2].copy(),
            flange_stationary=o[_A_FLANGE_STAT:_A_FLANGE_STAT + 2] > 0.5,
            in_tread_region=(st == 0), iterations=int(o[_A_ITER]),
            values=o[:N_FIELDS].copy())

    def sweep(self, lateral_displacements, yaw=0.0):
        """Solve at each lateral displacement (yaw scalar or per point); list of solutions."""
        ys = np.atleast_1d(np.asarray(lateral_displacements, float))
        yaws = np.broadcast_to(np.asarray(yaw, float), ys.shape)
        return [self.solve(a, b) for a, b in zip(ys, yaws, strict=True)]

    def rolling_radius_difference(self, lateral_displacements):
        """Delta r(y) = r_left - r_right at zero yaw, m, for an array of y (m)."""
        return np.array([s.rolling_radius_difference for s in self.sweep(lateral_displacements)])

    def equivalent_conicity(self, amplitude=0.003, n=400):
        """Equivalent conicity at wheelset amplitude (m), see :func:`equivalent_conicity`."""
        return equivalent_conicity(self.rolling_radius_difference, amplitude, n)


def equivalent_conicity(delta_r, amplitude=0.003, n=400):
    """Equivalent conicity by harmonic linearisation (EN 15302).

    EN 15302 (Railway applications - Method for determining the equivalent conicity) admits the
    linearisation of the rolling-radius-difference function over a sinusoidal wheelset motion
    ``y = A sin(theta)``; this function implements that linear-regression / harmonic-balance
    form (not the standard's Klingel-integral variant):

        lambda_e = 1 / (2 pi A) * integral_0^2pi  delta_r(A sin theta) sin theta  d theta

    i.e. the least-squares fit of delta_r(y(theta)) by 2 lambda_e y(theta) over one period.

    Parameters
    ----------
    delta_r : callable
        Delta r(y) = r_left - r_right (m) for an array of y (m), zero yaw.
    amplitude : float
        Amplitude A of the lateral motion, m (EN 15302 quotes 3 mm).
    n : int
        Quadrature points over the period (trapezoidal rule, spectrally accurate for periodic
        integrands; Delta r is odd so half the period suffices but the full one is cheap).
    """
    if not amplitude > 0:
        raise ConfigError(f'amplitude: {amplitude} must be > 0')
    # quarter-period symmetry: delta_r odd -> integrate over [0, pi/2] with 4x weight; keeps the
    # number of direct solves small. Midpoint rule in theta.
    m = max(n // 4, 8)
    th = (np.arange(m) + 0.5) * (0.5 * math.pi / m)
    ys = amplitude * np.sin(th)
    dr = np.asarray(delta_r(ys), float)
    dr_neg = np.asarray(delta_r(-ys), float)
    integral = np.sum((dr - dr_neg) * np.sin(th)) * (0.5 * math.pi / m) * 2.0
    return float(integral / (2.0 * math.pi * amplitude))


# =============================================================================================
# Table format 2: jump-aware, shape-preserving Hermite slopes stored per cell side (9 per node).
_TABLE_VERSION = 2

#: A cell whose tread (or flange-region) contact point moves by more than this on the wheel
#: between its two nodes holds a contact jump. Smooth travel is ~dy (0.1 mm per 0.1 mm cell on a
#: cone) and at most 0.5 mm per cell on S1002/UIC60 near conformal contact; genuine jumps of the
#: shipped pairs are 3.7-21 mm (measured on the 0.1 mm x 10 mrad grid).
JUMP_CONTACT_TRAVEL = 2e-3
#: ... and by more than this many times the travel in the smaller of its neighbouring cells
#: (the shipped pairs: 3.7 mm next to 0.8 mm of fast travel on the S1002 flange root).
JUMP_OVER_NEIGHBOURS = 3.0



def _limit(m, d):
    """Fritsch-Carlson limit of an end slope m against its cell's secant d.

    A cubic Hermite cell whose end slopes have the secant's sign and at most 3 times its
    magnitude is monotone (Fritsch & Carlson 1980, SIAM J. Numer. Anal. 17: the square
    0 <= alpha, beta <= 3 lies inside their monotonicity region); a flat cell gets flat ends.
    """
    return np.where(m * d > 0.0, np.sign(d) * np.minimum(np.abs(m), 3.0 * np.abs(d)), 0.0)


def cell_slopes(f, h, jump, exact=None):
    """Shape-preserving, jump-aware node slopes along the last axis.

    Parameters
    ----------
    f : ndarray (..., n)
        Node values on a uniform grid of spacing ``h``.
    jump : ndarray of bool (..., n - 1), broadcastable
        True for a cell that holds a contact jump (a kink or a step of the fields).
    exact : ndarray (..., n), optional
        Derivatives at the nodes from the direct solve (NaN where unknown); used instead of
        the difference formulas below, then limited in the same way.

    Returns
    -------
    toward_next, toward_prev : ndarray (..., n)
        The slope at node i used by cell i (between nodes i and i+1) and by cell i - 1.

    Why: across a jump every field has a kink (Z, roll) or a step (point, radius, curvatures);
    slopes fitted through it (modified Akima, splines) overshoot and the table invents forces
    in the neighbouring cells (issue 11: a false ~15 kN outward force next to the flange-root
    jump of paper_profile, the centred S1002 wheelset on a local maximum of Z). Here:
    * a node between two smooth cells gets one slope (C1): the central difference, limited
      as the monotonized-central scheme (0 at a local extremum of the data, at most 3x the
      smaller secant), so every smooth cell is monotone wherever the nodes are (Fritsch-Carlson);
    * a node next to a jump cell takes the slope of its own branch, by a one-sided second-order
      difference over the smooth cells on its side, never through the jump; the jump cell and
      the smooth cell each limit it against their own secant. So the jump is confined to its
      own cell, inside which the cubic is monotone and follows both branches' slopes at its
      ends, and the neighbours see the branch as the direct solve does.
    """
    f = np.asarray(f, float)
    n = f.shape[-1]
    d = np.diff(f, axis=-1) / h
    smooth = np.broadcast_to(~np.asarray(jump, bool), d.shape)
    zero = np.zeros((*f.shape[:-1], 1))
    no = np.zeros((*f.shape[:-1], 1), bool)
    # secants and smoothness of the cells around node i: ll (i-2), l (i-1), r (i), rr (i+1)
    dl = np.concatenate([zero, d], axis=-1)
    dr = np.concatenate([d, zero], axis=-1)
    sl = np.concatenate([no, smooth], axis=-1)
    sr = np.concatenate([smooth, no], axis=-1)
    dll = np.concatenate([zero, dl[..., :-1]], axis=-1)
    sll = np.concatenate([no, sl[..., :-1]], axis=-1)
    drr = np.concatenate([dr[..., 1:], zero], axis=-1)
    srr = np.concatenate([sr[..., 1:], no], axis=-1)
    central = 0.5 * (dl + dr)
    # one-sided 3-point differences, (3 f_i - 4 f_i-1 + f_i-2) / 2h and its mirror: O(h^2)
    backward = np.where(sll, 1.5 * dl - 0.5 * dll, dl)
    forward = np.where(srr, 1.5 * dr - 0.5 * drr, dr)
    both = sl & sr
    # slope of the branch the node is on, seen from cell i (right) and from cell i-1 (left);
    # a node between two jump cells has no smooth cell to take it from: 0 unless it is known
    branch_for_right = np.where(sr, forward, np.where(sl, backward, 0.0))
    branch_for_left = np.where(sl, backward, np.where(sr, forward, 0.0))
    if exact is not None:
        known = np.isfinite(exact)
        central = np.where(known, exact, central)
        branch_for_right = np.where(known, exact, branch_for_right)
        branch_for_left = np.where(known, exact, branch_for_left)
    common = np.where(dl * dr > 0.0,
                      np.sign(dr) * np.minimum(np.abs(central),
                                               3.0 * np.minimum(np.abs(dl), np.abs(dr))), 0.0)
    toward_next = np.where(both, common, _limit(branch_for_right, dr))
    toward_prev = np.where(both, common, _limit(branch_for_left, dl))
    toward_next[..., n - 1] = 0.0     # no cell beyond the grid
    toward_prev[..., 0] = 0.0
    return toward_next, toward_prev


_SLOPE_STEP = 2e-6   # m, half-width of the central difference for the node y-derivatives

#: Yaw nodes of the default table grid (-80 ... 80 mrad): 2.5 mrad cells. Between yaw nodes the
#: look-up blends two yaw columns at fixed y, which is right only where both columns hold the
#: contact jumps in the same or neighbouring y cells: in the band between the columns' jump
#: cells one column is on the other contact branch, and the blend gives a slope of neither
#: (measured on 10 mrad cells: S1002 at 45 mrad, dZ/dy off by 8 % of the conicity, the jump
#: moving 3 cells of 0.1 mm per yaw cell; paper_profile at 35 mrad, dZ/dy = -0.026 instead of
#: +0.0014). With increasing |yaw| the jumps travel faster in y (measured by direct solves at
#: 2.5 mrad steps: S1002 flange-root jumps move 0-1 cells per 2.5 mrad up to 70 mrad and at
#: most 2 cells between 70 and 80 mrad; paper_profile at most 1), so the band stays within one
#: cell of the jump. Cost: 4x the 10 mrad grid's memory and build time.
DEFAULT_N_YAW = TABLE_N_YAW


def _same_branch(a, b):
    """Return True if two solve outputs have their contacts on the same branch (no jump)."""
    for q in (_A_S_TREAD, _A_S_TREAD + 1, _A_S_FLANGE, _A_S_FLANGE + 1):
        if not abs(a[q] - b[q]) < 0.1 * JUMP_CONTACT_TRAVEL and not (
                math.isnan(a[q]) and math.isnan(b[q])):
            return False
    return (a[_A_FLANGE_STAT] == b[_A_FLANGE_STAT]
            and a[_A_FLANGE_STAT + 1] == b[_A_FLANGE_STAT + 1])


def jump_cells(branch):
    """Contact-jump cells of a grid of solves.

    ``branch`` (n_y, n_yaw, 7): tread S (left, right), solve status, flange-region S (left,
    right), flange stationarity (left, right), as :meth:`ContactTable.build` records them.
    Returns ``jump_y`` (2, n_y - 1, n_yaw) and ``jump_yaw`` (2, n_y, n_yaw - 1): [0] the cells
    where a tread contact point moves by more than :data:`JUMP_CONTACT_TRAVEL` on the wheel or
    changes kind (stationary / edge of the tread region) between the cell's nodes: the jumps of
    the tread fields, Z and roll; [1] those and the cells where the flange region's nearest
    point jumps or changes kind (stationary / region boundary): the jumps of the flange fields
    (which follow Z and roll too). A flange-region jump is no jump of the tread fields: marking
    it there would trade their accurate slopes for one-sided ones for nothing.
    """
    b = np.nan_to_num(np.asarray(branch, float), nan=0.0)

    def outlier(travel, axis):
        # a jump stands out from the smooth travel of the contact in the cells beside it: on
        # a coarse grid the smooth travel itself exceeds 2 mm per cell (a cone on a 2 mm grid:
        # ~2 mm in every cell), which is no jump. Compared with the smaller neighbour, so two
        # jumps side by side are both found.
        t = np.moveaxis(travel, axis, -1)
        big = np.full((*t.shape[:-1], 1), np.inf)
        left = np.concatenate([big, t[..., :-1]], axis=-1)
        right = np.concatenate([t[..., 1:], big], axis=-1)
        beside = np.minimum(left, right)
        beside = np.where(np.isfinite(beside), beside, 0.0)
        out = (t > JUMP_CONTACT_TRAVEL) & (t > JUMP_OVER_NEIGHBOURS * beside)
        return np.moveaxis(out, -1, axis)

    def along(axis):
        dd = np.abs(np.diff(b, axis=axis))
        tread = outlier(np.max(dd[..., 0:2], axis=-1), axis) | (dd[..., 2] > 0.0)
        flange = outlier(np.max(dd[..., 3:5], axis=-1), axis) | (
            np.max(dd[..., 5:7], axis=-1) > 0.0)
        return np.stack([tread, tread | flange])

    return along(0), along(1)


#: The geometry fields that belong to the flange region (jump with its nearest point).
FLANGE_FIELDS = np.array([F_FLANGE_GAP <= (f % N_SIDE_FIELDS) and f < F_Z
                          for f in range(N_FIELDS)])


def hermite_table_data(nodes, dy, dyaw, jump_y, jump_yaw, nodes_dy=None, flange_fields=None):
    """Table data for :func:`table_lookup_kernel` from node values (fields, n_y, n_yaw).

    ``jump_y``, ``jump_yaw``: the two jump masks of :func:`jump_cells`; ``flange_fields`` (bool
    per field, default :data:`FLANGE_FIELDS`) says which fields take the second. ``nodes_dy``:
    the y-derivatives of the fields at the nodes from the direct solve (NaN where unknown),
    optional; the yaw slopes always come from the node values.
    """
    f = np.asarray(nodes, float)
    flange = FLANGE_FIELDS if flange_fields is None else np.asarray(flange_fields, bool)
    sel = flange[:, None, None]
    jump_y = np.asarray(jump_y, bool)
    jump_yaw = np.asarray(jump_yaw, bool)
    jy = np.where(sel, jump_y[1][None], jump_y[0][None])
    jp = np.where(sel, jump_yaw[1][None], jump_yaw[0][None])
    ex = None if nodes_dy is None else np.swapaxes(np.asarray(nodes_dy, float), 1, 2)
    # y along the last axis for cell_slopes: (fields, n_yaw, n_y)
    fy_next, fy_prev = (np.swapaxes(s, 1, 2)
                        for s in cell_slopes(np.swapaxes(f, 1, 2), dy, np.swapaxes(jy, 1, 2),
                                             ex))
    fp_next, fp_prev = cell_slopes(f, dyaw, jp)
    out = np.empty((*f.shape, _N_NODE))
    out[..., K_VALUE] = f
    out[..., K_DY] = fy_next
    out[..., K_DY + 1] = fy_prev
    out[..., K_DPSI] = fp_next
    out[..., K_DPSI + 1] = fp_prev
    for a, g in enumerate((fy_next, fy_prev)):
        # cross derivative: the yaw slope of the y slope each corner uses, by the same rules,
        # so along every node line the cell is the 1-D Hermite cubic of that line
        gn, gp = cell_slopes(g, dyaw, jp)
        out[..., K_DYPSI + 2 * a] = gn
        out[..., K_DYPSI + 2 * a + 1] = gp
    return np.ascontiguousarray(out.reshape(-1))


class ContactTable:
    """Contact geometry precomputed on a (y, yaw) grid, interpolated bicubically.

    Interpolation: bicubic Hermite per cell, cubic in y and in yaw, with shape-preserving,
    jump-aware node slopes (:func:`cell_slopes`): monotone in every cell along every node line
    where the nodes are, C1 except at the sides of the cells that hold a contact jump
    (:func:`jump_cells`), whose neighbours see the slope of their own branch. Outside the grid
    the look-up clamps to the edge and returns flag 1 (``lookup`` returns it too).

    Attributes
    ----------
    data : ndarray, flat float64
        Node data for :func:`table_lookup_kernel` (:func:`hermite_table_data`), made on first
        use.
    y0, dy, n_y, yaw0, dyaw, n_yaw : grid (m, rad).
    y_max, yaw_max : half-widths of the grid.
    nodes : ndarray (N_FIELDS, n_y, n_yaw) node values; status (n_y, n_yaw) solve status.
    jump_y (2, n_y - 1, n_yaw), jump_yaw (2, n_y, n_yaw - 1) : bool, cells that hold a contact
        jump of the tread fields [0] and of the flange fields [1] (:func:`jump_cells`).
    flange_fields : bool per field, the fields that take the second mask.
    nodes_dy : ndarray like ``nodes`` or None: dfield/dy at the nodes from the direct solve
        (NaN where the solves beside a node lie on another branch).
    build_time : float, s (0 when loaded from the cache).
    """

    def __init__(self, nodes, status, y_max, yaw_max, digest='', build_time=0.0, jump_y=None,
                 jump_yaw=None, nodes_dy=None, flange_fields=None):
        self.nodes = np.ascontiguousarray(nodes, dtype=float)
        self.status = np.asarray(status)
        _, self.n_y, self.n_yaw = self.nodes.shape
        self.y_max, self.yaw_max = float(y_max), float(yaw_max)
        self.y0, self.yaw0 = -self.y_max, -self.yaw_max
        self.dy = 2 * self.y_max / (self.n_y - 1)
        self.dyaw = 2 * self.yaw_max / (self.n_yaw - 1)
        self.digest = digest
        self.build_time = build_time
        # no jump information (a table of smooth data): plain shape-preserving C1 slopes
        self.jump_y = (np.zeros((2, self.n_y - 1, self.n_yaw), bool) if jump_y is None
                       else np.asarray(jump_y, bool))
        self.jump_yaw = (np.zeros((2, self.n_y, self.n_yaw - 1), bool) if jump_yaw is None
                         else np.asarray(jump_yaw, bool))
        self.flange_fields = (FLANGE_FIELDS if flange_fields is None
                              else np.asarray(flange_fields, bool))
        if (self.jump_y.shape != (2, self.n_y - 1, self.n_yaw)
                or self.jump_yaw.shape != (2, self.n_y, self.n_yaw - 1)
                or self.flange_fields.shape != (self.nodes.shape[0],)):
            raise ValueError('contact table: jump masks do not match the grid')
        self.nodes_dy = None if nodes_dy is None else np.asarray(nodes_dy, float)
        if self.nodes_dy is not None and self.nodes_dy.shape != self.nodes.shape:
            raise ValueError('contact table: node derivatives do not match the nodes')
        self._data = None

    @property
    def data(self):
        """The look-up kernel's table array (:func:`hermite_table_data`), built on first use."""
        if self._data is None:
            self._data = hermite_table_data(self.nodes, self.dy, self.dyaw, self.jump_y,
                                            self.jump_yaw, self.nodes_dy,
                                            self.flange_fields)
        return self._data

    @property
    def bounds(self):
        """((y_min, y_max), (yaw_min, yaw_max)) in m, rad."""
        return (self.y0, self.y_max), (self.yaw0, self.yaw_max)

    @classmethod
    def build(cls, geometry, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
              n_yaw=DEFAULT_N_YAW):
        """Solve at every grid node (continuation is not needed: each node scans afresh).

        The y-derivative of every field at a node comes from two more solves at y +- 2 um
        (warm-started from the node): a central difference, error ~ (2 um)^2 d3f/dy3 / 6 plus
        the solver tolerance over 4 um (1e-11 m / 4e-6 m ~ 3e-6 in dZ/dy), far below the 2 %
        of the conicity the lateral force needs. One-sided where the other side is on another
        branch, NaN (the table then uses its node differences) where both are.

        Raises ConfigError when two tread contact jumps lie in neighbouring cells of the y grid:
        the branch between them is narrower than a cell, its slope cannot be taken from the
        table, and interpolating through both would give a false lateral force.
        """
        t0 = time.perf_counter()
        ys = np.linspace(-y_max, y_max, n_y)
        ps = np.linspace(-yaw_max, yaw_max, n_yaw)
        nodes = np.empty((N_FIELDS, n_y, n_yaw))
        status = np.zeros((n_y, n_yaw), dtype=np.int8)
        branch = np.empty((n_y, n_yaw, 7))
        nodes_dy = np.empty((N_FIELDS, n_y, n_yaw))
        out = np.empty(_N_OUT)
        side = np.empty((2, _N_OUT))
        x0 = np.empty(4)
        hs = _SLOPE_STEP
        arrays = geometry._arrays()
        what = f'building contact table for {geometry.wheel.name}/{geometry.rail.name}'
        for j, p in enumerate(ps):
            for i, yv in enumerate(ys):
                st, o = geometry.solve_raw(yv, p, out)
                nodes[:, i, j] = o[:N_FIELDS]
                status[i, j] = st
                branch[i, j, 0:2] = o[_A_S_TREAD:_A_S_TREAD + 2]
                branch[i, j, 2] = st
                branch[i, j, 3:5] = o[_A_S_FLANGE:_A_S_FLANGE + 2]
                branch[i, j, 5:7] = o[_A_FLANGE_STAT:_A_FLANGE_STAT + 2]
                same = []
                for q, sgn in enumerate((-1.0, 1.0)):
                    x0[:] = (o[_A_S_TREAD], o[_A_S_TREAD + 1], o[_A_Z_ABS], o[F_ROLL])
                    sq = solve_kernel(yv + sgn * hs, p, x0, True, *arrays, side[q])
                    same.append(sq == st and sq != 1 and _same_branch(o, side[q]))
                if same[0] and same[1]:
                    nodes_dy[:, i, j] = (side[1, :N_FIELDS] - side[0, :N_FIELDS]) / (2 * hs)
                elif same[1]:
                    nodes_dy[:, i, j] = (side[1, :N_FIELDS] - o[:N_FIELDS]) / hs
                elif same[0]:
                    nodes_dy[:, i, j] = (o[:N_FIELDS] - side[0, :N_FIELDS]) / hs
                else:
                    nodes_dy[:, i, j] = np.nan
            progress.report(what, (j + 1) / len(ps))  # seconds of work: say how far
        jump_y, jump_yaw = jump_cells(branch)
        close = jump_y[0, 1:] & jump_y[0, :-1]
        if np.any(close):
            i, j = np.argwhere(close)[0]
            raise ConfigError(
                f'contact table of wheel {geometry.wheel.name!r} on rail {geometry.rail.name!r}: '
                f'two contact jumps at y = {ys[i] * 1e3:.2f} ... {ys[i + 2] * 1e3:.2f} mm, yaw '
                f'{ps[j] * 1e3:.0f} mrad, closer than two cells of the {(ys[1] - ys[0]) * 1e3:g}'
                f' mm grid: the table cannot represent the contact between them faithfully')
        return cls(nodes, status, y_max, yaw_max, geometry.digest(), time.perf_counter() - t0,
                   jump_y, jump_yaw, nodes_dy)

    @classmethod
    def cached(cls, geometry, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
               n_yaw=DEFAULT_N_YAW,
               cache_dir=None):
        """Load from ``$XDG_CACHE_HOME/bogie_sim_ros`` (or ``~/.cache/...``) or build and save.

        The key hashes the spline data of both profiles, gauge, flange-back spacing, r0, the
        grid and the source of this module and of everything it imports (cache.source_digest:
        a solver edit never reuses old geometry). A damaged entry is reported and rebuilt.
        """
        key = hashlib.sha256(repr((geometry.digest(), y_max, n_y, yaw_max, n_yaw,
                                   _TABLE_VERSION, source_digest(__name__))
                                  ).encode()).hexdigest()[:24]
        path = os.path.join(cache_dir or cache_root(), f'contact_table_{key}.npz')
        z = load_arrays(path, {'nodes': (N_FIELDS, n_y, n_yaw), 'status': (n_y, n_yaw),
                               'y_max': (), 'yaw_max': (),
                               'jump_y': (2, n_y - 1, n_yaw), 'jump_yaw': (2, n_y, n_yaw - 1),
                               'nodes_dy': (N_FIELDS, n_y, n_yaw)})
        if z is not None:
            return cls(z['nodes'], z['status'], float(z['y_max']), float(z['yaw_max']),
                       geometry.digest(), jump_y=z['jump_y'], jump_yaw=z['jump_yaw'],
                       nodes_dy=z['nodes_dy'])
        tab = cls.build(geometry, y_max, n_y, yaw_max, n_yaw)
        # a read-only home: the table still works, only start-up is slower
        save_arrays(path, nodes=tab.nodes, status=tab.status, y_max=y_max, yaw_max=yaw_max,
                    jump_y=tab.jump_y, jump_yaw=tab.jump_yaw, nodes_dy=tab.nodes_dy)
        return tab

    def lookup(self, y_rel, yaw_rel, values, dz, droll) -> int:
        """Fill ``values`` (N_FIELDS), ``dz``, ``droll`` (5 each) at (y, yaw); see the kernel.

        Returns 1 if the point was outside the grid and clamped, else 0.
        """
        return table_lookup_kernel(float(y_rel), float(yaw_rel), self.y0, self.dy, self.n_y,
                                   self.yaw0, self.dyaw, self.n_yaw, self.data, values, dz,
                                   droll)


# =============================================================================================
def make_geometry(wheel_profile='S1002', rail_profile='UIC60', rail_inclination=0.025,
                  wheel_radius=0.425, track_gauge=1.435, flange_back_spacing=1.360,
                  conicity=0.05, rail_file_inclination=0.0):
    """Build a :class:`WheelsetGeometry` from profile names or files.

    Parameters
    ----------
    wheel_profile : str
        'S1002', 'conical' (conicity ``conicity`` with flange), 'cylindrical', or a path to a
        ``.csv`` / ``.prw`` file.
    rail_profile : str
        'UIC60' or a path to a ``.csv`` / ``.prr`` file (taken as inclined by
        ``rail_file_inclination``).
    rail_inclination : float
        Rail inclination as a slope (1/40 = 0.025, 1/20 = 0.05, 0).
    """
    w = str(wheel_profile)
    if w.upper() == 'S1002':
        wheel = _prof.s1002_wheel()
    elif w.lower() == 'conical':
        wheel = _prof.conical_wheel(conicity)
    elif w.lower() == 'cylindrical':
        wheel = _prof.cylindrical_wheel()
    elif w.lower().endswith(('.csv', '.prw', '.txt', '.dat')) or os.path.sep in w:
        wheel = _prof.load_wheel_profile(w)
    else:
        raise ConfigError(f'wheel_profile: unknown profile {w!r} (S1002, conical, cylindrical, '
                          'or a .csv/.prw file)')
    if not (-0.2 <= rail_inclination <= 0.2):
        raise ConfigError(f'rail_inclination: {rail_inclination} outside [-0.2, 0.2]')
    r = str(rail_profile)
    if r.upper() in ('UIC60', '60E1'):
        rail = _prof.uic60_rail(rail_inclination)
    elif r.lower().endswith(('.csv', '.prr', '.txt', '.dat')) or os.path.sep in r:
        rail = _prof.load_rail_profile(r, rail_inclination, rail_file_inclination)
    else:
        raise ConfigError(f'rail_profile: unknown profile {r!r} (UIC60 or a .csv/.prr file)')
    return WheelsetGeometry(wheel, rail, track_gauge, flange_back_spacing, wheel_radius)
