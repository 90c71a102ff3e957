"""Kalker's creep coefficients: table nodes, interpolation in a/b and nu, out-of-range rules."""
import csv
import math
from pathlib import Path

from hypothesis import example, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from bogie_sim_ros.physics import kalker_coefficients
from bogie_sim_ros.physics.kalker import kalker_table


def shared_rows():
    """Kalker 1990, App. E, Table E.3, as copied in shared/rail-refdata.

    Read directly here, independently of the package's loader.
    """
    path = Path(__file__).resolve().parents[2] / 'shared' / 'rail-refdata' / (
        'kalker_creep_coefficients.csv')
    if not path.exists():       # the package's own copy (same file) when shared/ is absent
        path = Path(__file__).resolve().parents[1] / 'bogie_sim_ros' / 'physics' / 'data' / (
            'kalker_creep_coefficients.csv')
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize('row', shared_rows(), ids=lambda r: r['a_over_b'])
@pytest.mark.parametrize('nu, tag', [(0.0, 'nu0'), (0.25, 'nu025'), (0.5, 'nu05')])
def test_reproduces_table_nodes(row, nu, tag):
    # interpolation is exact at the nodes (PCHIP in a/b, Lagrange in nu): round-off only
    c11, c22, c23, c33 = kalker_coefficients(float(row['a_over_b']), nu)
    assert c11 == pytest.approx(float(row[f'C11_{tag}']), rel=1e-9)
    assert c22 == pytest.approx(float(row[f'C22_{tag}']), rel=1e-9)
    assert c23 == pytest.approx(float(row[f'C23_{tag}']), rel=1e-9)
    assert math.isnan(c33)          # not tabulated: documented as nan


def test_circular_contact_values():
    # a = b, nu = 0.25: C11 = 4.12, C22 = 3.67, C23 = 1.47 (Kalker 1990, Table E.3)
    c11, c22, c23, _ = kalker_coefficients(1.0, 0.25)
    assert (c11, c22, c23) == pytest.approx((4.12, 3.67, 1.47), rel=1e-12)


@settings(max_examples=80, deadline=None)
@given(aob=st.floats(min_value=0.1, max_value=10.0), nu=st.floats(min_value=0.0, max_value=0.5))
@example(aob=0.1875, nu=0.4375)   # C11: the nu = 0.5 column falls here, the others rise
@example(aob=0.139, nu=0.42)      # C11: the largest excursion on a dense grid
def test_between_nodes_bounded_by_neighbours(aob, nu):
    # Each nu column is interpolated by PCHIP in log(a/b), which stays between the column's two
    # neighbouring nodes (Fritsch-Carlson: monotone on every interval). The columns are then
    # combined by the quadratic Lagrange weights w_j(nu), one of them negative between the
    # nodes, so the value lies in sum_j w_j [lo_j, hi_j] (interval arithmetic) and need not lie
    # between the two neighbours at the same nu: where the columns run opposite ways it dips
    # below both (C11 at a/b 0.1-0.2, nu 0.4375: 4.3863 against 4.3956 and 4.3881). 1e-9
    # absorbs round-off.
    nodes, _ = kalker_table()
    i = int(np.clip(np.searchsorted(nodes, aob), 1, len(nodes) - 1))
    columns = (0.0, 0.25, 0.5)
    weights = [np.prod([(nu - c) / (cj - c) for c in columns if c != cj]) for cj in columns]
    val = kalker_coefficients(aob, nu)
    for k in range(3):
        low = high = 0.0
        for w, cj in zip(weights, columns, strict=True):
            a, b = sorted((kalker_coefficients(nodes[i - 1], cj)[k],
                           kalker_coefficients(nodes[i], cj)[k]))
            low += w * (a if w >= 0.0 else b)
            high += w * (b if w >= 0.0 else a)
        assert low - 1e-9 <= val[k] <= high + 1e-9
        # Beyond the two neighbours at this nu by the order of the table's own rounding: its
        # values are printed to +-0.005 (0.11 % of 4.39). The bound is set from a dense grid
        # (3001 a/b x 101 nu): the largest excursion is C11's, 0.0052 or 0.122 %, at a/b 0.139,
        # nu 0.42 (calibrated: 0.2 % leaves margin for points between the grid's).
        lo, hi = sorted((kalker_coefficients(nodes[i - 1], nu)[k],
                         kalker_coefficients(nodes[i], nu)[k]))
        assert lo * (1 - 2e-3) <= val[k] <= hi * (1 + 2e-3)


def test_poisson_interpolation_quadratic():
    # exact quadratic through the three columns: at nu = 0.125 the Lagrange weights are
    # (3/8, 3/4, -1/8); a/b = 1 column: C11 = 3.40, 4.12, 5.20.
    c11 = kalker_coefficients(1.0, 0.125)[0]
    assert c11 == pytest.approx(3 / 8 * 3.40 + 3 / 4 * 4.12 - 1 / 8 * 5.20, rel=1e-12)
    # clamped outside [0, 0.5]
    assert kalker_coefficients(1.0, 0.6)[:3] == kalker_coefficients(1.0, 0.5)[:3]


def test_out_of_range_rules():
    # a/b < 0.1: C11, C22 held (their thin-strip limits are close), C23 ~ sqrt(a/b)
    c_lo = kalker_coefficients(0.025, 0.25)
    c_n = kalker_coefficients(0.1, 0.25)
    assert c_lo[0] == c_n[0] and c_lo[1] == c_n[1]
    assert c_lo[2] == pytest.approx(c_n[2] * 0.5, rel=1e-12)
    # a/b > 10: power law through the nodes 5 and 10 (C11 at nu = 0.25: 7.78 -> 11.7)
    c_hi = kalker_coefficients(20.0, 0.25)
    assert c_hi[0] == pytest.approx(11.7 * (11.7 / 7.78), rel=1e-9)
    # continuity at both ends (1e-9: round-off of the log/exp path)
    assert kalker_coefficients(10.0 * (1 + 1e-12), 0.3)[0] == pytest.approx(
        kalker_coefficients(10.0, 0.3)[0], rel=1e-9)
    with pytest.raises(ValueError):
        kalker_coefficients(0.0, 0.3)


def test_vectorised_equals_scalar():
    aob = np.array([0.05, 0.37, 1.0, 2.2, 7.0, 15.0])
    vec = kalker_coefficients(aob, 0.3)
    for i, x in enumerate(aob):
        sc = kalker_coefficients(float(x), 0.3)
        for k in range(3):
            assert vec[k][i] == pytest.approx(sc[k], rel=1e-14)
    assert np.all(np.isnan(vec[3]))


def test_package_copy_matches_shared_reference():
    # the package ships its own copy of the table; it must equal the shared reference file
    pkg = Path(__file__).resolve().parents[1] / 'bogie_sim_ros' / 'physics' / 'data' / (
        'kalker_creep_coefficients.csv')
    shared = Path(__file__).resolve().parents[2] / 'shared' / 'rail-refdata' / pkg.name
    if not shared.exists():
        pytest.skip('shared/rail-refdata not present')
    assert pkg.read_text() == shared.read_text()
