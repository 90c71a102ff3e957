"""Contact geometry (paper Eq. 7-8) against analytic cones and the CONTACT benchmark A-2.2.

Reference: test/data/contact_mbench_a22_results.csv / mbench_delta_r_derived.csv (Manchester
benchmark case A-2.2 computed with CONTACT, r0 = 460 mm, gauge 1435, flange back 1360, UIC60 1:40,
yaw = 2.4 mrad per mm of lateral displacement). CONTACT's y points right: its case (y, yaw) is our
(y, yaw) with left and right swapped (mirror of a proper rotation of the frame), and its wheel
coordinate ycp_w is our S (right wheel) / -S (left wheel).
"""
import argparse
import csv
import math
import os
import time

import numpy as np
import pytest

from bogie_sim_ros.cli.contact import add_contact_arguments, run_contact
from bogie_sim_ros.physics import contact_geometry as cg
from bogie_sim_ros.physics.errors import ConfigError

DATA = os.path.join(os.path.dirname(__file__), 'data')


def _read(name):
    with open(os.path.join(DATA, name)) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope='module')
def s1002():
    return cg.make_geometry('S1002', 'UIC60', 0.025, wheel_radius=0.460)


@pytest.fixture(scope='module')
def cone():
    return cg.make_geometry('conical', 'UIC60', 0.025, conicity=0.05)


@pytest.fixture(scope='module')
def ref():
    rows = _read('contact_mbench_a22_results.csv')
    out = {}
    for r in rows:
        out.setdefault(float(r['y_ws_mm']), {})[r['side']] = r
    return out


def test_conical_tread(cone):
    lam = 0.05
    for y in (0.5e-3, 1e-3, 2e-3, 4e-3, 6e-3):
        s = cone.solve(y, 0.0)
        ratio = s.rolling_radius_difference / (2 * lam * y)
        # Delta r = 2 lambda y to first order. The exact rigid geometry adds the lateral shift of
        # the wheel bottoms by the roll, r0 * phi, and the travel of the contact over the R300
        # crown, R_c * d(slope) = R_c * phi, with phi = Delta r / (2 b), b = 0.75 m:
        # factor 1 + (r0 + R_c) lambda / b = 1 + (0.425 + 0.300) * 0.05 / 0.75 = 1.048.
        # Brief: within 2 % of 2 lambda y -- it is 5 % off for this reason, so the 2 % check is
        # made against the corrected first-order value (and 6 % against the plain one).
        assert abs(ratio - 1.0483) < 0.02 * 1.0483
        assert abs(ratio - 1.0) < 0.06
        # contact angle = atan(lambda) on both wheels; 1 mrad covers the roll (<= 0.4 mrad)
        assert np.allclose(s.contact_angle, math.atan(lam), atol=1e-3)
        assert s.in_tread_region


def test_s1002_symmetry(s1002):
    s0 = s1002.solve(0.0, 0.0)
    assert abs(s0.rolling_radius_difference) < 1e-9    # 1 nm: NR tolerance 1e-11 m
    assert abs(s0.vertical_displacement) < 1e-9 and abs(s0.roll) < 1e-9
    for y in (0.3e-3, 2e-3, 5.5e-3, 8e-3):
        a, b = s1002.solve(y), s1002.solve(-y)
        # odd Delta r, even Z, odd roll: the track and the wheelset are mirror-symmetric
        assert abs(a.rolling_radius_difference + b.rolling_radius_difference) < 1e-8
        assert abs(a.vertical_displacement - b.vertical_displacement) < 1e-8
        assert abs(a.roll + b.roll) < 1e-8
        assert a.rolling_radius_difference > 0


def _ours(s1002, y_mm):
    return s1002.solve(y_mm * 1e-3, 2.4e-3 * y_mm)


def test_against_contact_reference(s1002, ref, capsys):
    # Away from the jumps (reference jumps between 0 and 0.5 mm and between 4.5 and 5 mm on the
    # flange-side wheel, flange from 6.5 mm): positions within 1 mm, radii within 0.1 mm
    # (brief). CONTACT reports the centre of an elastic patch (approach ~0.06-0.1 mm), the rigid
    # point differs from it by a few 0.01 mm in radius.
    lines = []
    for y_mm in (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.5, 6.0):
        s = _ours(s1002, y_mm)
        for k, cside in ((0, 'right'), (1, 'left')):
            r = ref[y_mm][cside]
            r_ref = 460.0 + float(r['zcp_w'])
            S_ref = float(r['ycp_w']) * (1 if cside == 'right' else -1)
            ytr_ref = float(r['ycp_tr'])   # mirror of the rotated frame: same sign, sides swapped
            ytr = (y_mm * 1e-3 + s.contact_point[k, 1]) * 1e3
            lines.append(f'y={y_mm:4.1f} side {k}: r {s.rolling_radius[k] * 1e3:9.4f} ref '
                         f'{r_ref:9.4f}  S {s.wheel_s[k] * 1e3:7.2f} ref {S_ref:7.2f}  '
                         f'y_track {ytr:8.2f} ref {ytr_ref:8.2f}')
            assert abs(s.rolling_radius[k] * 1e3 - r_ref) < 0.1
            assert abs(s.wheel_s[k] * 1e3 - S_ref) < 1.0
            assert abs(ytr - ytr_ref) < 1.0
            # contact angle: CONTACT's deltcp is signed in its frame; magnitude within 10 mrad
            # (0.1 mm of contact position on the 1:40 tread changes the angle by ~1 mrad)
            assert abs(s.contact_angle[k] - abs(float(r['deltcp_tr_rad']))) < 0.01
    with capsys.disabled():
        print('\n' + '\n'.join(lines))


def _jump(s1002, lo, hi, side=0):
    """Bisect the lateral displacement (mm) where the contact on ``side`` jumps by > 2 mm."""
    S_lo = _ours(s1002, lo).wheel_s[side]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if abs(_ours(s1002, mid).wheel_s[side] - S_lo) > 2e-3:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def test_jumps_and_flange(s1002, capsys):
    j1 = _jump(s1002, 0.0, 1.0)
    j2 = _jump(s1002, 4.0, 5.5)
    # reference: jumped between 0 and 0.5 mm and between 4.5 and 5.0 mm -> ours within 0.5 mm of
    # those intervals (brief)
    assert -0.5 < j1 < 1.0
    assert 4.0 < j2 < 5.5
    # flange contact: CONTACT has none at 6.0 mm and flange contact at 6.5 mm. Ours: the flange
    # (second, elastic) region's gap closes in between.
    g60 = _ours(s1002, 6.0).flange_gap[0]
    g65 = _ours(s1002, 6.5).flange_gap[0]
    assert g60 > 0 > g65
    lo, hi = 6.0, 6.5
    for _ in range(25):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ours(s1002, mid).flange_gap[0] > 0 else (lo, mid)
    with capsys.disabled():
        print(f'\njumps at y = {j1:.3f} mm and {j2:.3f} mm; flange gap closes at {lo:.3f} mm '
              f'(yaw 2.4 mrad/mm)')


def test_equivalent_conicity(s1002, capsys):
    lam = s1002.equivalent_conicity(0.003)
    # the same EN 15302 harmonic linearisation applied to the reference Delta r (with yaw,
    # 0.5 mm steps, linear interpolation, extended as an odd function)
    rows = _read('mbench_delta_r_derived.csv')
    yr = np.array([float(r['y_ws_mm']) for r in rows]) * 1e-3
    dr = np.array([float(r['delta_r_right_minus_left_mm']) for r in rows]) * 1e-3

    def ref_dr(y):
        return np.sign(y) * np.interp(np.abs(y), yr, dr)

    lam_ref = cg.equivalent_conicity(ref_dr, 0.003)
    with capsys.disabled():
        print(f'\nequivalent conicity S1002/UIC60 1:40, 1435/1360, 3 mm: {lam:.4f} '
              f'(reference Delta r gives {lam_ref:.4f})')
    # the reference is sampled every 0.5 mm across the 0.25 mm jump and includes yaw: 15 %
    assert abs(lam - lam_ref) < 0.15 * lam_ref
    # the cone: lambda_e = 0.05 * 1.05 (see test_conical_tread), no flange within 3 mm
    g = cg.make_geometry('conical', conicity=0.05)
    assert abs(g.equivalent_conicity(0.003) - 0.0525) < 0.001


@pytest.fixture(scope='module')
def table(s1002, tmp_path_factory):
    d = tmp_path_factory.mktemp('cache')
    t0 = time.perf_counter()
    tab = cg.ContactTable.cached(s1002, y_max=0.008, n_y=161, yaw_max=0.010, n_yaw=5,
                                cache_dir=str(d))
    t_build = time.perf_counter() - t0
    tab2 = cg.ContactTable.cached(s1002, y_max=0.008, n_y=161, yaw_max=0.010, n_yaw=5,
                                 cache_dir=str(d))
    assert tab2.build_time == 0.0 and np.array_equal(tab2.data, tab.data)   # from the cache
    tab.t_build = t_build
    return tab


def test_table_against_direct(s1002, table, capsys):
    v = np.empty(cg.N_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    rng = np.random.default_rng(1)
    # tread points away from the jumps (|y| in 1 ... 4 mm) and inside the yaw range
    ys = rng.uniform(1e-3, 4e-3, 30) * rng.choice([-1, 1], 30)
    ps = rng.uniform(-0.009, 0.009, 30)
    worst_r = worst_a = 0.0
    for y, p in zip(ys, ps, strict=True):
        assert table.lookup(y, p, v, dz, dphi) == 0
        s = s1002.solve(y, p)
        for k in range(2):
            b = k * cg.N_SIDE_FIELDS
            worst_r = max(worst_r, abs(v[b + cg.F_TREAD_RADIUS] - s.rolling_radius[k]))
            worst_a = max(worst_a, abs(v[b + cg.F_TREAD_ANGLE] - s.contact_angle[k]))
        # Z derivative against a central difference of the direct solve (h = 0.05 mm); the table
        # slope is exact for the cubic, 2 % covers the O(h^2) difference error
        h = 5e-5
        dzy = (s1002.solve(y + h, p).vertical_displacement
               - s1002.solve(y - h, p).vertical_displacement) / (2 * h)
        assert abs(dz[0] - dzy) < 0.02 * abs(dzy) + 1e-5
    # brief: rolling radius within 1 um and contact angle within 1 mrad on the tread
    assert worst_r < 1e-6
    assert worst_a < 1e-3
    # outside the grid: clamped, flagged
    assert table.lookup(0.02, 0.0, v, dz, dphi) == 1
    # timing: direct solve and jitted look-up
    n = 20
    t0 = time.perf_counter()
    for i in range(n):
        s1002.solve_raw(0.002 + 1e-5 * i, 0.001)
    t_solve = (time.perf_counter() - t0) / n
    t_look = _time_kernel(table)
    with capsys.disabled():
        print(f'\ntable vs direct: max |dr| {worst_r * 1e6:.3f} um, max |d angle| '
              f'{worst_a * 1e3:.3f} mrad; direct solve {t_solve * 1e6:.0f} us; jitted look-up '
              f'{t_look * 1e6:.3f} us; build {table.t_build:.2f} s for {table.n_y}x'
              f'{table.n_yaw} nodes')


def _time_kernel(tab):
    from bogie_sim_ros.physics._jit import njit

    @njit
    def loop(n, y0, dy, ny, p0, dp, npsi, data, v, dz, dphi):
        acc = 0.0
        for i in range(n):
            cg.table_lookup_kernel(-0.004 + 1e-6 * (i % 8000), 0.001, y0, dy, ny, p0, dp, npsi,
                                  data, v, dz, dphi)
            acc += v[0]
        return acc

    v = np.empty(cg.N_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    args = (tab.y0, tab.dy, tab.n_y, tab.yaw0, tab.dyaw, tab.n_yaw, tab.data, v, dz, dphi)
    loop(10, *args)
    n = 100000
    t0 = time.perf_counter()
    loop(n, *args)
    return (time.perf_counter() - t0) / n


def test_bad_profile_file(tmp_path):
    p = tmp_path / 'worn_wheel.csv'
    p.write_text('0,1\n1,nan\n')
    with pytest.raises(ConfigError, match=r'worn_wheel\.csv'):
        cg.make_geometry(str(p))
    with pytest.raises(ConfigError, match='wheel_profile'):
        cg.make_geometry('S1003')


def test_cli(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_contact_arguments(parser)
    out = tmp_path / 'c.csv'
    args = parser.parse_args(['--wheel', 'conical', '--step', '0.0005', '--y-max', '0.004',
                              '--csv', str(out)])
    assert run_contact(args) == 0
    assert 'equivalent conicity:' in capsys.readouterr().out
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ['lateral_displacement', 'left_rolling_radius',
                             'right_rolling_radius', 'rolling_radius_difference',
                             'left_contact_angle', 'right_contact_angle', 'roll_angle']
    assert len(rows) == 17
    bad = parser.parse_args(['--wheel', str(tmp_path / 'missing.prw')])
    with pytest.raises(ConfigError, match=r'missing\.prw'):
        run_contact(bad)


def test_table_keeps_the_sign_of_dz_across_the_centre_jump(table, s1002):
    # Issue 11: the modified-Akima table had dZ/dy < 0 on 0.005-0.17 mm (S1002/UIC60 1:40,
    # zero yaw): the centred wheelset sat on a local maximum of Z. The direct solve's Z is even
    # with its minimum at y = 0 and rises monotonically through the contact jump near 0.2 mm
    # (this fixture: r0 = 460 mm). The table's slope keeps that sign on a 5 um scan through
    # the jump, and matches the direct solve's central difference (h = 5 um) within 2 % of
    # the equivalent conicity outside the jump's cell and its neighbours.
    lam = 0.185     # S1002/UIC60 1:40 equivalent conicity at 3 mm (test_model_table), 3 sf
    v = np.empty(cg.N_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    ys = np.arange(1, 120) * 5e-6
    zs = np.array([s1002.solve(y).vertical_displacement for y in ys])
    jump = [y for y, a, b in zip(ys[1:], s1002.sweep(ys[:-1]), s1002.sweep(ys[1:]), strict=True)
            if abs(a.wheel_s[0] - b.wheel_s[0]) > 2e-3]
    assert len(jump) == 1
    for k, y in enumerate(ys):
        table.lookup(y, 0.0, v, dz, dphi)
        assert dz[0] >= 0.0, y
        table.lookup(-y, 0.0, v, dz, dphi)
        assert dz[0] <= 0.0, -y
        if 0 < k < len(ys) - 1 and abs(y - jump[0]) > 2 * table.dy:
            table.lookup(y, 0.0, v, dz, dphi)
            assert abs(dz[0] - (zs[k + 1] - zs[k - 1]) / 1e-5) < 0.02 * lam, y


def test_table_refuses_jumps_closer_than_the_grid(s1002):
    # On a 1 mm grid the contact jumps of S1002/UIC60 1:40 near the centre (at +-0.25 mm,
    # test_jumps_and_flange, and the fast travel of the contact beside them, > 2 mm per cell)
    # fall in neighbouring cells: the tread branch between them is narrower than a cell, no
    # interpolation of the nodes can follow it. Refused, naming both profiles and where.
    with pytest.raises(ConfigError, match=r"'S1002' on rail 'UIC60 1:40': two contact jumps "
                                          r"at y = -?\d\.\d\d \.\.\. -?\d\.\d\d mm"):
        cg.ContactTable.build(s1002, y_max=0.004, n_y=9, yaw_max=0.001, n_yaw=2)
