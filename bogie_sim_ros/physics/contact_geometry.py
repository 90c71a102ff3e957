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

import numpy as np

from . import profiles as _prof
from .contact_fields import (  # noqa: F401 (the field layout is part of this module's API)
    _A_FLANGE_STAT,
    _A_ITER,
    _A_S_FLANGE,
    _A_S_TREAD,
    _A_T_FLANGE,
    _A_T_TREAD,
    _A_Z_ABS,
    _N_NODE,
    _N_OUT,
    F_FLANGE_ANGLE,
    F_FLANGE_CURV_RAIL,
    F_FLANGE_CURV_WHEEL_LAT,
    F_FLANGE_CURV_WHEEL_ROLL,
    F_FLANGE_GAP,
    F_FLANGE_NORMAL,
    F_FLANGE_POINT,
    F_FLANGE_RADIUS,
    F_ROLL,
    F_TREAD_ANGLE,
    F_TREAD_CURV_RAIL,
    F_TREAD_CURV_WHEEL_LAT,
    F_TREAD_CURV_WHEEL_ROLL,
    F_TREAD_NORMAL,
    F_TREAD_POINT,
    F_TREAD_RADIUS,
    F_Z,
    FLANGE_FIELDS,
    N_FIELDS,
    N_SIDE_FIELDS,
    NO_CONTACT_GAP,
    field_index,
)
from .contact_solver import _MAX_ITER, _TOL_GAP, _TOL_PAR, solve_kernel
from .contact_table import (  # noqa: F401 (public names of this module)
    _SLOPE_STEP,
    _TABLE_VERSION,
    DEFAULT_N_YAW,
    JUMP_CONTACT_TRAVEL,
    ContactTable,
    cell_slopes,
    hermite_table_data,
    jump_cells,
    table_lookup_kernel,
)
from .errors import ConfigError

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
    'geometry_digest',
    'hermite_table_data',
    'jump_cells',
    'make_geometry',
    'make_profiles',
    'solve_kernel',
    'table_lookup_kernel',
]


class ContactSolveError(RuntimeError):
    """Newton-Raphson of the contact constraints did not converge."""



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
        self.gp = np.array([*_gauge_point(track_gauge, flange_back_spacing, wheel_radius), 0.0])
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
        """Hash of profiles and parameters (cache key): :func:`geometry_digest`."""
        return geometry_digest(self.wheel, self.rail, self.track_gauge,
                               self.flange_back_spacing, self.wheel_radius)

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




def _gauge_point(track_gauge, flange_back_spacing, wheel_radius):
    """Tape-circle y, half gauge and r0 of a wheelset (the first three of its ``gp``)."""
    return (flange_back_spacing / 2 + _prof.TAPE_CIRCLE_FROM_FLANGE_BACK, track_gauge / 2,
            wheel_radius)


def geometry_digest(wheel, rail, track_gauge, flange_back_spacing, wheel_radius) -> str:
    """Hash of the profiles and the wheelset dimensions (the contact table's cache key).

    What :meth:`WheelsetGeometry.digest` returns for these arguments, without the centred solve
    of its constructor (whose compile takes tens of seconds): a table found under this key
    needs no contact solve at all.
    """
    h = hashlib.sha256()
    h.update(wheel.digest().encode())
    h.update(rail.digest().encode())
    h.update(np.array(_gauge_point(float(track_gauge), float(flange_back_spacing),
                                   float(wheel_radius)), dtype=float).tobytes())
    return h.hexdigest()[:24]


# =============================================================================================
def make_profiles(wheel_profile='S1002', rail_profile='UIC60', rail_inclination=0.025,
                  conicity=0.05, rail_file_inclination=0.0):
    """Return the (wheel, rail) :class:`profiles.Profile` of :func:`make_geometry`."""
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
    return wheel, rail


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
    wheel, rail = make_profiles(wheel_profile, rail_profile, rail_inclination, conicity,
                                rail_file_inclination)
    return WheelsetGeometry(wheel, rail, track_gauge, flange_back_spacing, wheel_radius)
