"""The model's contact table: contact geometry plus the contact mechanics that follow from it.

The geometry table (:class:`contact_geometry.ContactTable`, the Newton-Raphson solution of the
contact constraints, Eq. 7-8, on a (y, yaw) grid) is extended, node by node, with what depends
on the geometry alone, so the physics step pays nothing for it:

* Hertz semi-axis coefficients ``a = ca N^(1/3)``, ``b = cb N^(1/3)`` and the stiffness
  ``K_H`` of ``N = K_H delta^1.5`` (hertz.py) from the principal curvatures;
* Kalker's coefficients C11, C22, C23 at that a/b (kalker.py, nu = 0.3).

The four contact slots are: 0 left tread, 1 right tread, 2 left flange, 3 right flange.
Nearly conformal contacts (flange root on gauge corner: B -> 0) have no Hertz solution; there
the lateral curvature sum is limited to ``B >= CONFORMAL_RATIO * A`` (an elongated ellipse,
a/b = 1/20 ... 20 within the extrapolated Kalker table) - a documented approximation of the
non-Hertzian contact.
"""
import functools
import hashlib
import os

import numpy as np

from . import contact_geometry as cg
from . import progress
from .cache import Streamed, cache_root, load_arrays, save_arrays, source_digest
from .constants import (
    TABLE_N_Y,
    TABLE_N_YAW,
    TABLE_N_YAW_OUTER,
    TABLE_Y_MAX,
    TABLE_YAW_FINE,
    TABLE_YAW_MAX,
)
from .contact_table import yaw_of_u
from .errors import ConfigError
from .hertz import hertz_constants
from .kalker import kalker_coefficients

__all__ = [
    'M_C11',
    'M_C22',
    'M_C23',
    'M_CA',
    'M_CB',
    'M_KH',
    'N_MODEL_FIELDS',
    'POISSON',
    'SLOT_ANGLE',
    'SLOT_GAP',
    'SLOT_MECH',
    'SLOT_NORMAL',
    'SLOT_POINT',
    'SLOT_RADIUS',
    'YOUNG_MODULUS',
    'build_model_table',
    'table_bounds',
]

YOUNG_MODULUS = 2.1e11   # Pa, steel (hertz.py default)
POISSON = 0.3            # steel
CONFORMAL_RATIO = 0.05   # lower limit of B / A for nearly conformal contacts

# derived fields appended after the geometry fields, per slot
M_CA, M_CB, M_C11, M_C22, M_C23, M_KH = range(6)
N_MECH = 6


def _side_field(slot, tread_field, flange_field):
    side = slot % 2
    return cg.field_index(side, tread_field if slot < 2 else flange_field)


# Geometry fields of contact_geometry.py that the step reads, per slot, in the order of the
# compact model layout: point (3), normal (3), rolling radius, contact angle [, flange gap].
_SLOT_SOURCE = tuple(
    tuple(_side_field(s, cg.F_TREAD_POINT, cg.F_FLANGE_POINT) + k for k in range(3))
    + tuple(_side_field(s, cg.F_TREAD_NORMAL, cg.F_FLANGE_NORMAL) + k for k in range(3))
    + (_side_field(s, cg.F_TREAD_RADIUS, cg.F_FLANGE_RADIUS),
       _side_field(s, cg.F_TREAD_ANGLE, cg.F_FLANGE_ANGLE))
    + ((cg.field_index(s % 2, cg.F_FLANGE_GAP),) if s >= 2 else ())
    for s in range(4))
_SLOT_CURV = tuple((_side_field(s, cg.F_TREAD_CURV_WHEEL_ROLL, cg.F_FLANGE_CURV_WHEEL_ROLL),
                    _side_field(s, cg.F_TREAD_CURV_WHEEL_LAT, cg.F_FLANGE_CURV_WHEEL_LAT),
                    _side_field(s, cg.F_TREAD_CURV_RAIL, cg.F_FLANGE_CURV_RAIL))
                   for s in range(4))

# Compact model layout (what the step needs, 60 fields instead of 48 + 24: the curvatures are
# used once, for the Hertz and Kalker fields). The look-up kernel derives the Z and roll
# derivatives from fields cg.F_Z and cg.F_ROLL (46, 47), so those keep their places:
#   0-7 tread left, 8-15 tread right, 16-24 flange left, 25-33 flange right (with the gap),
#   34-45 mechanics of slots 0 and 1, 46 Z, 47 roll, 48-59 mechanics of slots 2 and 3.
_SLOT_BASE = (0, 8, 16, 25)
SLOT_POINT = tuple(b for b in _SLOT_BASE)
SLOT_NORMAL = tuple(b + 3 for b in _SLOT_BASE)
SLOT_RADIUS = tuple(b + 6 for b in _SLOT_BASE)
SLOT_ANGLE = tuple(b + 7 for b in _SLOT_BASE)
SLOT_GAP = (24, 33, 24, 33)   # a tread slot has no gap: its side's flange gap (not read)
SLOT_MECH = (34, 40, cg.F_ROLL + 1, cg.F_ROLL + 1 + N_MECH)
N_MODEL_FIELDS = cg.F_ROLL + 1 + 2 * N_MECH
assert _SLOT_BASE[3] + 9 == SLOT_MECH[0] and SLOT_MECH[1] + N_MECH == cg.F_Z


def _compact(nodes, mech):
    """Model-layout node array (N_MODEL_FIELDS, n_y, n_yaw) from geometry and mechanics."""
    out = np.empty((N_MODEL_FIELDS, *nodes.shape[1:]))
    for s in range(4):
        for k, src in enumerate(_SLOT_SOURCE[s]):
            out[_SLOT_BASE[s] + k] = nodes[src]
        out[SLOT_MECH[s]:SLOT_MECH[s] + N_MECH] = mech[s * N_MECH:(s + 1) * N_MECH]
    out[cg.F_Z] = nodes[cg.F_Z]
    out[cg.F_ROLL] = nodes[cg.F_ROLL]
    return out


# The paper's wheel profile is not given. 'paper_profile' is a conical wheel with a flange
# whose conicity makes the constant-speed lateral wavelength of the section 5.1 bogie at
# 25 m/s equal to the paper's 13.25 m (Fig. 7); see the validation table.
PAPER_PROFILE_CONICITY = 0.0745


#: Model-layout fields of the flange slots (2, 3), geometry and mechanics: they take the flange
#: region's jump cells (contact_geometry.jump_cells).
FLANGE_FIELDS = np.zeros(N_MODEL_FIELDS, bool)
FLANGE_FIELDS[_SLOT_BASE[2]:SLOT_MECH[0]] = True
FLANGE_FIELDS[SLOT_MECH[2]:] = True


#: Between yaw nodes the look-up blends two yaw columns at fixed y: faithful where a tread jump
#: lies in the same or a nearby y cell in both columns (test_model_table: within 2 % of W lambda
#: with jumps moving up to 2 cells per yaw cell, S1002 above 70 mrad), not beyond (10 mrad
#: cells: 3-4 cells of travel, errors of dZ/dy of 8 % of lambda in the band between). Required
#: in the grid's uniform core (constants.TABLE_YAW_FINE), where a rolling wheelset runs; in the
#: stretched outer zone, reached only by a sliding or flanging wheelset, the jumps travel
#: further per yaw cell and the band between the columns' jumps is wider
#: (test_model_table measures the error there).
MAX_JUMP_TRAVEL_CELLS = 2
#: A jump with no jump in the neighbouring column closer than this (cells) is one that appears
#: or vanishes between the columns (its branches meet there), not one that travels.
_JUMP_MATCH_CELLS = 8


def jump_travel(jump_y):
    """Largest travel in y cells of a tread contact jump between neighbouring yaw columns.

    ``jump_y`` (n_y - 1, n_yaw), bool: the tread jump cells (contact_geometry.jump_cells,
    mask 0). Each jump cell is matched with the nearest jump cell of the neighbouring column
    within ``_JUMP_MATCH_CELLS``. Returns (cells, i, j): the largest travel, at y cell i between
    yaw columns j and j + 1 ((0, -1, -1) if no jump travels).
    """
    jump_y = np.asarray(jump_y, bool)
    worst = (0, -1, -1)
    for j in range(jump_y.shape[1] - 1):
        for a, b in ((j, j + 1), (j + 1, j)):
            here = np.where(jump_y[:, a])[0]
            there = np.where(jump_y[:, b])[0]
            if not len(here) or not len(there):
                continue
            dist = np.min(np.abs(here[:, None] - there[None, :]), axis=1)
            dist = np.where(dist <= _JUMP_MATCH_CELLS, dist, 0)
            k = int(np.argmax(dist))
            if dist[k] > worst[0]:
                worst = (int(dist[k]), int(here[k]), j)
    return worst


def _mechanics(nodes, cache):
    """Hertz and Kalker fields for every node and slot: array (4 * N_MECH, n_y, n_yaw).

    ``cache``: {rounded curvature sums: Hertz constants}, shared by the calls of one table (a
    node whose y-derivatives are unknown has the same curvatures in all three).
    """
    _, ny, npsi = nodes.shape
    out = np.zeros((4 * N_MECH, ny, npsi))
    for slot in range(4):
        iroll, ilat, irail = _SLOT_CURV[slot]
        a_curv = 0.5 * nodes[iroll]
        b_curv = 0.5 * (nodes[ilat] + nodes[irail])
        a_curv = np.where(a_curv > 1e-6, a_curv, 1.0 / (2.0 * 0.5))  # no contact: any value
        b_curv = np.maximum(b_curv, CONFORMAL_RATIO * a_curv)
        base = slot * N_MECH
        for i in range(ny):
            for j in range(npsi):
                key = (round(float(a_curv[i, j]), 9), round(float(b_curv[i, j]), 9))
                if key not in cache:
                    cache[key] = hertz_constants(key[0], key[1], YOUNG_MODULUS, POISSON)
                ca, cb, kh = cache[key]
                out[base + M_CA, i, j] = ca
                out[base + M_CB, i, j] = cb
                out[base + M_KH, i, j] = kh
        c11, c22, c23, _ = kalker_coefficients(out[base + M_CA] / out[base + M_CB], POISSON)
        out[base + M_C11] = c11
        out[base + M_C22] = c22
        out[base + M_C23] = c23
    return out


def _profiles(params):
    """Return the (wheel, rail) profiles of a parameter dict."""
    wheel, conicity = params['wheel_profile'], params['conicity']
    if wheel == 'paper_profile':
        wheel, conicity = 'conical', PAPER_PROFILE_CONICITY
    return cg.make_profiles(wheel, params['rail_profile'], params['rail_inclination'], conicity)


def geometry_from_params(params):
    """Return the :class:`contact_geometry.WheelsetGeometry` of a parameter dict."""
    return cg.WheelsetGeometry(*_profiles(params), params['track_gauge'],
                               params['flange_back_spacing'], params['wheel_radius'])


_GEOMETRY_KEYS = ('wheel_profile', 'rail_profile', 'rail_inclination', 'wheel_radius',
                  'track_gauge', 'flange_back_spacing', 'conicity')
_DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data')


def _cache_key(params, grid):
    """Return the hash of what the model table depends on.

    Geometry parameters, the content of profile files, the grid, the shipped profile data and
    the source of this module and of every module it imports, recursively
    (cache.source_digest: a code change, a moved or a new module never reuses a stale table).
    """
    h = hashlib.sha256(repr((tuple(params[k] for k in _GEOMETRY_KEYS), grid,
                             cg._TABLE_VERSION)).encode())
    for key in ('wheel_profile', 'rail_profile'):
        if os.path.isfile(str(params[key])):
            with open(params[key], 'rb') as f:
                h.update(f.read())
    h.update(_code_digest().encode())
    return h.hexdigest()[:24]


@functools.lru_cache(maxsize=1)
def _code_digest():
    """Return the source digest of the table's code and the shipped profile data, once a process.

    Hashing the files takes tens of ms, at every Simulation built; the code that runs is the
    one imported, so the files read once give its key (and a file edited later would not
    change what runs).
    """
    return source_digest(__name__, data=[_DATA_DIR])


def _geometry_table(params, what, grid):
    """Return (geometry or None, geometry table) of ``params`` on ``grid``.

    A stored table (the cache's or the package's, ContactTable.stored) needs neither the
    geometry nor its contact solver, whose compile alone takes tens of seconds: only the
    profiles, for the key. A stored table was built from a geometry that passed the checks
    below (and those of WheelsetGeometry).
    """
    wheel, rail = _profiles(params)
    digest = cg.geometry_digest(wheel, rail, params['track_gauge'],
                                params['flange_back_spacing'], params['wheel_radius'])
    gtab = cg.ContactTable.stored(digest, *grid)
    if gtab is not None:
        return None, gtab
    try:
        geometry = cg.WheelsetGeometry(wheel, rail, params['track_gauge'],
                                       params['flange_back_spacing'], params['wheel_radius'])
        centred = geometry.solve(0.0, 0.0)
        if np.any(centred.flange_gap < 0.0):
            # the flange overlaps the rail with the wheelset centred: no flangeway clearance
            raise ConfigError(
                f'{what}: the wheelset does not fit the track, its flanges penetrate the rails '
                f'by {-1e3 * float(np.min(centred.flange_gap)):.1f} mm when centred')
        return geometry, cg.ContactTable.cached(geometry, *grid)
    except cg.ContactSolveError as exc:
        raise ConfigError(f'{what}: {exc}') from None


def table_bounds(meta):
    """Return (y_max, yaw_max), m and rad: the half ranges of the table described by ``meta``."""
    return -float(meta[0]), -yaw_of_u(float(meta[3]), float(meta[6]), float(meta[7]))[0]


def build_model_table(params, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
                      n_yaw=TABLE_N_YAW, yaw_fine=TABLE_YAW_FINE, n_outer=TABLE_N_YAW_OUTER):
    """Geometry table extended with the contact mechanics fields, cached on disk.

    A cached table is used as it is (no profile fitting, no Newton-Raphson, no scipy): the
    start-up of a node or a run with known profiles costs a file read.

    Returns
    -------
    meta : ndarray (8,)
        y0, dy, n_y, yaw0, dyaw, n_yaw, yaw_fine, yaw_stretch of the grid (m, rad;
        :attr:`contact_table.ContactTable.meta`).
    data : ndarray (n_y n_yaw 9, N_MODEL_FIELDS)
        Node data for :func:`contact_geometry.table_lookup_kernel` with
        :data:`N_MODEL_FIELDS` fields.
    geometry : WheelsetGeometry or None
        None when the table came from the cache (build it with :func:`geometry_from_params`).
    """
    grid = (y_max, n_y, yaw_max, n_yaw, yaw_fine, n_outer)
    path = os.path.join(cache_root(), f'model_table_{_cache_key(params, grid)}.npz')
    entry = _load_entry(path, n_y, n_yaw)
    if entry is not None:
        return entry['meta'], entry['data'], None
    what = (f"wheel_profile {params['wheel_profile']!r} on rail_profile "
            f"{params['rail_profile']!r} (track_gauge {params['track_gauge']} m, "
            f"flange_back_spacing {params['flange_back_spacing']} m)")
    geometry, gtab = _geometry_table(params, what, grid)
    core = np.flatnonzero(np.abs(gtab.yaws) <= gtab.yaw_fine + 1e-12)
    cells, i, j = jump_travel(gtab.jump_y[0][:, core])
    j += int(core[0])
    if cells > MAX_JUMP_TRAVEL_CELLS:
        raise ConfigError(
            f'{what}: a contact jump travels {cells} cells of {gtab.dy * 1e3:g} mm in y '
            f'between the yaw nodes {gtab.yaws[j] * 1e3:.1f} and '
            f'{gtab.yaws[j + 1] * 1e3:.1f} mrad (near y = '
            f'{(gtab.y0 + (i + 0.5) * gtab.dy) * 1e3:.2f} mm): between them the table would '
            f'give false lateral forces (at most {MAX_JUMP_TRAVEL_CELLS} cells are faithful)')
    # seconds of work: say how far (the node prints it)
    doing = (f"deriving the contact mechanics table for {params['wheel_profile']}/"
             f"{params['rail_profile']}")
    progress.report(doing, 0.0)
    hertz = {}
    nodes = _compact(gtab.nodes, _mechanics(gtab.nodes, hertz))
    progress.report(doing, 0.4)
    # y-derivatives of the compact fields: the geometry's from the direct solve, the Hertz and
    # Kalker fields' by a central difference of _mechanics along them (step as the geometry's)
    hs = cg._SLOPE_STEP
    known = np.isfinite(gtab.nodes_dy).all(axis=0)
    gd = np.where(known, gtab.nodes_dy, 0.0)
    mech_dy = (_mechanics(gtab.nodes + hs * gd, hertz)
               - _mechanics(gtab.nodes - hs * gd, hertz)) / (2 * hs)
    progress.report(doing, 0.8)
    nodes_dy = _compact(gd, mech_dy)
    nodes_dy[:, ~known] = np.nan
    # the same jump cells as the geometry: the Hertz and Kalker fields jump with the curvatures.
    # The cells between the yaw grid's core and its outer zone count as jump cells too: each
    # side's node then takes its yaw slope from its own zone, so the core interpolates as a
    # table that ends at +-yaw_fine would (its faithfulness is what test_model_table checks),
    # and only the first outer cells blend the two zones' slopes.
    jump_yaw = gtab.jump_yaw.copy()
    core = np.flatnonzero(np.abs(gtab.yaws) <= gtab.yaw_fine + 1e-12)
    if core[0] > 0:
        jump_yaw[:, :, core[0] - 1] = True
        jump_yaw[:, :, core[-1]] = True
    tab = cg.ContactTable(nodes, gtab.status, gtab.y_max, gtab.yaw_max, gtab.digest,
                          jump_y=gtab.jump_y, jump_yaw=jump_yaw, nodes_dy=nodes_dy,
                          flange_fields=FLANGE_FIELDS, yaw_fine=gtab.yaw_fine,
                          n_outer=gtab.n_outer)
    # the geometry's table and the differences are done with: freed before the look-up data
    # (the largest array of a first start) is made (the compact fields live on in tab)
    del gtab, gd, known, mech_dy
    meta = tab.meta
    # the look-up data, the largest array of a first start, goes to the cache a few node rows
    # at a time, never whole in memory; the run maps it from there, as every later start does
    streamed = Streamed(np.float64, _table_data_shape(tab), _table_data_parts(tab))
    if save_arrays(path, meta=meta, data=streamed):
        entry = _load_entry(path, n_y, n_yaw)
        if entry is not None:
            progress.report(doing, 1.0)
            return entry['meta'], entry['data'], geometry
    data = _table_data(tab)   # a read-only cache: made in memory (only start-up is slower)
    progress.report(doing, 1.0)
    return meta, data, geometry


#: y node rows of the model table made into look-up data at a time (_table_data_parts): the
#: temporaries of a part come on top of the whole table's node values.
_ROWS_AT_ONCE = 16
#: Nodes on each side of a node that its slopes read (contact_geometry.cell_slopes: the
#: secants of the two cells on each side).
_SLOPE_REACH = 2


def _table_data_shape(tab):
    return (tab.n_y * tab.n_yaw * cg._N_NODE, tab.nodes.shape[0])


def _table_data_parts(tab):
    """Yield ``tab.data`` (contact_geometry.hermite_table_data) a few y node rows at a time.

    The data is node by node (y, then yaw), so a part is the rows of a few y nodes, made from
    the node values within :data:`_SLOPE_REACH` of them: the slopes of a node read no
    further, so the parts put together are the whole table's data. The temporaries of the
    whole table at once (about twenty arrays of its node values) would double the resident
    set of a first start.
    """
    rows_per_node = tab.n_yaw * cg._N_NODE
    for a in range(0, tab.n_y, _ROWS_AT_ONCE):
        b = min(a + _ROWS_AT_ONCE, tab.n_y)
        lo, hi = max(0, a - _SLOPE_REACH), min(tab.n_y, b + _SLOPE_REACH)
        part = cg.hermite_table_data(tab.nodes[:, lo:hi], tab.dy, tab.dyaw,
                                     tab.jump_y[:, lo:hi - 1], tab.jump_yaw[:, lo:hi],
                                     tab.nodes_dy[:, lo:hi], tab.flange_fields)
        yield part[(a - lo) * rows_per_node:(b - lo) * rows_per_node]


def _table_data(tab):
    """``tab.data`` in memory, made from :func:`_table_data_parts`."""
    data = np.empty(_table_data_shape(tab))
    at = 0
    for part in _table_data_parts(tab):
        data[at:at + part.shape[0]] = part
        at += part.shape[0]
    return data


#: Model tables this process has read and checked, by (path, inode, size, mtime, ctime): a
#: campaign's worker or a test session builds many simulations on one table, and each read would
#: check the whole file's digest again. A file replaced by a rebuild (a rename: another inode)
#: or rewritten is read afresh. The newest few are kept (mapped, they hold no memory).
_LOADED = {}
_LOADED_MAX = 4


def _load_entry(path, n_y, n_yaw):
    """Return the cached model table at ``path`` with ``data`` memory-mapped, or None.

    Memory-mapped (cache.load_arrays): the table is about 126 MB at the default grid
    (:data:`N_MODEL_FIELDS` fields, nine values per node, on 301 x 97 nodes), and a run
    touches the pages of the cells it passes through only, so they alone count in the node's
    resident set. An entry read before by this process, unchanged on disk, is not read again
    (:data:`_LOADED`).
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    key = (path, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns, n_y, n_yaw)
    if key in _LOADED:
        return _LOADED[key]
    entry = _read_entry(path, n_y, n_yaw)
    if entry is not None:
        for old in [k for k in _LOADED if k[0] == path][:] + list(_LOADED)[:-_LOADED_MAX + 1]:
            _LOADED.pop(old, None)
        _LOADED[key] = entry
    return entry


def _read_entry(path, n_y, n_yaw):
    # the look-up kernel indexes data by the grid in meta, rows in C order (n_y, n_yaw, values
    # per node), a field per column: an entry of any other shape would be read past its end,
    # so load_arrays checks the shapes (values per node: contact_geometry._N_NODE, the value and
    # its cell slopes).
    entry = load_arrays(path, {'meta': (8,),
                               'data': (n_y * n_yaw * cg._N_NODE, N_MODEL_FIELDS)},
                        mapped=('data',))
    if entry is not None and (entry['meta'][2], entry['meta'][5]) == (n_y, n_yaw):
        return entry
    return None
