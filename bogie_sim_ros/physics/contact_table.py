"""The contact geometry on a (lateral displacement, yaw) grid, interpolated bicubically.

:class:`ContactTable` solves the contact constraints (:mod:`contact_solver`) at every node and
interpolates between them (:func:`table_lookup_kernel`): bicubic Hermite cells with
shape-preserving, jump-aware node slopes (:func:`cell_slopes`, :func:`jump_cells`).
"""
import hashlib
import math
import os
import time

import numpy as np

from . import progress
from ._jit import njit
from .cache import cache_root, load_arrays, save_arrays, source_digest, unpack_entry
from .constants import (
    TABLE_N_Y,
    TABLE_N_YAW,
    TABLE_N_YAW_OUTER,
    TABLE_Y_MAX,
    TABLE_YAW_FINE,
    TABLE_YAW_MAX,
)
from .contact_fields import (
    _A_FLANGE_STAT,
    _A_S_FLANGE,
    _A_S_TREAD,
    _A_Z_ABS,
    _N_NODE,
    _N_OUT,
    F_ROLL,
    F_Z,
    FLANGE_FIELDS,
    K_DPSI,
    K_DY,
    K_DYPSI,
    K_VALUE,
    N_FIELDS,
)
from .contact_solver import solve_kernel
from .errors import ConfigError

#: The package's contact tables of the shipped parameter files' profile sets, each the
#: xz-compressed cache entry (``contact_table_<key>.npz.xz``, key :meth:`ContactTable.cache_key`);
#: ``python -m bogie_sim_ros.physics.shipped_tables`` rebuilds them.
SHIPPED_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', 'tables')

# Table format 2: jump-aware, shape-preserving Hermite slopes stored per cell side (9 per node).
_TABLE_VERSION = 2

#: A cell whose tread (or flange-region) contact point moves by more than this on the wheel
#: between its two nodes holds a contact jump. Smooth travel is ~dy (0.1 mm per 0.1 mm cell on a
#: cone) and at most 0.5 mm per cell on S1002/UIC60 near conformal contact; genuine jumps of the
#: shipped pairs are 3.7-21 mm.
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
    in the neighbouring cells (a false outward force next to the flange-root jump of
    paper_profile, the centred S1002 wheelset on a local maximum of Z). Here:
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

#: Yaw nodes of the default table grid, ``constants.TABLE_N_YAW`` (why the grid is what it is:
#: ``constants.TABLE_YAW_MAX``).
DEFAULT_N_YAW = TABLE_N_YAW


# --- the yaw grid -----------------------------------------------------------------------------
# The look-up interpolates in an index coordinate u, uniform over the nodes, with the yaw
# psi = g(u): g(u) = u for |u| <= u_fine (the fine core) and u + a (|u| - u_fine)^3 sign(u)
# beyond (the stretched outer zone). g is C2 at u_fine (g' = 1 + 3 a v^2, g'' = 6 a v, v =
# |u| - u_fine), so the interpolant, a bicubic Hermite cell in (y, u), is C1 in yaw too, and
# the yaw derivatives follow by the chain rule. a = 0 (no outer zone) is the uniform grid.


@njit
def yaw_of_u(u, u_fine, stretch):
    """Return (psi, dpsi/du, d2psi/du2) at index coordinate u (rad) of the yaw grid."""
    v = abs(u) - u_fine
    if stretch == 0.0 or v <= 0.0:
        return u, 1.0, 0.0
    s = 1.0 if u > 0.0 else -1.0
    psi = s * (u_fine + v + stretch * v * v * v)
    return psi, 1.0 + 3.0 * stretch * v * v, s * 6.0 * stretch * v


@njit
def u_of_yaw(psi, u_fine, stretch):
    """Inverse of :func:`yaw_of_u`: the index coordinate u (rad) of yaw psi (rad).

    Beyond the core, v + a v^3 = |psi| - u_fine is a cubic with one real root (Cardano), then
    one Newton step against the cancellation of Cardano's two terms for small v.
    """
    w = abs(psi) - u_fine
    if stretch == 0.0 or w <= 0.0:
        return psi
    q = 0.5 * w / stretch
    r = math.sqrt(q * q + 1.0 / (27.0 * stretch ** 3))
    v = (q + r) ** (1.0 / 3.0) - (r - q) ** (1.0 / 3.0)
    v -= (v + stretch * v ** 3 - w) / (1.0 + 3.0 * stretch * v * v)
    return (u_fine + v) if psi > 0.0 else -(u_fine + v)


def yaw_grid(yaw_max, n_yaw, yaw_fine=None, n_outer=0):
    """Return (u0, du, u_fine, stretch) of a yaw grid.

    ``n_yaw`` nodes over [-yaw_max, yaw_max] (rad): uniform over [-yaw_fine, yaw_fine], then
    ``n_outer`` cells on each side that widen as (|u| - u_fine)^2 to reach ``yaw_max``.
    ``n_outer = 0``: a uniform grid (``yaw_fine`` is then ``yaw_max``).
    """
    if n_outer == 0 or yaw_fine is None:
        du = 2.0 * yaw_max / (n_yaw - 1)
        return -yaw_max, du, yaw_max, 0.0
    core_cells = n_yaw - 1 - 2 * n_outer
    if core_cells < 2 or core_cells % 2 or not 0.0 < yaw_fine < yaw_max:
        raise ValueError(f'yaw grid: {n_yaw} nodes with {n_outer} outer cells per side and a '
                         f'core of +-{yaw_fine} rad cannot reach {yaw_max} rad')
    du = 2.0 * yaw_fine / core_cells
    v = n_outer * du
    stretch = (yaw_max - yaw_fine - v) / v ** 3
    if stretch < 0.0:
        raise ValueError(f'yaw grid: {n_outer} outer cells of {du} rad already pass {yaw_max} rad')
    return -(yaw_fine + v), du, yaw_fine, stretch


def _yaw_zones(yaw_max, n_yaw, yaw_fine, n_outer):
    """Return (yaw_fine, n_outer) of a table grid; ``n_outer`` None: the default grid's.

    The default grid (constants) has its stretched outer zone; a grid given by its range and
    node count alone (``yaw_max``, ``n_yaw``) is uniform.
    """
    if n_outer is None:
        default = (yaw_max, n_yaw) == (TABLE_YAW_MAX, TABLE_N_YAW)
        n_outer = TABLE_N_YAW_OUTER if default else 0
        yaw_fine = TABLE_YAW_FINE if default else None
    if n_outer == 0:
        yaw_fine = yaw_max
    return yaw_fine, n_outer


def yaw_nodes(yaw_max, n_yaw, yaw_fine=None, n_outer=0):
    """Return the yaw of every node of :func:`yaw_grid`'s grid, rad (n_yaw,)."""
    u0, du, u_fine, stretch = yaw_grid(yaw_max, n_yaw, yaw_fine, n_outer)
    grid = u0 + du * np.arange(n_yaw)
    out = np.array([yaw_of_u(u, u_fine, stretch)[0] for u in grid])
    out[0], out[-1] = -yaw_max, yaw_max     # exact ends
    if n_yaw % 2:
        out[n_yaw // 2] = 0.0
    return out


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



def hermite_table_data(nodes, dy, dyaw, jump_y, jump_yaw, nodes_dy=None, flange_fields=None):
    """Table data for :func:`table_lookup_kernel` from node values (fields, n_y, n_yaw).

    Returns the (n_y n_yaw 9, fields) array the kernel reads: node by node (C order of y, then
    yaw), the node's nine values (:func:`table_lookup_kernel`) one row each, every field in a
    row.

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
    # the fields last: a look-up reads the same rows of every field, contiguous (one cell is a
    # few pages, and the sum over the fields runs in SIMD lanes)
    return np.ascontiguousarray(np.moveaxis(out, 0, -1).reshape(-1, f.shape[0]))


#: Status of a table node without a solution of its own (:meth:`ContactTable.build`).
ST_UNSOLVED = 4


def _solve_column(geometry, ys, p, nodes, status, branch, nodes_dy):
    """Solve one yaw column of :meth:`ContactTable.build` (arrays of that column, filled)."""
    n_y = len(ys)
    out = np.empty(_N_OUT)
    side = np.empty((2, _N_OUT))
    x0 = np.empty(4)
    hs = _SLOPE_STEP
    arrays = geometry._arrays()
    solved = np.zeros(n_y, bool)
    for i, yv in enumerate(ys):
        x0[:] = 0.0
        st = solve_kernel(yv, p, x0, False, *arrays, out)
        if st in (1, 3):
            continue
        solved[i] = True
        nodes[:, i] = out[:N_FIELDS]
        status[i] = st
        branch[i, 0:2] = out[_A_S_TREAD:_A_S_TREAD + 2]
        branch[i, 2] = st
        branch[i, 3:5] = out[_A_S_FLANGE:_A_S_FLANGE + 2]
        branch[i, 5:7] = out[_A_FLANGE_STAT:_A_FLANGE_STAT + 2]
        same = []
        for q, sgn in enumerate((-1.0, 1.0)):
            x0[:] = (out[_A_S_TREAD], out[_A_S_TREAD + 1], out[_A_Z_ABS], out[F_ROLL])
            sq = solve_kernel(yv + sgn * hs, p, x0, True, *arrays, side[q])
            same.append(sq == st and sq != 1 and _same_branch(out, side[q]))
        if same[0] and same[1]:
            nodes_dy[:, i] = (side[1, :N_FIELDS] - side[0, :N_FIELDS]) / (2 * hs)
        elif same[1]:
            nodes_dy[:, i] = (side[1, :N_FIELDS] - out[:N_FIELDS]) / hs
        elif same[0]:
            nodes_dy[:, i] = (out[:N_FIELDS] - side[0, :N_FIELDS]) / hs
        else:
            nodes_dy[:, i] = np.nan
    centre = int(np.argmin(np.abs(ys)))
    if not solved[centre]:
        raise ConfigError(
            f'contact table of wheel {geometry.wheel.name!r} on rail {geometry.rail.name!r}: '
            f'at yaw {p * 1e3:.0f} mrad the centred wheelset does not rest on both rails (a '
            'wheel leaves its rail): the yaw range of the table is beyond this geometry')
    for i in range(n_y):
        if solved[i]:
            continue
        k = i
        while not solved[k]:
            k += 1 if i < centre else -1
        nodes[:, i] = nodes[:, k]
        branch[i] = branch[k]
        status[i] = ST_UNSOLVED
        nodes_dy[:, i] = np.nan


class ContactTable:
    """Contact geometry precomputed on a (y, yaw) grid, interpolated bicubically.

    Interpolation: bicubic Hermite per cell, cubic in y and in yaw, with shape-preserving,
    jump-aware node slopes (:func:`cell_slopes`): monotone in every cell along every node line
    where the nodes are, C1 except at the sides of the cells that hold a contact jump
    (:func:`jump_cells`), whose neighbours see the slope of their own branch. Outside the grid
    the look-up clamps to the edge and returns flag 1 (``lookup`` returns it too).

    Attributes
    ----------
    data : ndarray, float64, (n_y n_yaw 9, fields)
        Node data for :func:`table_lookup_kernel` (:func:`hermite_table_data`), made on first
        use.
    y0, dy, n_y : y grid (m).
    yaw0, dyaw, n_yaw, yaw_fine, yaw_stretch : yaw grid in its index coordinate u (rad;
        :func:`yaw_grid`): uniform cells of dyaw over +-yaw_fine, stretched beyond (the yaw
        itself on a uniform grid, yaw_stretch = 0).
    yaws : ndarray (n_yaw,), the yaw of each node column, rad.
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
                 jump_yaw=None, nodes_dy=None, flange_fields=None, yaw_fine=None, n_outer=0):
        self.nodes = np.ascontiguousarray(nodes, dtype=float)
        self.status = np.asarray(status)
        _, self.n_y, self.n_yaw = self.nodes.shape
        self.y_max, self.yaw_max = float(y_max), float(yaw_max)
        self.y0 = -self.y_max
        self.dy = 2 * self.y_max / (self.n_y - 1)
        self.n_outer = int(n_outer)
        self.yaw0, self.dyaw, self.yaw_fine, self.yaw_stretch = yaw_grid(
            self.yaw_max, self.n_yaw, yaw_fine, self.n_outer)
        self.yaws = yaw_nodes(self.yaw_max, self.n_yaw, yaw_fine, self.n_outer)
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
              n_yaw=DEFAULT_N_YAW, yaw_fine=None, n_outer=None):
        """Solve at every grid node (continuation is not needed: each node scans afresh).

        The y-derivative of every field at a node comes from two more solves at y +- 2 um
        (warm-started from the node): a central difference, error ~ (2 um)^2 d3f/dy3 / 6 plus
        the solver tolerance over 4 um (1e-11 m / 4e-6 m ~ 3e-6 in dZ/dy), far below the 2 %
        of the conicity the lateral force needs. One-sided where the other side is on another
        branch, NaN (the table then uses its node differences) where both are.

        A node without a solution (no resting position, or Newton-Raphson failing) lies beyond
        the flange contact of that yaw (:data:`constants.TABLE_YAW_MAX`): it takes the values of
        the nearest solved node of its column toward the centre and status
        :data:`ST_UNSOLVED`; a column whose centred node has no solution is refused.

        Raises ConfigError when two tread contact jumps lie in neighbouring cells of the y grid
        inside the fine yaw core: the branch between them is narrower than a cell, its slope
        cannot be taken from the table, and interpolating through both would give a false
        lateral force.
        """
        yaw_fine, n_outer = _yaw_zones(yaw_max, n_yaw, yaw_fine, n_outer)
        t0 = time.perf_counter()
        ys = np.linspace(-y_max, y_max, n_y)
        ps = yaw_nodes(yaw_max, n_yaw, yaw_fine, n_outer)
        nodes = np.empty((N_FIELDS, n_y, n_yaw))
        status = np.zeros((n_y, n_yaw), dtype=np.int8)
        branch = np.empty((n_y, n_yaw, 7))
        nodes_dy = np.empty((N_FIELDS, n_y, n_yaw))
        what = f'building contact table for {geometry.wheel.name}/{geometry.rail.name}'
        for j, p in enumerate(ps):
            _solve_column(geometry, ys, p, nodes[:, :, j], status[:, j], branch[:, j],
                          nodes_dy[:, :, j])
            progress.report(what, (j + 1) / len(ps))  # seconds of work: say how far
        jump_y, jump_yaw = jump_cells(branch)
        core = np.abs(ps) <= yaw_fine + 1e-12
        close = jump_y[0, 1:] & jump_y[0, :-1] & core[None, :]
        if np.any(close):
            i, j = np.argwhere(close)[0]
            raise ConfigError(
                f'contact table of wheel {geometry.wheel.name!r} on rail {geometry.rail.name!r}: '
                f'two contact jumps at y = {ys[i] * 1e3:.2f} ... {ys[i + 2] * 1e3:.2f} mm, yaw '
                f'{ps[j] * 1e3:.0f} mrad, closer than two cells of the {(ys[1] - ys[0]) * 1e3:g}'
                f' mm grid: the table cannot represent the contact between them faithfully')
        return cls(nodes, status, y_max, yaw_max, geometry.digest(), time.perf_counter() - t0,
                   jump_y, jump_yaw, nodes_dy, yaw_fine=yaw_fine, n_outer=n_outer)

    @staticmethod
    def cache_key(digest, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
                  n_yaw=DEFAULT_N_YAW, yaw_fine=None, n_outer=None):
        """Return the cache key of the table of geometry ``digest`` on a grid.

        It hashes ``digest`` (:func:`contact_geometry.geometry_digest`: the spline data of both
        profiles, gauge, flange-back spacing, r0), the grid and the source of this module and
        of everything it imports (cache.source_digest: a solver edit never reuses old geometry).
        """
        yaw_fine, n_outer = _yaw_zones(yaw_max, n_yaw, yaw_fine, n_outer)
        return hashlib.sha256(repr((digest, y_max, n_y, yaw_max, n_yaw, yaw_fine, n_outer,
                                    _TABLE_VERSION,
                                    source_digest('bogie_sim_ros.physics.contact_geometry'))
                                   ).encode()).hexdigest()[:24]

    @classmethod
    def stored(cls, digest, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
               n_yaw=DEFAULT_N_YAW, yaw_fine=None, n_outer=None, cache_dir=None):
        """Return the table of geometry ``digest`` from the cache or the package, else None.

        The cache first, then the tables shipped with the package (:data:`SHIPPED_DIR`, under
        the same key: made by the same sources), unpacked into the cache.
        No profile fitting and no contact solve: a stored table costs a file read.
        """
        yaw_fine, n_outer = _yaw_zones(yaw_max, n_yaw, yaw_fine, n_outer)
        key = cls.cache_key(digest, y_max, n_y, yaw_max, n_yaw, yaw_fine, n_outer)
        path = os.path.join(cache_dir or cache_root(), f'contact_table_{key}.npz')
        shapes = {'nodes': (N_FIELDS, n_y, n_yaw), 'status': (n_y, n_yaw),
                  'y_max': (), 'yaw_max': (),
                  'jump_y': (2, n_y - 1, n_yaw), 'jump_yaw': (2, n_y, n_yaw - 1),
                  'nodes_dy': (N_FIELDS, n_y, n_yaw)}
        z = load_arrays(path, shapes)
        if z is None:
            z = unpack_entry(os.path.join(SHIPPED_DIR, f'contact_table_{key}.npz.xz'), path,
                             shapes)
        if z is None:
            return None
        return cls(z['nodes'], z['status'], float(z['y_max']), float(z['yaw_max']), digest,
                   jump_y=z['jump_y'], jump_yaw=z['jump_yaw'], nodes_dy=z['nodes_dy'],
                   yaw_fine=yaw_fine, n_outer=n_outer)

    @classmethod
    def cached(cls, geometry, y_max=TABLE_Y_MAX, n_y=TABLE_N_Y, yaw_max=TABLE_YAW_MAX,
               n_yaw=DEFAULT_N_YAW, yaw_fine=None, n_outer=None, cache_dir=None):
        """Load from ``$XDG_CACHE_HOME/bogie_sim_ros`` (or ``~/.cache/...``) or build and save.

        Loaded as :meth:`stored` (the cache, then the package's tables; key
        :meth:`cache_key`). A damaged entry is reported and rebuilt.
        """
        yaw_fine, n_outer = _yaw_zones(yaw_max, n_yaw, yaw_fine, n_outer)
        grid = (y_max, n_y, yaw_max, n_yaw, yaw_fine, n_outer)
        tab = cls.stored(geometry.digest(), *grid, cache_dir=cache_dir)
        if tab is not None:
            return tab
        key = cls.cache_key(geometry.digest(), *grid)
        path = os.path.join(cache_dir or cache_root(), f'contact_table_{key}.npz')
        tab = cls.build(geometry, *grid)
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
                                   droll, self.yaw_fine, self.yaw_stretch)

    @property
    def meta(self):
        """The grid as the model passes it to the look-up: (8,) float array.

        y0, dy, n_y, yaw0, dyaw, n_yaw, yaw_fine, yaw_stretch (:func:`table_lookup_kernel`).
        """
        return np.array([self.y0, self.dy, self.n_y, self.yaw0, self.dyaw, self.n_yaw,
                         self.yaw_fine, self.yaw_stretch], dtype=float)


# bicubic Hermite table look-up --------------------------------------------------------------
@njit(inline='always')
def _cell_sum(data, f, k0, k1, u0, du0, u1, du1, v0, dv0, v1, dv1):
    """Return the bicubic Hermite sum over the four corners of one cell of field ``f``.

    Corner (0, 0) at row ``k0`` of ``data``, (1, 0) at row ``k1``, the (., 1) corners one node
    (``_N_NODE`` rows) further; each corner reads the slopes its own cell uses (``K_DY + a``,
    ``K_DPSI + b``, ``K_DYPSI + 2 a + b``). ``u0, du0, u1, du1``: the y basis functions (or a
    derivative of them) of the values and slopes at the lower and upper y node, the slope
    ones times dy; ``v0, dv0, v1, dv1`` likewise in yaw.
    """
    n = _N_NODE
    return (u0 * (v0 * data[k0, f] + dv0 * data[k0 + K_DPSI, f]
                  + v1 * data[k0 + n, f] + dv1 * data[k0 + n + K_DPSI + 1, f])
            + du0 * (v0 * data[k0 + K_DY, f] + dv0 * data[k0 + K_DYPSI, f]
                     + v1 * data[k0 + n + K_DY, f] + dv1 * data[k0 + n + K_DYPSI + 1, f])
            + u1 * (v0 * data[k1, f] + dv0 * data[k1 + K_DPSI, f]
                    + v1 * data[k1 + n, f] + dv1 * data[k1 + n + K_DPSI + 1, f])
            + du1 * (v0 * data[k1 + K_DY + 1, f] + dv0 * data[k1 + K_DYPSI + 2, f]
                     + v1 * data[k1 + n + K_DY + 1, f] + dv1 * data[k1 + n + K_DYPSI + 3, f]))


@njit
def table_lookup_kernel(y, psi, y0, dy, ny, psi0, dpsi, npsi, data, values, dz, droll,
                        yaw_fine=0.0, yaw_stretch=0.0):
    """Interpolate every field at (y, psi); the njit kernel behind :meth:`ContactTable.lookup`.

    Parameters
    ----------
    y, psi : float
        Wheelset lateral displacement (m) and yaw (rad) relative to the track.
    y0, dy, ny, psi0, dpsi, npsi : float, float, int, float, float, int
        Grid: ``y_i = y0 + i dy`` (i < ny); in yaw, the index coordinate ``u_j = psi0 + j
        dpsi`` (j < npsi) of the yaw nodes ``psi_j = yaw_of_u(u_j)``.
    yaw_fine, yaw_stretch : float
        The yaw grid's core half-width and stretch (:func:`yaw_grid`); 0, 0: uniform in yaw.
    data : ndarray, float64, (ny npsi 9, fields)
        Node data (:func:`hermite_table_data`): per node (C order of y, then yaw) nine rows,
        the value, then the y slope, the yaw slope and the cross derivative that each adjacent
        cell uses (they differ only at the sides of a contact-jump cell); a field per column.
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
    psi = u_of_yaw(psi, yaw_fine, yaw_stretch)    # from here on psi is the index coordinate u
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
    # u (v). Scalars, and each field one 16-term sum (:func:`_cell_sum`): half the cost of the
    # basis in small arrays.
    u2 = u * u
    v2 = v * v
    a0, b0 = 2.0 * u2 * u - 3.0 * u2 + 1.0, (u2 * u - 2.0 * u2 + u) * dy
    a1, b1 = -2.0 * u2 * u + 3.0 * u2, (u2 * u - u2) * dy
    c0, d0 = 2.0 * v2 * v - 3.0 * v2 + 1.0, (v2 * v - 2.0 * v2 + v) * dpsi
    c1, d1 = -2.0 * v2 * v + 3.0 * v2, (v2 * v - v2) * dpsi
    k0 = (i * npsi + j) * _N_NODE        # the first row of corner (0, 0) of the cell
    k1 = k0 + npsi * _N_NODE             # and of corner (1, 0)
    # every field the caller asks for: the model appends its own fields to the geometry ones
    for f in range(values.shape[0]):
        values[f] = _cell_sum(data, f, k0, k1, a0, b0, a1, b1, c0, d0, c1, d1)
    # d/du, d2/du2 (and likewise v) of the basis
    ua0, ub0 = 6.0 * u2 - 6.0 * u, (3.0 * u2 - 4.0 * u + 1.0) * dy
    ua1, ub1 = -6.0 * u2 + 6.0 * u, (3.0 * u2 - 2.0 * u) * dy
    uc0, ud0 = 12.0 * u - 6.0, (6.0 * u - 4.0) * dy
    uc1, ud1 = -12.0 * u + 6.0, (6.0 * u - 2.0) * dy
    va0, vb0 = 6.0 * v2 - 6.0 * v, (3.0 * v2 - 4.0 * v + 1.0) * dpsi
    va1, vb1 = -6.0 * v2 + 6.0 * v, (3.0 * v2 - 2.0 * v) * dpsi
    vc0, vd0 = 12.0 * v - 6.0, (6.0 * v - 4.0) * dpsi
    vc1, vd1 = -12.0 * v + 6.0, (6.0 * v - 2.0) * dpsi
    # derivatives per unit u, then per rad of yaw: d/dpsi = (d/du) / g', d2/dpsi2 = (d2/du2 -
    # (d/du) g'' / g') / g'^2 with psi = g(u) (yaw_of_u)
    _p, g1, g2 = yaw_of_u(psi, yaw_fine, yaw_stretch)
    for f, d in ((F_Z, dz), (F_ROLL, droll)):
        d[0] = _cell_sum(data, f, k0, k1, ua0, ub0, ua1, ub1, c0, d0, c1, d1) / dy
        du1 = _cell_sum(data, f, k0, k1, a0, b0, a1, b1, va0, vb0, va1, vb1) / dpsi
        d[1] = du1 / g1
        d[2] = _cell_sum(data, f, k0, k1, uc0, ud0, uc1, ud1, c0, d0, c1, d1) / (dy * dy)
        d[3] = (_cell_sum(data, f, k0, k1, ua0, ub0, ua1, ub1, va0, vb0, va1, vb1)
                / (dy * dpsi * g1))
        du2 = _cell_sum(data, f, k0, k1, a0, b0, a1, b1, vc0, vd0, vc1, vd1) / (dpsi * dpsi)
        d[4] = (du2 - du1 * g2 / g1) / (g1 * g1)
    return flag

