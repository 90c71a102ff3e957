"""Creepages and creep-force kernels: linear limit, saturation, Eurosprinter curves, low speed."""
import csv
import math
from pathlib import Path

from hypothesis import example, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.optimize import brentq

from bogie_sim_ros.physics.creep import (
    DEFAULT_REFERENCE_SPEED_MIN,
    creepages,
    friction_coefficient_falling,
    kalker_she_creep_force,
    linear_creep_coefficients,
    polach_creep_force,
)
from bogie_sim_ros.physics.hertz import hertz_semi_axes
from bogie_sim_ros.physics.kalker import kalker_coefficients

DATA = Path(__file__).parent / 'data'

# A tread contact of the paper's wagon: 11 200 kg on two wheels (paper §5.1), wheel r0 =
# 0.425 m on a rail head of lateral radius 0.3 m, steel E = 210 GPa, nu = 0.3.
E, NU = 2.1e11, 0.3
G = E / (2 * (1 + NU))
Q = 11200 * 9.81 / 2
A_SEMI, B_SEMI = hertz_semi_axes(Q, 1 / (2 * 0.425), 1 / (2 * 0.3), E, NU)
C11, C22, C23, _ = kalker_coefficients(A_SEMI / B_SEMI, NU)
F11, F22, F23 = linear_creep_coefficients(A_SEMI, B_SEMI, C11, C22, C23, G)
MU = 0.3
GEOM = (A_SEMI, B_SEMI, C11, C22, C23, G)


def polach(xi_x, xi_y, xi_sp, w=0.0, mu0=MU, fall_a=1.0, fall_b=0.0, k_a=1.0, k_s=1.0, q=Q):
    return polach_creep_force(q, *GEOM, mu0, fall_a, fall_b, k_a, k_s, xi_x, xi_y, xi_sp, w)


def she(xi_x, xi_y, xi_sp, mu=MU, q=Q):
    return kalker_she_creep_force(q, *GEOM, mu, xi_x, xi_y, xi_sp)


LAWS = {'polach': polach, 'she': she}


# --- linear limit -----------------------------------------------------------------------
# At creepage 1e-6 the saturation terms are O(eps^2) ~ 1e-6 (Polach) and O(beta) ~ 1e-4
# (SHE, whose cubic starts linearly in beta); the task asks for 1 %, the laws meet 1e-3.
@pytest.mark.parametrize('law', LAWS)
def test_small_creepage_equals_kalker_linear(law):
    f = LAWS[law]
    xi = 1e-6
    fx, fy, *_ = f(xi, 0.0, 0.0)
    assert fx / -xi == pytest.approx(G * A_SEMI * B_SEMI * C11, rel=1e-3)
    assert fy == 0.0
    fx, fy, *_ = f(0.0, xi, 0.0)
    assert fy / -xi == pytest.approx(G * A_SEMI * B_SEMI * C22, rel=1e-3)
    assert fx == 0.0
    sp = 1e-6        # 1/m; spin term f23 = G (ab)^1.5 C23
    fx, fy, *_ = f(0.0, 0.0, sp)
    assert fy / -sp == pytest.approx(G * (A_SEMI * B_SEMI) ** 1.5 * C23, rel=1e-3)


@pytest.mark.parametrize('law', LAWS)
def test_secants_at_exactly_zero_are_the_linear_coefficients(law):
    fx, fy, kxx, kyy, kysp = LAWS[law](0.0, 0.0, 0.0)
    assert (fx, fy) == (0.0, 0.0)
    assert (kxx, kyy, kysp) == pytest.approx((F11, F22, F23), rel=1e-12)


def test_polach_reduction_factors_scale_initial_slope():
    # Polach 2005: F ~ (2 Q mu / pi)(k_A + k_S) eps at small eps, i.e. slope (k_A+k_S)/2 f11
    fx, *_ = polach(1e-7, 0.0, 0.0, k_a=0.6, k_s=0.2)
    assert fx / -1e-7 == pytest.approx(0.4 * F11, rel=1e-4)


# --- saturation ---------------------------------------------------------------------------
@pytest.mark.parametrize('law', LAWS)
def test_large_creepage_tends_to_mu_n(law):
    # |F| -> mu Q: Polach's arctan leaves 2/(pi k_S eps) ~ 1e-4 at xi = 1; SHE is exactly
    # saturated beyond beta = 3. 1e-3 covers both.
    for xi in (1.0, -1.0):
        fx, _fy, *_ = LAWS[law](xi, 0.0, 0.0)
        assert abs(fx) == pytest.approx(MU * Q, rel=1e-3)
        assert math.copysign(1.0, fx) == -math.copysign(1.0, xi)   # opposes the creepage


def test_falling_friction_limit():
    # at slip velocity w the force tends to mu(w) Q, mu(w) = mu0 [(1 - A) e^(-B w) + A]
    w = 5.0
    mu_w = friction_coefficient_falling(0.36, 0.38, 0.7, w)
    assert mu_w == pytest.approx(0.36 * (0.62 * math.exp(-3.5) + 0.38), rel=1e-15)
    fx, *_ = polach(0.5, 0.0, 0.0, w=w, mu0=0.36, fall_a=0.38, fall_b=0.7, k_a=0.5, k_s=0.3)
    # k_S = 0.3: arctan tail 2/(pi k_S eps) ~ 4e-4 at this creepage
    assert -fx == pytest.approx(mu_w * Q, rel=2e-3)
    assert friction_coefficient_falling(0.3, 1.0, 0.7, 12.0) == 0.3      # A = 1: constant


angles = st.floats(min_value=0.0, max_value=2 * math.pi)
mags = st.floats(min_value=0.0, max_value=2.0)


@settings(max_examples=150, deadline=None)
@given(angle=angles, mag=mags, k_s=st.floats(min_value=0.05, max_value=1.0))
def test_friction_circle_and_secant_signs(angle, mag, k_s):
    # combined longitudinal + lateral creepage stays inside mu Q (1e-12: round-off), the
    # secants are finite and non-negative and reproduce the forces exactly
    xi_x, xi_y = mag * math.cos(angle), mag * math.sin(angle)
    for fx, fy, kxx, kyy, kysp in (polach(xi_x, xi_y, 0.0, k_a=1.0, k_s=k_s),
                                   she(xi_x, xi_y, 0.0)):
        assert math.hypot(fx, fy) <= MU * Q * (1 + 1e-12)
        for k in (kxx, kyy, kysp):
            assert math.isfinite(k) and k >= 0.0
        assert fx == -kxx * xi_x
        assert fy == -kyy * xi_y - kysp * 0.0


@settings(max_examples=150, deadline=None)
@given(xi_x=st.floats(-1.0, 1.0), xi_y=st.floats(-0.5, 0.5), xi_sp=st.floats(-5.0, 5.0))
@example(xi_x=0.0, xi_y=0.0, xi_sp=2.3e-159)   # found by hypothesis: squares underflow
def test_spin_secants_finite_and_exact(xi_x, xi_y, xi_sp):
    for fx, fy, kxx, kyy, kysp in (polach(xi_x, xi_y, xi_sp), she(xi_x, xi_y, xi_sp)):
        for k in (kxx, kyy, kysp):
            assert math.isfinite(k) and k >= 0.0
        assert fx == -kxx * xi_x
        assert fy == -kyy * xi_y - kysp * xi_sp
        assert kysp <= F23 * (1 + 1e-12)      # spin secant never exceeds the linear one


@pytest.mark.parametrize('law', LAWS)
def test_sweep_through_zero_continuous_and_odd(law):
    # fx(xi) odd, continuous: neighbouring samples (step 1e-6) differ by at most the linear
    # slope times the step (the secant is the largest slope of these concave curves); the
    # secant is continuous through 0 (1e-6 relative: its variation over one step).
    f = LAWS[law]
    xs = np.linspace(-2e-3, 2e-3, 4001)
    fx = np.array([f(x, 0.5 * x, 20 * x)[0] for x in xs])
    fy = np.array([f(x, 0.5 * x, 20 * x)[1] for x in xs])
    kxx = np.array([f(x, 0.5 * x, 20 * x)[2] for x in xs])
    np.testing.assert_allclose(fx, -fx[::-1], rtol=0, atol=1e-9 * MU * Q)
    np.testing.assert_allclose(fy, -fy[::-1], rtol=0, atol=1e-9 * MU * Q)
    step = xs[1] - xs[0]
    assert np.max(np.abs(np.diff(fx))) <= F11 * step * (1 + 1e-9)
    i0 = len(xs) // 2
    assert xs[i0] == 0.0
    assert kxx[i0 + 1] == pytest.approx(kxx[i0], rel=1e-3)
    assert kxx[i0 - 1] == pytest.approx(kxx[i0], rel=1e-3)


def test_zero_or_negative_normal_load():
    for q in (0.0, -5e3):
        assert polach(0.01, 0.01, 0.1, q=q) == (0.0, 0.0, 0.0, 0.0, 0.0)
        assert she(0.01, 0.01, 0.1, q=q) == (0.0, 0.0, 0.0, 0.0, 0.0)


# --- creepages and low speed ---------------------------------------------------------------
def test_creepages_at_standstill_finite():
    # V = 0 (standstill) and omega = 0: finite creepages v_s / v_min, no NaN
    xi = creepages(0.02, -0.01, 0.0, 0.0, DEFAULT_REFERENCE_SPEED_MIN)
    assert xi == pytest.approx((0.2, -0.1, 0.0), rel=1e-15)
    assert creepages(0.0, 0.0, 0.0, 0.0, 0.1) == (0.0, 0.0, 0.0)
    # a locked wheel (omega = 0) at 25 m/s slides: xi_x = -V/v_ref ~ -1 (slip = -V)
    xi_x, _, _ = creepages(-25.0, 0.0, 0.0, 25.0, 0.1)
    assert xi_x == pytest.approx(-1.0, abs=1e-5)
    for law in LAWS.values():
        out = law(*creepages(1e-3, 0.0, 0.0, 0.0, 0.1))
        assert all(math.isfinite(v) for v in out)
        out = law(*creepages(-25.0, 0.0, 0.0, 25.0, 0.1))
        assert all(math.isfinite(v) for v in out)


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('speed', [2.0, 5.0, 25.0])
def test_regularisation_negligible_above_2_m_s(law, speed):
    # Stated bound (creep.py notes): above 2 m/s the regularised creepages differ from
    # v_s / V by < sqrt(1 + 0.05^2) - 1 = 0.125 %, and the forces by no more: checked here
    # against v_min = 1e-9 over creepages from the linear range to full sliding (the slip
    # velocity of the falling law is the physical one and not regularised).
    bound = math.sqrt(1 + (0.1 / 2.0) ** 2) - 1
    for xi_true in (1e-4, 2e-3, 1e-2, 0.1):
        v_s = xi_true * speed
        ref = LAWS[law](*creepages(v_s, 0.3 * v_s, 0.0, speed, 1e-9))
        reg = LAWS[law](*creepages(v_s, 0.3 * v_s, 0.0, speed, 0.1))
        for r, g in zip(ref[:2], reg[:2], strict=True):
            assert abs(g - r) <= bound * abs(r) + 1e-9


# --- Eurosprinter: Polach 2005 case against CONTACT / FASTSIM -------------------------------
def reference_series():
    series = {}
    with open(DATA / 'contact_tractcurv_eurosprinter.csv') as f:
        for r in csv.DictReader(f):
            series.setdefault(int(r['series']), []).append((float(r['cksi']), float(r['fx_N'])))
    return {k: np.array(v) for k, v in series.items()}


# Reduction factors fitted here (least squares to series 4, constrained k_S <= k_A <= 1);
# Polach's own values for this locomotive could not be checked from here.
EURO_KA, EURO_KS = 0.51, 0.28


def eurosprinter_curve(xi):
    g, nu, fz, speed = 82e9, 0.28, 106.7e3, 10.0       # CONTACT tractcurv.inp input
    e = 2 * g * (1 + nu)
    # A1 = 0.0008 /mm (wheel radius 625 mm) and a/b = 0.5 in CONTACT's input fix a, b via
    # Hertz; this reproduces CONTACT's pmax 640.7 MPa and approach 0.0765 mm (test_hertz).
    cy = brentq(lambda c: (lambda ab: ab[0] / ab[1] - 0.5)(hertz_semi_axes(fz, 0.8, c, e, nu)),
                0.01, 0.8, xtol=1e-14)
    a, b = hertz_semi_axes(fz, 0.8, cy, e, nu)
    c11, c22, c23, _ = kalker_coefficients(a / b, nu)
    return np.array([polach_creep_force(fz, a, b, c11, c22, c23, g, 0.36, 0.38, 0.7,
                                        EURO_KA, EURO_KS, x, 0.0, 0.0, abs(x) * speed)[0]
                     for x in xi])


def test_eurosprinter_within_fastsim_contact_spread():
    # Tolerance at each creepage of series 4: the spread between CONTACT and FASTSIM with the
    # falling friction (|s2 - s4|), but not less than the largest spread of the Coulomb pair
    # (max |s1 - s3| = 1.3 % of Fz), since the falling-friction curves cross each other.
    s = reference_series()
    fz = 106.7e3
    x4, f4 = s[4][:, 0], s[4][:, 1]

    def at(k):
        return np.interp(x4, s[k][:, 0], s[k][:, 1])

    coulomb_spread = np.max(np.abs(np.interp(s[1][:, 0], s[3][:, 0], s[3][:, 1]) - s[1][:, 1]))
    assert coulomb_spread / fz == pytest.approx(0.0127, abs=5e-4)
    tol = np.maximum(np.abs(at(2) - f4), coulomb_spread)
    mine = eurosprinter_curve(x4)
    assert np.all(np.abs(mine - f4) <= tol)
    assert np.all(mine < 0)                      # CONTACT's sign: positive creepage, Fx < 0


def test_eurosprinter_adhesion_maximum():
    # Maximum adhesion mu_max = |Fx|/Fz and its creepage. Series 4: 0.3042 at 2.2 %;
    # series 2: 0.3117 at 1.6 %. Ours must fall between them within the Coulomb spread.
    xi = np.linspace(1e-4, 0.25, 2500)
    f = eurosprinter_curve(xi)
    i = np.argmin(f)
    adhesion, at = -f[i] / 106.7e3, xi[i]
    assert 0.3042 - 0.0127 <= adhesion <= 0.3117 + 0.0127
    assert 0.016 - 0.004 <= at <= 0.022 + 0.004
    # regression pins (no reference: our values when the test was written; the reference
    # bounds are the two asserts above)
    assert adhesion == pytest.approx(0.3010, abs=5e-4)
    assert at == pytest.approx(0.022, abs=1e-3)


def test_jit_and_python_paths_agree():
    py = getattr(polach_creep_force, 'py_func', None)
    if py is None:
        pytest.skip('numba disabled: only the Python path exists')
    args = (Q, *GEOM, 0.36, 0.38, 0.7, 0.5, 0.3, 0.004, -0.002, 0.3, 0.12)
    assert polach_creep_force(*args) == pytest.approx(py(*args), rel=1e-12)
    args = (Q, *GEOM, 0.3, 0.004, -0.002, 0.3)
    assert kalker_she_creep_force(*args) == pytest.approx(
        kalker_she_creep_force.py_func(*args), rel=1e-12)
