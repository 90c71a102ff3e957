"""The model's contact table against the direct Newton-Raphson solve, across the contact jumps.

Issue 11, part 1: the table must not invent forces. For S1002/UIC60 1:40 and for the conical
``paper_profile`` of config/single_wheelset_bogie.yaml, every field of the model table
(model.table_interp, the one look-up the step runs) is scanned against the direct solve
(contact_geometry.WheelsetGeometry.solve_raw, plus model_table's Hertz/Kalker fields of it) on a
grid 20x finer than the table's: over every cell within three cells of a contact jump found by a
scan of the direct solve, and over a random sample of the other cells, at yaw values on and
between the table's yaw nodes. Asserted (issue 11):

* Z within 1 um outside one table cell of a jump;
* the lateral force -W dZ/dy of the table and of the direct solve within 2 % of W lambda there
  (W cancels: |dZ/dy_table - dZ/dy_direct| < 0.02 lambda). lambda is read as the pair's
  equivalent conicity at 3 mm amplitude (EN 15302 harmonic linearisation of the direct solve):
  0.185 for S1002/UIC60 1:40, 0.078 for paper_profile (nominal conicity 0.0745);
* the sign of the slope of every field equals the direct solve's wherever the direct solve is
  monotone: on each run of constant sign of its fine differences, except within one table cell
  of the run's ends (an extremum of the direct solve falls anywhere inside a cell, the table's
  next to a node) and where the field changes across one table cell by less than twice its own
  interpolation error away from jumps (below that the sign is not resolved; that error is
  printed).

"Within one table cell of a jump": between yaw nodes the table blends the two neighbouring yaw
columns, whose jumps may lie in different cells; the cells holding the jump in either column
count as the jump's cells, and there (between yaw nodes only) the slope signs are not asserted:
the cubic blend of two columns with their jumps in different cells is not monotone. The yaw
grid (contact_geometry.DEFAULT_N_YAW, 2.5 mrad cells) keeps the jump within one or two cells
between neighbouring columns up to 80 mrad (S1002's flange-root jumps travel fastest: 2 cells
per yaw cell above 70 mrad), so the band between the columns' jump cells is at most one cell
from either jump cell. The yaws between nodes are taken mid-cell (the blend's worst point),
at small yaw and at the large yaws of a slide (26-79 mrad): on the former 10 mrad grid the
band was 3-4 cells wide there (S1002 at 45 mrad: dZ/dy off by 8 % of lambda next to it;
paper_profile at 35 mrad: dZ/dy = -0.026 instead of +0.0014 inside it).
"""
import math

import numpy as np
import pytest

from bogie_sim_ros.physics import contact_geometry as cg
from bogie_sim_ros.physics import model as mdl
from bogie_sim_ros.physics import model_table as mt
from bogie_sim_ros.physics.params import resolve_params

FINE = 20          # fine points per table cell (issue: at least 20x finer than the table)
N_SAMPLE = 10      # smooth cells scanned besides the jump windows, per yaw
TRAVEL = 2e-3      # a contact point moving > 2 mm on the wheel between two points is a jump


@pytest.fixture(scope='module', params=['S1002', 'paper_profile'])
def case(request):
    params = resolve_params({'wheel_profile': request.param})
    meta, data, geometry = mt.build_model_table(params)
    geometry = geometry or mt.geometry_from_params(params)
    lam = geometry.equivalent_conicity(0.003)
    return request.param, params, meta, data, geometry, lam


def _direct(geometry, ys, yaw):
    """Model-layout fields of the direct solve and the branch per point.

    The branch: tread S (2), status, flange-region S (2), flange stationarity (2), as
    ContactTable.build records them.
    """
    vals = np.empty((cg.N_FIELDS, len(ys), 1))
    branch = np.empty((len(ys), 7))
    out = np.empty(cg._N_OUT)
    for k, y in enumerate(ys):
        st, o = geometry.solve_raw(y, yaw, out)
        vals[:, k, 0] = o[:cg.N_FIELDS]
        branch[k, :2] = o[cg._A_S_TREAD:cg._A_S_TREAD + 2]
        branch[k, 2] = st
        branch[k, 3:5] = o[cg._A_S_FLANGE:cg._A_S_FLANGE + 2]
        branch[k, 5:7] = o[cg._A_FLANGE_STAT:cg._A_FLANGE_STAT + 2]
    return mt._compact(vals, mt._mechanics(vals, {}))[:, :, 0], branch


def _table(meta, data, ys, yaw):
    v = np.empty(mt.N_MODEL_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    fields = np.empty((mt.N_MODEL_FIELDS, len(ys)))
    dzdy = np.empty(len(ys))
    for k, y in enumerate(ys):
        assert mdl.table_interp(meta, data, y, yaw, v, dz, dphi) == 0
        fields[:, k] = v
        dzdy[k] = dz[0]
    return fields, dzdy


def _jumps(branch):
    """Return the indices k where the contact jumps between point k and k + 1."""
    d = np.abs(np.diff(branch[:, :3], axis=0))
    return np.where((np.max(d[:, :2], axis=1) > TRAVEL) | (d[:, 2] > 0))[0]


def _flange_jumps(branch):
    """Return the indices k where the flange fields jump between point k and k + 1.

    Those of :func:`_jumps`, and where the flange region's nearest point jumps or changes kind
    (contact_geometry.jump_cells, mask 1).
    """
    d = np.abs(np.diff(np.nan_to_num(branch, nan=0.0), axis=0))
    own = (np.max(d[:, 3:5], axis=1) > TRAVEL) | (np.max(d[:, 5:7], axis=1) > 0)
    return np.union1d(_jumps(branch), np.where(own)[0])


def _yaw_columns(meta, yaw):
    psi0, dpsi = meta[3], meta[4]
    j = (yaw - psi0) / dpsi
    if abs(j - round(j)) < 1e-9:
        return [psi0 + round(j) * dpsi]
    return [psi0 + math.floor(j) * dpsi, psi0 + math.ceil(j) * dpsi]


def _scan(case, yaw, rng):  # noqa: C901, PLR0912, PLR0915 - to split
    name, _params, meta, data, geometry, lam = case
    y0, dy, ny = meta[0], meta[1], int(meta[2])
    nodes = y0 + dy * np.arange(ny)
    # the jumps' cells at the yaw columns the table blends here, and at this yaw itself
    zone = set()
    flange_zone = set()   # the flange fields' jump cells (between yaw nodes only, below)
    columns = _yaw_columns(meta, yaw)
    for p in [*columns, yaw]:
        column_branch = _direct(geometry, nodes, p)[1]
        zone.update(int(c) for c in _jumps(column_branch))
        flange_zone.update(int(c) for c in _flange_jumps(column_branch))
    blend = len(columns) == 2
    cells = set()
    for c in zone:
        cells.update(range(max(c - 3, 0), min(c + 4, ny - 1)))
    cells.update(int(c) for c in rng.choice(ny - 1, N_SAMPLE, replace=False))
    windows = []
    for c in sorted(cells):
        if windows and windows[-1][1] == c:
            windows[-1][1] = c + 1
        else:
            windows.append([c, c + 1])
    worst = {'z': (0.0, None), 'force': (0.0, None)}
    field_err = np.zeros(mt.N_MODEL_FIELDS)
    signs = []
    n_points = n_jumps = 0
    for a, b in windows:
        ys = y0 + dy * np.linspace(a, b, FINE * (b - a) + 1)
        h = ys[1] - ys[0]
        fd, branch = _direct(geometry, ys, yaw)
        ft, dzdy_t = _table(meta, data, ys, yaw)
        n_points += len(ys)
        jumps = _jumps(branch)
        n_jumps += len(jumps)
        # distance to the nearest jump: found by this scan (to one fine step) or a jump cell of
        # the blended yaw columns
        centres = [0.5 * (ys[k] + ys[k + 1]) for k in jumps]
        centres += [y0 + dy * (c + 0.5) for c in zone]
        dist = np.min(np.abs(ys[:, None] - np.array(centres)[None, :]), axis=1) if centres \
            else np.full(len(ys), np.inf)
        half = {y0 + dy * (c + 0.5) for c in zone}
        # outside one table cell of a jump: beyond one cell from the jump point, or from the
        # edges of a zone cell (half a cell from its centre)
        far = dist > dy + (0.5 * dy if half else 0.0)
        far[[0, -1]] = False
        # the flange fields: also outside one cell of their own jump cells (flange region)
        far_flange = far.copy()
        for c in flange_zone:
            far_flange &= np.abs(ys - (y0 + dy * (c + 0.5))) > 1.5 * dy
        dzdy_d = np.full(len(ys), np.nan)
        # central difference over 2 fine steps (h = 5 um): error h^2 Z''' / 6 < 1e-5 here
        dzdy_d[1:-1] = (fd[cg.F_Z, 2:] - fd[cg.F_Z, :-2]) / (2 * h)
        z_err = np.abs(ft[cg.F_Z] - fd[cg.F_Z])
        f_err = np.abs(dzdy_t - dzdy_d) / lam
        if far.any():
            k = int(np.argmax(np.where(far, z_err, -1.0)))
            if z_err[k] > worst['z'][0]:
                worst['z'] = (float(z_err[k]), float(ys[k]))
            k = int(np.argmax(np.where(far, f_err, -1.0)))
            if f_err[k] > worst['force'][0]:
                worst['force'] = (float(f_err[k]), float(ys[k]))
            err = np.max(np.abs(ft - fd)[:, far], axis=1)
            if far_flange.any():
                err[mt.FLANGE_FIELDS] = np.max(np.abs(ft - fd)[mt.FLANGE_FIELDS][:, far_flange],
                                               axis=1)
            else:
                err[mt.FLANGE_FIELDS] = 0.0
            field_err = np.maximum(field_err, err)
        in_zone = np.zeros(len(ys), bool)
        for c in zone:
            in_zone |= (ys >= y0 + dy * c) & (ys <= y0 + dy * (c + 1))
        in_flange_zone = in_zone.copy()
        for c in flange_zone:
            in_flange_zone |= (ys >= y0 + dy * c) & (ys <= y0 + dy * (c + 1))
        signs.append((ys, fd, ft, in_zone, in_flange_zone))
    # slope signs, every field, with the resolution floor of the module docstring
    mismatches = []
    checked = 0
    for ys, fd, ft, in_zone, in_flange_zone in signs:
        mid = 0.5 * (ys[1:] + ys[:-1])
        for f in range(mt.N_MODEL_FIELDS):
            own_zone = in_flange_zone if mt.FLANGE_FIELDS[f] else in_zone
            zone_mid = own_zone[1:] | own_zone[:-1]
            dd = np.diff(fd[f])
            noise = 1e-9 * (np.ptp(fd[f]) + np.max(np.abs(fd[f])))   # solver tolerance
            sd = np.where(np.abs(dd) > noise, np.sign(dd), 0.0)
            ok = sd != 0
            ends = ys[np.where(np.diff(sd) != 0)[0] + 1]
            if len(ends):
                ok &= np.min(np.abs(mid[:, None] - ends[None, :]), axis=1) > dy
            ok &= (mid - ys[0] > dy) & (ys[-1] - mid > dy)    # run ends outside the window
            n = FINE // 2
            padded = np.concatenate([np.full(n, fd[f, 0]), fd[f], np.full(n, fd[f, -1])])
            change = np.abs(padded[2 * n + 1:] - padded[:-2 * n - 1])
            ok &= change > 2.0 * field_err[f]
            if blend:
                ok &= ~zone_mid
            bad = ok & (np.sign(np.diff(ft[f])) != sd)
            checked += int(ok.sum())
            if bad.any():
                mismatches.append((f, float(mid[bad][0])))
    return dict(worst=worst, field_err=field_err, mismatches=mismatches, checked=checked,
                n_points=n_points, n_jumps=n_jumps, lam=lam, name=name)


# yaw values: table nodes over the whole range, and mid-cell between nodes (module docstring),
# at small yaw and at the large yaws a sliding wheelset reaches
YAWS = {'S1002': (0.0, 0.00125, -0.01625, 0.040, 0.02625, -0.03625, 0.04625, 0.06625, -0.07875,
                  -0.080),
        'paper_profile': (0.0, -0.00625, 0.02625, -0.03625, 0.04625, 0.06625, 0.07875, 0.080)}


def test_table_follows_the_direct_solve_across_jumps(case, capsys):
    rng = np.random.default_rng(11)
    lines = []
    for yaw in YAWS[case[0]]:
        r = _scan(case, yaw, rng)
        (z_err, z_at), (f_err, f_at) = r['worst']['z'], r['worst']['force']
        lines.append(
            f'{r["name"]} yaw {yaw * 1e3:+5.1f} mrad: {r["n_points"]} points, {r["n_jumps"]} '
            f'jumps; worst |Z error| {z_err * 1e9:.1f} nm at y = {z_at * 1e3:.3f} mm, worst '
            f'|dZ/dy error| {100 * f_err:.2f} % of lambda_e = {r["lam"]:.4f} at '
            f'y = {f_at * 1e3:.3f} mm; worst tread contact x error '
            f'{max(r["field_err"][list(mt.SLOT_POINT[:2])]) * 1e9:.1f} nm; sign checks '
            f'{r["checked"]}, '
            f'mismatches {len(r["mismatches"])}')
        assert r['n_jumps'] > 0 or yaw == 0.080     # the scan did cross the jumps
        assert z_err < 1e-6, lines[-1]
        assert f_err < 0.02, lines[-1]
        assert not r['mismatches'], (lines[-1], r['mismatches'][:5])
    with capsys.disabled():
        print('\n' + '\n'.join(lines))


def test_centred_s1002_is_a_minimum_of_z():
    # issue 11: with the modified-Akima table dZ/dy < 0 on 0.005-0.17 mm (zero yaw), so the
    # centred S1002 wheelset sat on a local maximum of Z. The direct solve: Z even in y with its
    # minimum at 0 (test_contact_geometry.test_s1002_symmetry); the table's slope must be >= 0
    # for y > 0 and <= 0 for y < 0 across the 0.2 mm contact jump.
    params = resolve_params({'wheel_profile': 'S1002'})
    meta, data, _ = mt.build_model_table(params)
    v = np.empty(mt.N_MODEL_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    for y in np.linspace(1e-6, 1e-3, 400):
        mdl.table_interp(meta, data, y, 0.0, v, dz, dphi)
        assert dz[0] >= 0.0, y
        mdl.table_interp(meta, data, -y, 0.0, v, dz, dphi)
        assert dz[0] <= 0.0, -y


def test_jump_travel_between_yaw_columns_is_refused_beyond_two_cells(case):
    # The jump travel the blend between yaw columns stays faithful with (module docstring):
    # the default 2.5 mrad grid is within it for both shipped pairs; the former 10 mrad grid
    # (every 4th column of this one: the jump cells of a column depend on that column alone)
    # was not (S1002: 3-4 cells above 40 mrad, dZ/dy off by 8 % of lambda; 6 near 80 mrad;
    # paper_profile: 4 near 80 mrad), and build_model_table refuses such a table.
    _name, _params, _meta, _data, geometry, _lam = case
    tab = cg.ContactTable.cached(geometry)
    core = tab.jump_y[0][:, np.abs(tab.yaws) <= tab.yaw_fine + 1e-12]
    cells, _, _ = mt.jump_travel(core)
    assert 0 < cells <= mt.MAX_JUMP_TRAVEL_CELLS
    coarse, _, _ = mt.jump_travel(core[:, ::4])
    assert coarse > mt.MAX_JUMP_TRAVEL_CELLS
    # a synthetic pair of columns: a jump moving 3 cells is found, at its cell and columns; one
    # appearing far from any other is no travel
    mask = np.zeros((20, 2), bool)
    mask[5, 0] = mask[8, 1] = True
    assert mt.jump_travel(mask) == (3, 5, 0)
    mask[8, 1] = False
    mask[19, 1] = True
    assert mt.jump_travel(mask) == (0, -1, -1)
