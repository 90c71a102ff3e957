"""Wheel and rail profiles: 2-D curves with continuous first and second derivatives.

Every profile is stored as a C2 cubic spline on a *uniform* grid of its lateral coordinate, so that
the jitted contact kernels evaluate it in O(1) (:func:`spline_eval`). Units are SI (m) inside;
files are read in mm.

Coordinates (each profile in its own 2-D frame; ``contact_geometry`` places them on the track):

* **Wheel** -- ``s`` is the lateral coordinate S of EN 13715 / UIC 510-2 measured from the tape
  (nominal rolling) circle, which lies 70 mm from the flange back; S < 0 toward the flange.
  ``f(S)`` = F(S) is the radius change, so the rolling radius is r(S) = r0 + F(S) (paper Eq. 7
  with r(s2) = r0 + F). The flange back is at S = -0.070 m.
* **Rail** -- ``s`` = t is the lateral coordinate from the gauge point (14 mm below the top of
  rail), positive toward the field side; ``f(t)`` = h(t) is the height above the top of rail
  (the highest point of the rail as laid, i.e. after inclination), so h <= 0
  (paper Eq. 8, f(s2) = h).

Smoothing: tabulated and piecewise profiles are not C2 (the S1002 sections join with small
derivative jumps, measured tables carry noise), so curvature would be undefined. Each profile is
fitted with a natural cubic smoothing spline (:func:`scipy.interpolate.make_smoothing_spline`,
knots at the data) whose penalty is chosen so the RMS fit error is about 1 um, then resampled on
a uniform grid (0.05 mm) by an interpolating cubic spline; :attr:`Profile.fit_error` records the
maximum deviation from the input points (must be << 0.01 mm on the running surface).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import json
import math
import os
import stat

import numpy as np

from ._jit import njit
from .errors import ConfigError

__all__ = [
    'DATA_DIR',
    'GAUGE_POINT_DEPTH',
    'TAPE_CIRCLE_FROM_FLANGE_BACK',
    'UIC60_TABLE_INCLINATION',
    'Profile',
    'conical_wheel',
    'cylindrical_wheel',
    'load_rail_profile',
    'load_wheel_profile',
    'read_profile_points',
    'rotate_rail_points',
    's1002_wheel',
    'spline_eval',
    'uic60_rail',
]

DATA_DIR = os.path.join(os.path.dirname(__file__), 'data')
#: Distance of the tape circle from the flange back (EN 13715), m.
TAPE_CIRCLE_FROM_FLANGE_BACK = 0.070
#: Depth of the gauge point below the top of rail (EN 13848-1 / benchmark), m.
GAUGE_POINT_DEPTH = 0.014
#: The benchmark UIC60 table is already inclined 1:40 (its header says "already canted").
UIC60_TABLE_INCLINATION = 1.0 / 40.0

_GRID_STEP = 0.05e-3      # uniform resampling step, m: curvature of R13 corners well resolved
_TARGET_RMS_MM = 0.5e-3   # smoothing target, mm (0.5 um, far below the 0.01 mm requirement)
_MAX_SLOPE = math.tan(math.radians(80.0))  # profiles are z(y) functions: cut near-vertical flanks


@njit
def spline_eval(coeffs, s0, ds, s):
    """Value and first two derivatives of a uniform-grid cubic spline.

    Parameters
    ----------
    coeffs : ndarray (n, 4)
        Per interval i, ``f = c0 + c1 u + c2 u**2 + c3 u**3`` with ``u = s - (s0 + i ds)`` (m).
    s0, ds : float
        First knot and knot spacing, m.
    s : float
        Lateral coordinate, m. Outside the knots the spline is continued linearly (value and
        slope of the end, zero curvature), which keeps Newton iterations well defined.

    Returns
    -------
    f, df, ddf : float
        f (m), df/ds (-), d2f/ds2 (1/m).
    """
    n = coeffs.shape[0]
    if s <= s0:
        u = s - s0
        return coeffs[0, 0] + coeffs[0, 1] * u, coeffs[0, 1], 0.0
    s_end = s0 + n * ds
    if s >= s_end:
        c = coeffs[n - 1]
        fe = c[0] + ds * (c[1] + ds * (c[2] + ds * c[3]))
        de = c[1] + ds * (2.0 * c[2] + 3.0 * ds * c[3])
        return fe + de * (s - s_end), de, 0.0
    i = int((s - s0) / ds)
    if i > n - 1:
        i = n - 1
    u = s - (s0 + i * ds)
    c = coeffs[i]
    f = c[0] + u * (c[1] + u * (c[2] + u * c[3]))
    df = c[1] + u * (2.0 * c[2] + 3.0 * u * c[3])
    ddf = 2.0 * c[2] + 6.0 * u * c[3]
    return f, df, ddf


@dataclass(frozen=True, eq=False)
class Profile:
    """A C2 profile curve ``f(s)`` on a uniform spline grid (SI units, see module docstring).

    Attributes
    ----------
    name : str
        Human-readable origin ('S1002', 'UIC60 1:40', a file name, ...).
    kind : str
        'wheel' or 'rail'.
    s0, ds : float
        First knot and knot spacing, m.
    coeffs : ndarray (n, 4)
        Cubic coefficients per interval (see :func:`spline_eval`).
    fit_error : float
        Maximum normal distance between the smoothed curve and the input points inside the
        domain, m (largest where arcs meet lines with a curvature step, e.g. the S1002 flank).
    flange_split : float or None
        Wheels only: lateral coordinate S (m) of the tread/flange boundary, or None if the
        profile has no flange region (see ``contact_geometry``).
    """

    name: str
    kind: str
    s0: float
    ds: float
    coeffs: np.ndarray
    fit_error: float = 0.0
    flange_split: float | None = None
    meta: dict = field(default_factory=dict)

    @property
    def s_min(self) -> float:
        """Lower end of the domain, m."""
        return self.s0

    @property
    def s_max(self) -> float:
        """Upper end of the domain, m."""
        return self.s0 + self.coeffs.shape[0] * self.ds

    def __call__(self, s):
        """f(s) in m for scalar or array s (m)."""
        return self.evaluate(s)[0]

    def evaluate(self, s):
        """(f, df/ds, d2f/ds2) for scalar or array ``s`` (m); arrays are vectorised in numpy."""
        s_arr = np.asarray(s, dtype=float)
        n = self.coeffs.shape[0]
        idx = np.clip(np.floor((s_arr - self.s0) / self.ds).astype(int), 0, n - 1)
        u = np.clip(s_arr, self.s0, self.s_max) - (self.s0 + idx * self.ds)
        c = self.coeffs[idx]
        f = c[..., 0] + u * (c[..., 1] + u * (c[..., 2] + u * c[..., 3]))
        df = c[..., 1] + u * (2.0 * c[..., 2] + 3.0 * u * c[..., 3])
        ddf = 2.0 * c[..., 2] + 6.0 * u * c[..., 3]
        # linear continuation outside the domain, as in the jitted spline_eval
        lo, hi = s_arr < self.s0, s_arr > self.s_max
        f = np.where(lo | hi, f + df * (s_arr - np.clip(s_arr, self.s0, self.s_max)), f)
        ddf = np.where(lo | hi, 0.0, ddf)
        if np.ndim(s) == 0:
            return float(f), float(df), float(ddf)
        return f, df, ddf

    def curvature(self, s):
        """Signed curvature f'' / (1 + f'^2)^1.5 of the curve, 1/m."""
        _, d1, d2 = self.evaluate(s)
        return d2 / (1.0 + d1 * d1) ** 1.5

    def digest(self) -> str:
        """SHA-256 of the spline data (the contact-table cache key uses it)."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.coeffs).tobytes())
        h.update(repr((self.kind, self.s0, self.ds, self.flange_split)).encode())
        return h.hexdigest()


# ---------------------------------------------------------------------------------------------
# fitting
def _check_points(x, y, source):
    if x.size < 8:
        raise ConfigError(f'{source}: too few profile points ({x.size}, need at least 8)')
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ConfigError(f'{source}: profile contains NaN or infinite values')
    d = np.diff(x)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise ConfigError(f'{source}: lateral coordinate is not strictly monotonic')


def _fit_uniform(x_mm, y_mm, source, lo_mm=None, hi_mm=None, target_rms_mm=_TARGET_RMS_MM):
    """Smooth (x, y) in mm and resample as a uniform C2 spline; returns (s0, ds, coeffs, err) SI.

    The penalty lam of the natural smoothing spline is increased geometrically while the RMS
    residual stays below ``target_rms_mm``: the largest such lam gives the smoothest curve that
    still honours the data (the data error budget is 0.01 mm; 1 um keeps a 10x margin).
    """
    # scipy only where a profile is fitted: a start from cached tables does not import it
    from scipy.interpolate import CubicSpline, make_smoothing_spline

    order = np.argsort(x_mm)
    x, y = np.asarray(x_mm, float)[order], np.asarray(y_mm, float)[order]
    keep = np.concatenate([[True], np.diff(x) > 1e-9])   # drop duplicated abscissae
    x, y = x[keep], y[keep]
    if x.size < 8:
        raise ConfigError(f'{source}: too few distinct profile points ({x.size})')
    best = None
    for lam in 10.0 ** np.arange(-12.0, 0.5, 0.5):
        try:
            spl = make_smoothing_spline(x, y, lam=lam)
        except (ValueError, np.linalg.LinAlgError):
            continue
        rms = float(np.sqrt(np.mean((spl(x) - y) ** 2)))
        if rms > target_rms_mm:
            break
        best = spl
    if best is None:
        best = CubicSpline(x, y)
    lo = x[0] if lo_mm is None else max(lo_mm, x[0])
    hi = x[-1] if hi_mm is None else min(hi_mm, x[-1])
    step = _GRID_STEP * 1e3
    n = max(math.floor((hi - lo) / step), 4)
    grid = lo + step * np.arange(n + 1)
    cs = CubicSpline(grid * 1e-3, best(grid) * 1e-3, bc_type='natural')
    coeffs = np.ascontiguousarray(cs.c[::-1].T)    # PPoly gives highest power first
    inside = (x >= grid[0]) & (x <= grid[-1])
    # normal (not vertical) deviation: on a 70 deg flank a vertical error is 3x the geometric one
    xi = x[inside] * 1e-3
    dev = np.abs(cs(xi) - y[inside] * 1e-3) / np.sqrt(1.0 + cs(xi, 1) ** 2)
    err = float(np.max(dev)) if dev.size else 0.0
    return float(grid[0] * 1e-3), step * 1e-3, coeffs, err


def _slope_window(x, y, max_slope=_MAX_SLOPE, around=None):
    """Largest contiguous index window around ``around`` where |dy/dx| <= max_slope."""
    dx, dy = np.diff(x), np.diff(y)
    ok = np.abs(dy) <= max_slope * np.abs(dx)
    i0 = int(np.argmax(y)) if around is None else int(around)
    i0 = min(max(i0, 0), ok.size - 1)
    lo = i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i0
    while hi < ok.size and ok[hi]:
        hi += 1
    return lo, hi  # points lo..hi inclusive


# ---------------------------------------------------------------------------------------------
# file input
#: Largest profile file read, bytes: a measured profile of 100 000 points in SIMPACK format is
#: about 4 MB; more is not a profile (``/dev/zero`` or a log file would be read until memory ran
#: out).
MAX_PROFILE_BYTES = 16 * 1024 * 1024


def _read_profile_text(source):
    """Return the text of the profile file ``source``; ConfigError unless a regular file.

    A regular file of at most :data:`MAX_PROFILE_BYTES`: the type is checked before opening (a
    FIFO would block the open), and the read stops one byte past the limit.
    """
    try:
        if not stat.S_ISREG(os.stat(source).st_mode):
            raise ConfigError(f'{source}: a profile must be a regular file (this is a device, '
                              f'a FIFO or a directory)')
        with open(source, 'rb') as fh:
            blob = fh.read(MAX_PROFILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f'{source}: cannot read profile file ({exc.strerror or exc})') from None
    if len(blob) > MAX_PROFILE_BYTES:
        raise ConfigError(f'{source}: larger than {MAX_PROFILE_BYTES // (1024 * 1024)} MiB, '
                          f'the most a profile file may hold (not a profile?)')
    return blob.decode('utf-8', errors='replace')


def read_profile_points(path):
    """Read (lateral, vertical) points in mm from a CSV or SIMPACK ``.prw``/``.prr`` file.

    CSV: two columns (lateral, vertical) in mm separated by commas, semicolons, tabs or blanks; one
    header line is allowed. SIMPACK: the ``point.begin`` ... ``point.end`` block; ``mirror.y``,
    ``mirror.z``, ``shift.y`` and ``shift.z`` of the ``spline`` block are applied.

    Returns
    -------
    x, z : ndarray (mm), meta : dict (SIMPACK header values, e.g. ``type``, ``comment``).

    Raises
    ------
    ConfigError
        Missing/unreadable file, fewer than 8 points, NaN, or non-monotonic lateral coordinate.
    """
    source = os.fspath(path)
    lines = _read_profile_text(source).splitlines()
    simpack = source.lower().endswith(('.prw', '.prr')) or any(
        ln.strip().startswith('point.begin') for ln in lines[:200])
    if simpack:
        x, z, meta = _simpack_points(lines, source)
    else:
        (x, z), meta = _csv_points(lines, source), {}
    _check_points(x, z, source)
    return x, z, meta


def _simpack_block(lines, source):
    """Return (rows, meta) of a SIMPACK file: the point block's rows and the header values."""
    meta = {}
    rows = []
    inside = False
    begin_line = end_line = None
    for lineno, ln in enumerate(lines, start=1):
        s = ln.split('!', 1)[0].strip()
        if not s:
            continue
        if s.startswith('point.begin'):
            inside, begin_line = True, lineno
        elif s.startswith('point.end'):
            if not inside:
                raise ConfigError(f'{source}: line {lineno}: point.end without point.begin')
            inside, end_line = False, lineno
        elif inside:
            rows.append(_parse_row(s, source, lineno))
        elif '=' in s:
            key, val = (p.strip() for p in s.split('=', 1))
            meta[key] = val.strip("'")
    if begin_line is None:
        raise ConfigError(f'{source}: no point.begin ... point.end block (not a SIMPACK '
                          f'profile?)')
    if end_line is None:
        # a truncated file: its last points may be cut anywhere, so it is not used
        raise ConfigError(f'{source}: the point block opened at line {begin_line} has no '
                          f'point.end (truncated file?)')
    return rows, meta


def _simpack_points(lines, source):
    """Return (x, z, meta) of a SIMPACK file, mirrored, shifted and in mm."""
    rows, meta = _simpack_block(lines, source)
    x, z = _as_xy(rows, source)
    if _meta_float(meta, 'mirror.y', source) == 1:
        x = -x
    if _meta_float(meta, 'mirror.z', source) == 1:
        z = -z
    x = x + _meta_float(meta, 'shift.y', source)
    z = z + _meta_float(meta, 'shift.z', source)
    f = _meta_float(meta, 'units.len.f', source, 1000.0)
    return x * 1000.0 / f, z * 1000.0 / f, meta      # to mm whatever the file's length unit


def _csv_points(lines, source):
    """Return (x, z) of a two-column text file; only its first non-empty line may be a header."""
    rows = []
    for k, ln in enumerate(lines):
        s = ln.strip()
        if not s or s.startswith('#'):
            continue
        try:
            rows.append(_parse_row(s, source, k + 1))
        except ConfigError:
            if rows or k > 0:
                raise
    return _as_xy(rows, source)


def _parse_row(s, source, lineno):
    parts = s.replace(',', ' ').replace(';', ' ').split()
    if len(parts) < 2:
        raise ConfigError(f'{source}: line {lineno}: expected two columns (lateral, vertical)')
    try:
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise ConfigError(f'{source}: line {lineno}: not a number: {s[:40]!r}') from None


def _as_xy(rows, source):
    if not rows:
        raise ConfigError(f'{source}: no profile points found')
    a = np.asarray(rows, dtype=float)
    return a[:, 0].copy(), a[:, 1].copy()


def _meta_float(meta, key, source, default=0.0):
    try:
        return float(meta.get(key, default))
    except ValueError:
        raise ConfigError(f'{source}: bad header value {key} = {meta[key]!r}') from None


# ---------------------------------------------------------------------------------------------
# wheels
def _wheel_split(coeffs, s0, ds, split_angle):
    """First S (going from the tape circle toward the flange) where the slope reaches split_angle.

    The tread region is S > split, the flange region S <= split (see contact_geometry).
    """
    s = np.arange(0.0, s0, -ds / 2.0)
    n = coeffs.shape[0]
    idx = np.clip(np.floor((s - s0) / ds).astype(int), 0, n - 1)
    u = s - (s0 + idx * ds)
    c = coeffs[idx]
    d1 = c[:, 1] + u * (2.0 * c[:, 2] + 3.0 * u * c[:, 3])
    hit = np.nonzero(-d1 >= math.tan(split_angle))[0]
    return float(s[hit[0]]) if hit.size else None


def _make_wheel(name, S_mm, F_mm, source, split_angle, lo_mm=None, hi_mm=None, meta=None):
    s0, ds, coeffs, err = _fit_uniform(S_mm, F_mm, source, lo_mm, hi_mm)
    return Profile(name, 'wheel', s0, ds, coeffs, err, _wheel_split(coeffs, s0, ds, split_angle),
                   dict(meta or {}))


#: Default tread/flange boundary: the wheel point where the profile slope reaches 50 degrees.
#: S1002: the tread contact reaches ~24 deg in the flange root (CONTACT, A-2.2 at 6 mm) and the
#: flange contact sits at 60-70 deg, so 50 deg separates the two regions with margin on both sides.
DEFAULT_SPLIT_ANGLE = math.radians(50.0)


def _s1002_f(S, sections):
    """Return the S1002 standard's F(S) in mm from its piecewise definition (sections A-H)."""
    F = np.full_like(S, np.nan)
    for sec in sections:
        a, b = sorted((sec['s_from_mm'], sec['s_to_mm']))
        m = (S >= a) & (S <= b) & np.isnan(F)
        p = sec['params']
        if sec['type'] == 'poly':
            F[m] = np.polynomial.polynomial.polyval(S[m], p['coeffs_ascending'])
        else:
            F[m] = p['z0'] + p['sign'] * np.sqrt(np.maximum(p['R'] ** 2 - (S[m] + p['c']) ** 2, 0))
    return F


def s1002_wheel(split_angle=DEFAULT_SPLIT_ANGLE) -> Profile:
    """S1002 wheel (EN 13715) from ``data/s1002_wheel_profile_sections.json``.

    Evaluated every 0.05 mm on S in [-62, 60] mm (beyond -62 mm is the back of the flange, which
    cannot touch the rail head), then smoothed to C2 (module docstring).
    """
    path = os.path.join(DATA_DIR, 's1002_wheel_profile_sections.json')
    try:
        with open(path, encoding='utf-8') as fh:
            sections = json.load(fh)['sections']
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f'{path}: cannot read S1002 definition ({exc})') from None
    S = np.linspace(-62.0, 60.0, 2441)
    return _make_wheel('S1002', S, _s1002_f(S, sections), path, split_angle)


def conical_wheel(conicity=0.05, flange_angle_deg=70.0, root_radius=0.015, tip_radius=0.010,
                  flange_height=0.028, flange_thickness=0.0325,
                  split_angle=DEFAULT_SPLIT_ANGLE) -> Profile:
    """Conical tread of conicity ``conicity`` (F = -lambda S) with a realistic flange.

    The flange is built from tangent-continuous pieces: the cone, a concave root arc of radius
    ``root_radius`` (m), a straight flank at ``flange_angle_deg``, and a convex tip arc of radius
    ``tip_radius`` up to the flange top at F = ``flange_height`` (m). It is placed so that the
    flange thickness, measured 10 mm above the tape circle from the flange back (at S = -70 mm), is
    ``flange_thickness`` (S1002: 32.5 mm), which gives flange contact at a lateral displacement of
    roughly 7 mm on UIC60 at standard gauge, as for S1002. ``conicity=0`` is a cylindrical tread.
    """
    lam = float(conicity)
    if not (0.0 <= lam < 0.5):
        raise ConfigError(f'conicity: {lam} outside [0, 0.5)')
    th_t, th_f = math.atan(lam), math.radians(flange_angle_deg)

    def curve(u_root):
        # march in u = -S (toward the flange) with arc-length steps; returns (u, F) in m
        us, Fs = [-0.060], [-0.060 * lam]
        u, F = u_root, u_root * lam
        us.append(u)
        Fs.append(F)
        dsig = 2e-5
        th = th_t
        while th < th_f:                      # concave root arc: angle grows along the arc
            th = min(th + dsig / root_radius, th_f)
            u += dsig * math.cos(th)
            F += dsig * math.sin(th)
            us.append(u)
            Fs.append(F)
        F_tip_start = flange_height - tip_radius * (1.0 - math.cos(th_f))
        if F < F_tip_start:                   # straight flank
            u += (F_tip_start - F) / math.tan(th_f)
            F = F_tip_start
            us.append(u)
            Fs.append(F)
        while th > 1e-3:                       # convex tip arc back to horizontal
            th = max(th - dsig / tip_radius, 0.0)
            u += dsig * math.cos(th)
            F += dsig * math.sin(th)
            us.append(u)
            Fs.append(F)
        return np.array(us), np.array(Fs)

    u_target = TAPE_CIRCLE_FROM_FLANGE_BACK - flange_thickness   # u of the F = 10 mm flank point
    u_root = 0.020
    for _ in range(30):
        u, F = curve(u_root)
        u10 = float(np.interp(0.010, F[1:], u[1:]))
        if abs(u10 - u_target) < 1e-8:
            break
        u_root += u_target - u10
    S = -u[::-1]
    Fm = F[::-1]
    # dense, evenly spaced samples of the C1 curve; the smoothing gives C2 (rounds the tiny
    # curvature steps at the tangent points)
    Sg = np.arange(S[0], 0.060, 2e-5)
    Fg = np.interp(Sg, S, Fm)
    name = 'cylindrical' if lam == 0.0 else f'conical {lam:g}'
    return _make_wheel(name, Sg * 1e3, Fg * 1e3, name, split_angle,
                       meta={'conicity': lam})


def cylindrical_wheel(**kw) -> Profile:
    """Cylindrical tread (conicity 0) with the same flange as :func:`conical_wheel`."""
    return conical_wheel(conicity=0.0, **kw)


def load_wheel_profile(path, split_angle=DEFAULT_SPLIT_ANGLE) -> Profile:
    """Measured wheel profile from CSV or SIMPACK ``.prw``.

    After the SIMPACK header transforms (``mirror.y`` etc.) the lateral coordinate must be S (mm
    from the tape circle, flange back at -70 mm, flange at negative S) and the vertical one F (mm,
    radius change, positive toward the flange tip), as in ``MBench_S1002_v3.prw``. CSV files use
    the same convention. Points beyond the flange top toward the flange back and near-vertical
    parts (slope > 80 deg) are cut, since z(y) must be a function.
    """
    source = os.fspath(path)
    x, z, meta = read_profile_points(source)
    order = np.argsort(x)
    x, z = x[order], z[order]
    _check_units(x, source, 'wheel', MIN_WHEEL_WIDTH_MM)
    if not (x[0] < 0.0 < x[-1]):
        raise ConfigError(f'{source}: lateral coordinate must span the tape circle (S = 0)')
    _check_wheel_orientation(x, z, source)
    # keep from the flange top (max F on the flange side) to the field side
    flange_side = x < 0.0
    i_top = int(np.argmax(np.where(flange_side, z, -np.inf)))
    lo, hi = _slope_window(x, z, around=int(np.searchsorted(x, 0.0)))
    lo = max(lo, i_top)
    if hi - lo < 8:
        raise ConfigError(f'{source}: too few usable profile points ({hi - lo + 1})')
    return _make_wheel(os.path.basename(source), x[lo:hi + 1], z[lo:hi + 1], source,
                       split_angle, meta=meta)


#: Narrowest plausible profiles, mm: a wheel tread with flange is 120-140 mm wide (EN 13715:
#: S1002 spans 135 mm), a rail head about 72 mm (60E1). A file narrower than these, or giving
#: about a thousandth of them, is in the wrong units (metres) or not a profile.
MIN_WHEEL_WIDTH_MM = 40.0
MIN_RAIL_WIDTH_MM = 20.0


def _check_units(x_mm, source, kind, min_width_mm):
    """Refuse a profile whose lateral extent is implausible for ``kind`` in mm."""
    width = float(np.max(x_mm) - np.min(x_mm))
    if width >= min_width_mm:
        return
    if width * 1e3 >= min_width_mm:
        hint = (f'it looks like metres (x 1000 = {width * 1e3:.0f} mm): give the coordinates '
                'in mm')
    else:
        hint = 'is it a whole profile, in mm?'
    raise ConfigError(f'{source}: the {kind} profile spans only {width:.4g} mm laterally '
                      f'(at least {min_width_mm:g} mm expected); {hint}')


def _check_wheel_orientation(S, F, source):
    """Refuse a wheel profile that is mirrored or upside down.

    EN 13715 coordinates (load_wheel_profile): S from the tape circle, negative toward the
    flange, F = r - r0 rising toward the flange tip (~+28 mm on S1002). Then the profile's
    highest point lies on the flange side: max F over S < 0 exceeds max F over S > 0 (for a
    flangeless cone by 70 mm x conicity). A mirrored file has its flange at S > 0, an
    upside-down one its flange as a groove (F < 0) at S < 0: both put the highest point on the
    field side, and the contact solve would return numbers for a wheel that does not exist
    (equivalent conicity -2.47 and -0.009 for S1002 files so altered).
    """
    flange_side = float(np.max(F[S < 0.0]))
    field_side = float(np.max(F[S > 0.0]))
    if field_side <= flange_side + 0.01:     # 0.01 mm: a cylindrical tread, measured
        return
    if -float(np.min(F[S < 0.0])) > field_side:
        how = 'upside down (its flange points to F < 0)'
    else:
        how = f'mirrored (its highest point, F = {field_side:.2f} mm, is at S > 0)'
    raise ConfigError(
        f'{source}: the wheel profile looks {how}; expected S in mm from the tape circle, '
        'negative toward the flange, and F = r - r0 in mm rising toward the flange tip '
        '(EN 13715, as MBench_S1002_v3.prw)')


# ---------------------------------------------------------------------------------------------
# rails
def rotate_rail_points(t, h, angle):
    """Rotate rail points (t toward the field side, h up; any units) by ``angle`` (rad).

    Positive ``angle`` tilts the head toward the gauge side (negative t), as an inclined rail is
    laid (the crown faces the track centre).
    """
    c, s = math.cos(angle), math.sin(angle)
    # counter-clockwise in the (t, h) plane: a point above the centre moves toward -t (the head
    # leans toward the track centre) and the field side of the crown rises (normal faces inward)
    return c * t - s * h, s * t + c * h


def _place_rail(t, h, source):
    """Shift points (mm) so the top of rail is h = 0 and the gauge point (14 mm down) t = 0."""
    i_top = int(np.argmax(h))
    h = h - h[i_top]
    depth = -GAUGE_POINT_DEPTH * 1e3
    gauge_side = np.arange(i_top + 1)   # t ascending: gauge side is the left part
    below = np.nonzero(h[gauge_side] <= depth)[0]
    if below.size == 0:
        raise ConfigError(f'{source}: rail profile does not reach 14 mm below the top on the '
                          'gauge side (no gauge point)')
    j = int(below[-1])
    # linear interpolation between the bracketing points (dense there)
    tg = t[j] + (depth - h[j]) * (t[j + 1] - t[j]) / (h[j + 1] - h[j])
    return t - tg, h


def _make_rail(name, t, h, source, table_inclination, inclination, meta=None):
    """Run the common rail pipeline: un-incline, incline, place, cut, smooth (input in mm)."""
    order = np.argsort(t)
    t, h = t[order], h[order]
    # rotate by the change of inclination, about the top point (any centre works: the rail is
    # re-placed by its top and gauge point afterwards)
    d_angle = math.atan(inclination) - math.atan(table_inclination)
    i_top = int(np.argmax(h))
    tr, hr = rotate_rail_points(t - t[i_top], h - h[i_top], d_angle)
    if np.any(np.diff(tr) <= 0):
        # rotation folded an overhanging end: keep only the part that is still a function
        lo, hi = _slope_window(tr, hr, max_slope=1e9)
        tr, hr = tr[lo:hi + 1], hr[lo:hi + 1]
    tr, hr = _place_rail(tr, hr, source)
    lo, hi = _slope_window(tr, hr)
    s0, ds, coeffs, err = _fit_uniform(tr[lo:hi + 1], hr[lo:hi + 1], source)
    m = dict(meta or {})
    m['inclination'] = inclination
    return Profile(name, 'rail', s0, ds, coeffs, err, None, m)


def uic60_rail(inclination=1.0 / 40.0) -> Profile:
    """UIC60 (60E1) rail from the Manchester benchmark table ``MBench_UIC60_v3.prr``.

    The table is in mm, z down, already inclined 1:40, with its origin at the top of rail; the
    gauge side is its negative y (the crown of the inclined head lies 7.5 mm field-side of the
    head centre, and the file's top point is on its +y side of the head). It is un-rotated by
    atan(1/40), rotated by atan(``inclination``) (0, 1/40, 1/20, ...) and placed by top of rail
    and gauge point.
    """
    path = os.path.join(DATA_DIR, 'MBench_UIC60_v3.prr')
    y, z, meta = read_profile_points(path)
    label = f'UIC60 1:{1 / inclination:g}' if inclination else 'UIC60 1:inf'
    return _make_rail(label, y, -z, path, UIC60_TABLE_INCLINATION, inclination, meta)


def load_rail_profile(path, inclination=1.0 / 40.0, file_inclination=0.0) -> Profile:
    """Measured rail profile from CSV or SIMPACK ``.prr``.

    CSV: lateral (mm, positive toward the field side), vertical (mm, up). SIMPACK ``.prr``: y, z
    with z down (converted). The file is taken as inclined by ``file_inclination`` (0: upright;
    1/40 for ``MBench_UIC60_v3.prr``) and re-inclined to ``inclination``; the gauge point and top
    of rail are found from the geometry, so the file's origin does not matter.
    """
    source = os.fspath(path)
    x, z, meta = read_profile_points(source)
    _check_units(x, source, 'rail', MIN_RAIL_WIDTH_MM)
    if source.lower().endswith('.prr') or meta:
        z = -z    # SIMPACK: z points down
    return _make_rail(os.path.basename(source), x, z, source, file_inclination, inclination, meta)
