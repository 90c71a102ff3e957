"""Hertz normal contact between wheel and rail: semi-axes, approach and the force law.

Two non-conforming elastic bodies of the same material (Young's modulus E, Poisson's ratio nu)
touch with the relative surface ``z = A x^2 + B y^2``, where x is the rolling direction and y
lateral. With the principal radii of wheel and rail,

    A = curvature_x = (1/R_wheel_x + 1/R_rail_x) / 2,
    B = curvature_y = (1/R_wheel_y + 1/R_rail_y) / 2          (1/m, convex positive),

the contact area is an ellipse with semi-axes a (along x) and b (along y). Exactly (Johnson,
*Contact Mechanics*, Cambridge 1985, §4.2, Eq. 4.39 ff.), with the major semi-axis ``a_M``
lying along the direction of the smaller curvature ``A_min``, the minor one ``b_m = q a_M``,
eccentricity ``e^2 = m = 1 - q^2`` and the complete elliptic integrals K(e), E(e):

    B_max / A_min = ((a_M/b_m)^2 E - K) / (K - E)                     (fixes q),
    A_min = 3 N (K - E) / (2 pi E* e^2 a_M^3)                           (fixes a_M),
    delta = 3 N K / (2 pi E* a_M)                                       (approach),
    p0    = 3 N / (2 pi a b)                                            (peak pressure),

with the contact modulus ``E* = E / (2 (1 - nu^2))`` (two bodies of the same steel). In the
circular limit (A = B = 1/(2R)) these reduce to ``a^3 = 3 N R / (4 E*)`` and ``delta = a^2/R``.

Since a, b grow as ``N^(1/3)`` and ``N = K_H delta^(3/2)`` for fixed curvatures, the solve
for the eccentricity is done once per contact-table node (:func:`hertz_coefficients`,
:func:`hertz_stiffness`, plain Python/scipy); the per-step kernels
(:func:`semi_axes_from_coefficients`, :func:`hertz_force_from_stiffness`,
:func:`hertz_force_and_slope`) are numba-compiled and take those precomputed coefficients.
"""
import math

from ._jit import njit
from .constants import POISSON, YOUNG_MODULUS

__all__ = [
    'contact_modulus',
    'hertz_coefficients',
    'hertz_constants',
    'hertz_force_and_slope',
    'hertz_force_from_stiffness',
    'hertz_max_pressure',
    'hertz_normal_force',
    'hertz_penetration',
    'hertz_semi_axes',
    'hertz_stiffness',
    'semi_axes_from_coefficients',
]

# Below this eccentricity m = e^2 the differences K - E and E/(1-m) - K lose digits to
# cancellation; there the Maclaurin series below (truncation error ~ m^4 < 1e-12) is used.
_SERIES_M = 1e-3
# a/b beyond 1e6 would mean a line contact: no Hertz solution is attempted there.
_Q_MIN = 1e-6


def contact_modulus(young_modulus=YOUNG_MODULUS, poisson=POISSON):
    """Contact modulus E* of two bodies of the same material.

    ``1/E* = (1 - nu^2)/E + (1 - nu^2)/E = 2 (1 - nu^2) / E`` (Johnson 1985, Eq. 4.23).

    Parameters
    ----------
    young_modulus : float
        E in Pa.
    poisson : float
        nu, in [0, 0.5).

    Returns
    -------
    float
        E* in Pa.
    """
    return young_modulus / (2.0 * (1.0 - poisson * poisson))


_SPECIAL = []


def _special():
    """scipy.special's (ellipkm1, ellipe), imported on first use (table building, not the step).

    Held here: an import statement in :func:`_elliptic_terms`, run at every residual of every
    table node, cost more than the integrals.
    """
    if not _SPECIAL:
        from scipy.special import ellipe, ellipkm1
        _SPECIAL.extend((ellipkm1, ellipe))
    return _SPECIAL


def _elliptic_terms(q):
    """Return K(m), D1 = (K - E)/m and D2 = (E/(1-m) - K)/m for m = 1 - q^2.

    ``q = b_m / a_M`` in (0, 1]. K is evaluated through ``ellipkm1(p)`` with ``p = q^2 = 1 - m``
    so that very elongated ellipses (m -> 1) keep their precision; near the circle the series
    (Abramowitz & Stegun 17.3.11-12) avoid the 0/0 of the differences.
    """
    p = q * q
    m = (1.0 - q) * (1.0 + q)          # 1 - q^2 without cancellation near q = 1
    if m < _SERIES_M:
        half_pi = 0.5 * math.pi
        k = half_pi * (1.0 + m / 4.0 + 9.0 * m * m / 64.0 + 25.0 * m ** 3 / 256.0)
        d1 = half_pi * (0.5 + 3.0 * m / 16.0 + 15.0 * m * m / 128.0 + 175.0 * m ** 3 / 2048.0)
        d2 = half_pi * (0.5 + 9.0 * m / 16.0 + 75.0 * m * m / 128.0 + 1225.0 * m ** 3 / 2048.0)
        return k, d1, d2
    ellipkm1, ellipe = _special()
    k = float(ellipkm1(p))
    e = float(ellipe(m))
    return k, (k - e) / m, (e / p - k) / m


def _check_curvatures(curvature_x, curvature_y):
    for name, c in (('curvature_x', curvature_x), ('curvature_y', curvature_y)):
        if not (math.isfinite(c) and c > 0.0):
            raise ValueError(f'Hertz contact needs {name} > 0 (convex relative surface), '
                             f'got {c!r} 1/m')


def _solve(curvature_x, curvature_y, young_modulus, poisson):
    """Load-independent Hertz solution: (ca, cb, stiffness K_H)."""
    _check_curvatures(curvature_x, curvature_y)
    estar = contact_modulus(young_modulus, poisson)
    a_min, b_max = min(curvature_x, curvature_y), max(curvature_x, curvature_y)
    ratio = b_max / a_min
    if ratio - 1.0 <= 1e-14:
        q = 1.0
    else:
        def residual(log_q):
            _, d1, d2 = _elliptic_terms(math.exp(log_q))
            return d2 / d1 - ratio

        lo = math.log(_Q_MIN)
        if residual(lo) <= 0.0:
            raise ValueError(f'Hertz contact too elongated: curvature ratio {ratio:.3g} '
                             f'gives a/b beyond {1.0 / _Q_MIN:.0e}')
        # g(q) = D2/D1 falls monotonically from infinity (q -> 0) to 1 (q = 1).
        from scipy.optimize import brentq
        q = math.exp(brentq(residual, lo, 0.0, xtol=1e-15, rtol=1e-15, maxiter=200))
    k, d1, _ = _elliptic_terms(q)
    c_major = (3.0 * d1 / (2.0 * math.pi * estar * a_min)) ** (1.0 / 3.0)
    c_minor = q * c_major
    # delta = 3 N K / (2 pi E* a_M) with a_M = c_major N^(1/3)  =>  N = K_H delta^(3/2)
    stiffness = (2.0 * math.pi * estar * c_major / (3.0 * k)) ** 1.5
    if curvature_x <= curvature_y:     # the longer axis lies along the flatter direction
        return c_major, c_minor, stiffness
    return c_minor, c_major, stiffness


def hertz_coefficients(curvature_x, curvature_y, young_modulus=YOUNG_MODULUS, poisson=POISSON):
    """Load-independent semi-axis coefficients: ``a = ca N^(1/3)``, ``b = cb N^(1/3)``.

    Computed once per contact-table node; the step kernel is
    :func:`semi_axes_from_coefficients`.

    Parameters
    ----------
    curvature_x, curvature_y : float
        Hertz coefficients A, B in 1/m: half the sum of the wheel's and rail's principal
        curvatures in the rolling (x) and lateral (y) direction; both > 0.
    young_modulus : float
        E in Pa (steel 2.1e11).
    poisson : float
        nu (steel 0.3).

    Returns
    -------
    (float, float)
        ca, cb in m N^(-1/3).

    Raises
    ------
    ValueError
        A curvature is not positive (concave or conformal contact: no Hertz solution).
    """
    ca, cb, _ = _solve(curvature_x, curvature_y, young_modulus, poisson)
    return ca, cb


def hertz_constants(curvature_x, curvature_y, young_modulus=YOUNG_MODULUS, poisson=POISSON):
    """(ca, cb, K_H): :func:`hertz_coefficients` and :func:`hertz_stiffness` in one solve."""
    return _solve(curvature_x, curvature_y, young_modulus, poisson)


def hertz_stiffness(curvature_x, curvature_y, young_modulus=YOUNG_MODULUS, poisson=POISSON):
    """Stiffness coefficient K_H of the Hertz law ``N = K_H delta^(3/2)``.

    ``delta`` is the approach (penetration) of the two bodies' far points, m; K_H is in
    N m^(-3/2). From ``delta = 3 N K(e) / (2 pi E* a_M)`` (Johnson 1985, Eq. 4.39 ff.). For a
    sphere on a plane (A = B = 1/(2R)) it equals Hertz's ``(4/3) E* sqrt(R)``.

    Parameters are those of :func:`hertz_coefficients`.

    Returns
    -------
    float
        K_H in N m^(-3/2).
    """
    return _solve(curvature_x, curvature_y, young_modulus, poisson)[2]


def hertz_semi_axes(normal_force, curvature_x, curvature_y, young_modulus=YOUNG_MODULUS,
                    poisson=POISSON):
    """Semi-axes of the Hertz contact ellipse, solved exactly with complete elliptic integrals.

    Parameters
    ----------
    normal_force : float
        N in newtons, >= 0 (0 gives a point, (0, 0)).
    curvature_x, curvature_y : float
        ``(1/R_wheel_x + 1/R_rail_x)/2`` and ``(1/R_wheel_y + 1/R_rail_y)/2`` in 1/m, > 0.
    young_modulus : float
        E in Pa.
    poisson : float
        nu.

    Returns
    -------
    (float, float)
        (a, b) in m; a along the rolling direction, b lateral.

    Examples
    --------
    Wheel of radius 0.46 m on a flat-topped rail with lateral radius 0.3 m, 50 kN:

    >>> a, b = hertz_semi_axes(50e3, 1 / (2 * 0.46), 1 / (2 * 0.3))
    """
    if not normal_force > 0.0:
        if normal_force == 0.0:
            return 0.0, 0.0
        raise ValueError(f'normal_force must be >= 0, got {normal_force!r} N')
    ca, cb = hertz_coefficients(curvature_x, curvature_y, young_modulus, poisson)
    scale = normal_force ** (1.0 / 3.0)
    return ca * scale, cb * scale


def hertz_normal_force(penetration, curvature_x, curvature_y, young_modulus=YOUNG_MODULUS,
                       poisson=POISSON):
    """Return the normal force of an elastic (e.g. flange) contact from its penetration.

    ``N = K_H delta^(3/2)`` for ``delta > 0``, else 0 (no tension).

    Parameters
    ----------
    penetration : float
        Approach delta in m (negative = gap).
    curvature_x, curvature_y, young_modulus, poisson
        As :func:`hertz_semi_axes`.

    Returns
    -------
    float
        N in newtons.
    """
    return hertz_force_from_stiffness(
        penetration, hertz_stiffness(curvature_x, curvature_y, young_modulus, poisson))


def hertz_penetration(normal_force, curvature_x, curvature_y, young_modulus=YOUNG_MODULUS,
                      poisson=POISSON):
    """Approach delta produced by a normal force: the inverse of :func:`hertz_normal_force`.

    ``delta = (N / K_H)^(2/3)``.

    Returns
    -------
    float
        delta in m (0 for N <= 0).
    """
    if normal_force <= 0.0:
        return 0.0
    k_h = hertz_stiffness(curvature_x, curvature_y, young_modulus, poisson)
    return (normal_force / k_h) ** (2.0 / 3.0)


def hertz_max_pressure(normal_force, a, b):
    """Peak Hertz pressure ``p0 = 3 N / (2 pi a b)`` in Pa (a, b in m, N in newtons)."""
    return 1.5 * normal_force / (math.pi * a * b)


@njit
def semi_axes_from_coefficients(normal_force, ca, cb):
    """Step kernel: ``(a, b) = (ca, cb) N^(1/3)`` in m; zero for ``N <= 0``.

    ``ca, cb`` come from :func:`hertz_coefficients` (per contact-table node).
    """
    if normal_force <= 0.0:
        return 0.0, 0.0
    s = normal_force ** (1.0 / 3.0)
    return ca * s, cb * s


@njit
def hertz_force_from_stiffness(penetration, stiffness):
    """Step kernel: Hertz force ``N = K_H delta^(3/2)`` (N), zero for ``delta <= 0``.

    Parameters
    ----------
    penetration : float
        delta in m (negative = gap).
    stiffness : float
        K_H in N m^(-3/2), from :func:`hertz_stiffness`.
    """
    if penetration <= 0.0:
        return 0.0
    return stiffness * penetration * math.sqrt(penetration)


@njit
def hertz_force_and_slope(penetration, stiffness):
    """Step kernel: ``(N, dN/d delta) = (K_H delta^1.5, 1.5 K_H delta^0.5)``; zeros for a gap.

    The slope (N/m) is what a semi-implicit treatment of the flange contact needs.
    """
    if penetration <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(penetration)
    return stiffness * penetration * root, 1.5 * stiffness * root
