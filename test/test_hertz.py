"""Hertz contact: closed forms, a published coefficient table, CONTACT's Eurosprinter case."""
import math

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest
from scipy.optimize import brentq

from bogie_sim_ros.physics.hertz import (
    contact_modulus,
    hertz_coefficients,
    hertz_force_and_slope,
    hertz_force_from_stiffness,
    hertz_max_pressure,
    hertz_normal_force,
    hertz_penetration,
    hertz_semi_axes,
    hertz_stiffness,
    semi_axes_from_coefficients,
)

E, NU = 2.1e11, 0.3


def test_sphere_closed_form():
    # Sphere (R = 0.5 m) on a plane, same steel: a^3 = 3 N R / (4 E*), delta = a^2 / R,
    # N = (4/3) E* sqrt(R) delta^1.5 (Johnson, Contact Mechanics, 1985, Eqs. 4.22-4.23).
    # The exact solve reduces to these analytically, so only round-off is tolerated.
    r, n = 0.5, 1e5
    estar = contact_modulus(E, NU)
    a, b = hertz_semi_axes(n, 1 / (2 * r), 1 / (2 * r), E, NU)
    a_ref = (3 * n * r / (4 * estar)) ** (1 / 3)
    assert a == pytest.approx(a_ref, rel=1e-12)
    assert b == pytest.approx(a_ref, rel=1e-12)
    assert hertz_stiffness(1 / (2 * r), 1 / (2 * r), E, NU) == pytest.approx(
        4 / 3 * estar * math.sqrt(r), rel=1e-12)
    assert hertz_penetration(n, 1 / (2 * r), 1 / (2 * r), E, NU) == pytest.approx(
        a_ref ** 2 / r, rel=1e-12)


# Hertz coefficients m, n against theta, cos(theta) = (B - A)/(A + B), for
# a = m [3 pi N (k1 + k2) / (4 (A + B))]^(1/3), k = (1 - nu^2)/(pi E): the classic table of
# Timoshenko & Goodier, Theory of Elasticity (3rd ed. 1970, §140), also in railway texts.
# The table is printed to 3-4 digits and was itself computed by quadrature, so 1 % is the
# agreement the task asks for (the values below agree to 0.3 %).
TIMOSHENKO_MN = [
    (30, 2.731, 0.493), (35, 2.397, 0.530), (40, 2.136, 0.567), (45, 1.926, 0.604),
    (50, 1.754, 0.641), (55, 1.611, 0.678), (60, 1.486, 0.717), (65, 1.378, 0.759),
    (70, 1.284, 0.802), (75, 1.202, 0.846), (80, 1.128, 0.893), (85, 1.061, 0.944),
    (90, 1.000, 1.000),
]


@pytest.mark.parametrize('theta, m_ref, n_ref', TIMOSHENKO_MN)
def test_hertz_m_n_table(theta, m_ref, n_ref):
    c = math.cos(math.radians(theta))
    curv_a, curv_b = 1.0, (1 + c) / (1 - c)      # A <= B: the major axis a lies along x
    n = 1e5
    a, b = hertz_semi_axes(n, curv_a, curv_b, E, NU)
    ref = (3 * n / (4 * contact_modulus(E, NU) * (curv_a + curv_b))) ** (1 / 3)
    assert a / ref == pytest.approx(m_ref, rel=0.01)
    assert b / ref == pytest.approx(n_ref, rel=0.01)


def eurosprinter_contact():
    """Semi-axes of the Eurosprinter case (Polach 2005; CONTACT example tractcurv.inp).

    CONTACT's input gives the rolling-direction Hertz coefficient A1 = 0.0008 /mm = 1/(2 R) for
    the 625 mm wheel, a/b = 0.5, G = 82 GPa, nu = 0.28, Fz = 106.7 kN; B follows from a/b.
    """
    g, nu, fz = 82e9, 0.28, 106.7e3
    e = 2 * g * (1 + nu)
    curv_x = 0.8
    curv_y = brentq(lambda cy: (lambda ab: ab[0] / ab[1] - 0.5)(
        hertz_semi_axes(fz, curv_x, cy, e, nu)), 0.01, 0.8, xtol=1e-14)
    a, b = hertz_semi_axes(fz, curv_x, curv_y, e, nu)
    return a, b, curv_x, curv_y, e, nu, fz


def test_eurosprinter_pressure_and_approach():
    # CONTACT (test/data/contact_tractcurv_eurosprinter.csv, series 1): pmax = 640.7 MPa,
    # approach 0.07651 mm. CONTACT discretises the ellipse on a 48 x 44 grid, which costs it
    # a few 0.1 % in the peak pressure; 0.5 % on pmax and 0.1 % on the (integral) approach.
    a, b, cx, cy, e, nu, fz = eurosprinter_contact()
    assert hertz_max_pressure(fz, a, b) == pytest.approx(640.7e6, rel=5e-3)
    assert hertz_penetration(fz, cx, cy, e, nu) == pytest.approx(0.07651e-3, rel=1e-3)
    # regression pins of the derived semi-axes (the reference checks are pmax and approach)
    assert a == pytest.approx(6.304e-3, rel=1e-3)
    assert b == pytest.approx(12.61e-3, rel=1e-3)


def test_kernels_match_python_path():
    ca, cb = hertz_coefficients(0.9, 3.0)
    k = hertz_stiffness(0.9, 3.0)
    a, b = semi_axes_from_coefficients(8e4, ca, cb)
    assert (a, b) == pytest.approx(hertz_semi_axes(8e4, 0.9, 3.0), rel=1e-14)
    delta = hertz_penetration(8e4, 0.9, 3.0)
    assert hertz_force_from_stiffness(delta, k) == pytest.approx(8e4, rel=1e-12)
    assert hertz_normal_force(delta, 0.9, 3.0) == pytest.approx(8e4, rel=1e-12)
    assert hertz_force_from_stiffness(-1e-6, k) == 0.0
    _force, slope = hertz_force_and_slope(delta, k)
    h = 1e-9 * delta            # central difference, truncation ~ (h/delta)^2
    numeric = (hertz_force_from_stiffness(delta + h, k)
               - hertz_force_from_stiffness(delta - h, k)) / (2 * h)
    assert slope == pytest.approx(numeric, rel=1e-5)
    assert semi_axes_from_coefficients(0.0, ca, cb) == (0.0, 0.0)


def test_rejects_concave():
    with pytest.raises(ValueError):
        hertz_semi_axes(1e4, 1.0, -0.5)


curv = st.floats(min_value=0.05, max_value=200.0)


@settings(max_examples=60, deadline=None)
@given(cx=curv, cy=curv, n=st.floats(min_value=1e2, max_value=3e5))
def test_properties(cx, cy, n):
    # swapping the curvatures swaps the axes; a >= b exactly when A <= B; the force law
    # round-trips; a, b scale as N^(1/3). Round-off of the root solve bounds the tolerance.
    a, b = hertz_semi_axes(n, cx, cy)
    b2, a2 = hertz_semi_axes(n, cy, cx)
    assert a == pytest.approx(a2, rel=1e-9) and b == pytest.approx(b2, rel=1e-9)
    if cx < cy:
        assert a >= b * (1 - 1e-12)     # longer axis along the flatter direction
    elif cx > cy:
        assert a <= b * (1 + 1e-12)
    a8, b8 = hertz_semi_axes(8 * n, cx, cy)
    assert a8 == pytest.approx(2 * a, rel=1e-9) and b8 == pytest.approx(2 * b, rel=1e-9)
    delta = hertz_penetration(n, cx, cy)
    assert hertz_normal_force(delta, cx, cy) == pytest.approx(n, rel=1e-9)
