"""Kalker's linear creep coefficients C11, C22, C23 as functions of a/b and Poisson's ratio.

Source table: J.J. Kalker, *Three-dimensional elastic bodies in rolling contact*, Kluwer 1990,
Appendix E, Table E.3 (``data/kalker_creep_coefficients.csv``: a/b = 0.1 ... 10 for
nu = 0, 0.25, 0.5; a along the rolling direction, b lateral). With G the shear modulus the
linear creep forces on the wheel are (Kalker's linear theory)

    Fx = -G a b C11 xi_x,    Fy = -G a b C22 xi_y - G (ab)^(3/2) C23 xi_sp.

Interpolation
-------------
* In nu: quadratic Lagrange polynomial through the three tabulated values (exact at
  nu = 0, 0.25, 0.5). The coefficients are smooth in nu and the table is convex in nu
  (C11 at a/b = 0.1: 2.51, 3.31, 4.85), which a straight line between nodes would miss by up
  to 4 % at nu = 0.3.
* In a/b: monotone cubic Hermite (PCHIP) in ``log(a/b)``. The nodes are evenly spread in
  log(a/b) only approximately (0.1, 0.2, ... 1, 1/0.9, ... 10), the coefficients are monotone
  in a/b and vary smoothly with log(a/b); PCHIP keeps that monotonicity and reproduces the
  nodes exactly.
* Out of range (documented extrapolation):
  - a/b < 0.1: C11 and C22 are held at their a/b = 0.1 values (Kalker's thin-strip limits,
    pi^2/(4(1-nu)) and pi^2/4, lie within 2 % of them); C23 scales as sqrt(a/b), its
    asymptotic behaviour for a/b -> 0 (Kalker 1990, App. E).
  - a/b > 10: power law through the last two nodes (a/b = 5 and 10), i.e. linear
    extrapolation in log C versus log(a/b).
  - nu is clamped to [0, 0.5].

C33 (spin moment) is not in the table and no source could be checked here; the multibody
model does not use the spin creep moment (its contribution to wheelset yaw is of the order
C33 (ab)^2 xi_sp G, negligible against the lateral-force lever arms), so
:func:`kalker_coefficients` returns ``nan`` for c33 so that it cannot be mistaken for data.
"""
import csv
from importlib import resources
import math

import numpy as np

__all__ = ['AOB_MAX', 'AOB_MIN', 'POISSON_NODES', 'kalker_coefficients', 'kalker_table']

POISSON_NODES = (0.0, 0.25, 0.5)
AOB_MIN = 0.1
AOB_MAX = 10.0

_TABLE = None          # (a_over_b nodes, array[3 coefs, 3 nu, n nodes])


def kalker_table():
    """Return the tabulated values: ``(a_over_b, coefs)`` with ``coefs[k, j, i]``.

    k = 0, 1, 2 for C11, C22, C23; j indexes nu in :data:`POISSON_NODES`; i the a/b node.
    Read once from ``data/kalker_creep_coefficients.csv`` (package data).
    """
    global _TABLE
    if _TABLE is None:
        text = resources.files(__package__).joinpath(
            'data', 'kalker_creep_coefficients.csv').read_text()
        rows = list(csv.DictReader(text.splitlines()))
        aob = np.array([float(r['a_over_b']) for r in rows])
        coefs = np.empty((3, 3, len(rows)))
        for k, name in enumerate(('C11', 'C22', 'C23')):
            for j, tag in enumerate(('nu0', 'nu025', 'nu05')):
                coefs[k, j] = [float(r[f'{name}_{tag}']) for r in rows]
        order = np.argsort(aob)
        _TABLE = (aob[order], coefs[:, :, order])
    return _TABLE


def _lagrange_weights(nu):
    """Quadratic Lagrange weights for the nodes nu = 0, 0.25, 0.5 (nu clamped to [0, 0.5])."""
    nu = np.clip(nu, 0.0, 0.5)
    x0, x1, x2 = POISSON_NODES
    w0 = (nu - x1) * (nu - x2) / ((x0 - x1) * (x0 - x2))
    w1 = (nu - x0) * (nu - x2) / ((x1 - x0) * (x1 - x2))
    w2 = (nu - x0) * (nu - x1) / ((x2 - x0) * (x2 - x1))
    return w0, w1, w2


def _evaluate(aob, nu):
    """Vectorised core: arrays aob (> 0) and nu broadcast together -> (c11, c22, c23)."""
    nodes, coefs = kalker_table()
    log_nodes = np.log(nodes)
    aob, nu = np.broadcast_arrays(np.asarray(aob, float), np.asarray(nu, float))
    w = _lagrange_weights(nu)
    x = np.log(np.clip(aob, AOB_MIN, AOB_MAX))
    out = []
    for k in range(3):
        # interpolate each nu column in log(a/b), then combine the columns in nu
        from scipy.interpolate import PchipInterpolator  # not needed by the step
        cols = [PchipInterpolator(log_nodes, coefs[k, j])(x) for j in range(3)]
        val = w[0] * cols[0] + w[1] * cols[1] + w[2] * cols[2]
        lo = aob < AOB_MIN
        hi = aob > AOB_MAX
        if np.any(lo) and k == 2:
            val = np.where(lo, val * np.sqrt(aob / AOB_MIN), val)
        if np.any(hi):
            last = w[0] * coefs[k, 0, -1] + w[1] * coefs[k, 1, -1] + w[2] * coefs[k, 2, -1]
            prev = w[0] * coefs[k, 0, -2] + w[1] * coefs[k, 1, -2] + w[2] * coefs[k, 2, -2]
            slope = np.log(last / prev) / (log_nodes[-1] - log_nodes[-2])
            val = np.where(hi, last * np.exp(slope * (np.log(np.maximum(aob, AOB_MAX))
                                                      - log_nodes[-1])), val)
        out.append(val)
    return out


def kalker_coefficients(a_over_b, poisson):
    """Kalker's linear creep coefficients for an ellipse a/b and Poisson's ratio nu.

    Parameters
    ----------
    a_over_b : float or array_like
        Semi-axis ratio a/b (a rolling direction, b lateral), > 0. The table covers
        0.1 ... 10; outside, see the module notes (clamp / sqrt law / power law).
    poisson : float or array_like
        nu in [0, 0.5] (clamped). Broadcast against ``a_over_b``.

    Returns
    -------
    (c11, c22, c23, c33)
        Dimensionless; floats for scalar input, arrays otherwise. ``c33`` is ``nan``: not
        tabulated, not used by the model (see module notes).

    Notes
    -----
    Linear creep forces: ``f11 = G a b C11``, ``f22 = G a b C22``, ``f23 = G (ab)^1.5 C23``
    (Kalker 1990, App. E). Vectorised: pass arrays to fill a whole contact table at once.
    """
    aob = np.asarray(a_over_b, float)
    if np.any(~(aob > 0.0)) or np.any(~np.isfinite(aob)):
        raise ValueError(f'a_over_b must be finite and > 0, got {a_over_b!r}')
    nu = np.asarray(poisson, float)
    if np.any(~np.isfinite(nu)):
        raise ValueError(f'poisson must be finite, got {poisson!r}')
    c11, c22, c23 = _evaluate(aob, nu)
    if c11.ndim == 0:
        return float(c11), float(c22), float(c23), math.nan
    return c11, c22, c23, np.full(c11.shape, np.nan)
