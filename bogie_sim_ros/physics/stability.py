"""Is the fixed step stable for the model's suspension? Checked before the first step.

The integrator treats the creep forces and the flange contacts implicitly, but the suspension
(spring-damper elements between bodies, a body's yaw restraint to ground) explicitly: a stiff
or strongly damped element in range of its parameter makes the step unstable at the chosen
``physics_rate`` and the run blows up within milliseconds (e.g. ``suspension.lateral_damping =
1e7`` or ``suspension.longitudinal_stiffness = 1e10`` at 1 kHz), halting with a message about
the contact table that does not name the cause. This module finds that before the first step
and says which element and which physics rate would work.

Method: the suspension's stiffness and damping matrices at the initial state (finite
differences of the elements' deflections and deflection rates, the same :func:`model.spring_state`
the step uses), on the coordinates the step integrates freely (a wheelset's vertical position
and roll follow the contact constraints, a pitch-constrained frame has no pitch), with the
bodies' mass matrix. The amplification matrix of one step of the scheme on this linear system
(semi-implicit Euler: ``u' = u + h M^-1 (-K q - C u)``, ``q' = q + h u'``; its Richardson
extrapolation ``2 A(h/2)^2 - A(h)`` for the default integrator) must have spectral radius <= 1:
the passive suspension alone is stable, so a larger radius is the scheme's, not the physics'.
For the scalar oscillator both schemes are stable for ``h omega < 2`` and ``h c / m < 2``; the
check asks for stability at :data:`SAFETY` times the step, for the nonlinear terms and the
coupling with the implicitly treated contacts.
"""
from __future__ import annotations

import math

import numpy as np

from . import model as mdl
from .errors import ConfigError

__all__ = ['SAFETY', 'StepStability', 'check_fixed_step', 'suspension_matrices']

#: The step must still be stable at this multiple of itself.
SAFETY = 1.5

_AXES = ('longitudinal', 'lateral', 'vertical')


def _free_coordinates(model) -> np.ndarray:
    """Return the indices of the coordinates the step integrates freely."""
    free = []
    nw = model.nw
    pitch_fixed = model.data.body_pitch_fixed
    for b in range(model.nb):
        for k in range(mdl.NQB):
            if b < nw and k in (mdl.IZ, mdl.IROLL):
                continue          # dependent: on the contact constraints
            if b < nw and k == mdl.ISPIN:
                continue          # the wheel's spin: no suspension element acts on it
            if b >= nw and k == mdl.ISPIN and pitch_fixed[b]:
                continue
            free.append(mdl.NQB * b + k)
    return np.array(free)


def _deflections(model, q, u, work):
    """(deflection, rate) of every element, each (ns, 3)."""
    data = model.data
    mdl.body_kinematics(data, q, u, work)
    ns = data.spring_body.shape[0]
    d = np.zeros((ns, 3))
    v = np.zeros((ns, 3))
    pa, pb = np.zeros(3), np.zeros(3)
    for k in range(ns):
        mdl.spring_state(k, data.spring_body, data.spring_point, data.spring_offset, q, u,
                         work.Ra, work.omega_a, pa, pb, d[k], v[k])
    return d, v


def suspension_matrices(model, state, eps: float = 1e-7):
    """Return the suspension Jacobians ``G`` and ``H`` at ``state``.

    ``G`` (ns, 3, n) of the deflections with respect to q and ``H`` (ns, 3, n) of the
    deflection rates with respect to u (central differences, ``eps`` in m or rad and m/s or
    rad/s).

    The element forces are ``K d + C v`` per axis, so the suspension's stiffness matrix is
    ``sum_kj K_kj G_kj G_kj^T`` and its damping matrix ``sum_kj C_kj H_kj H_kj^T``.
    """
    q0, u0 = state.q.copy(), state.u.copy()
    work = model.new_work()
    n = q0.shape[0]
    ns = model.data.spring_body.shape[0]
    G = np.zeros((ns, 3, n))
    H = np.zeros((ns, 3, n))
    for j in range(n):
        for sign in (1.0, -1.0):
            q = q0.copy()
            q[j] += sign * eps
            d, _ = _deflections(model, q, u0, work)
            G[:, :, j] += sign * d / (2.0 * eps)
            u = u0.copy()
            u[j] += sign * eps
            _, v = _deflections(model, q0, u, work)
            H[:, :, j] += sign * v / (2.0 * eps)
    return G, H


def _amplification(h, Minv_K, Minv_C, order):
    """One step's amplification matrix on [q; u] (see the module docstring)."""
    n = Minv_K.shape[0]
    eye = np.eye(n)

    def semi(step):
        # u' = (I - h Minv C) u - h Minv K q ;  q' = q + h u'
        Uq = -step * Minv_K
        Uu = eye - step * Minv_C
        return np.block([[eye + step * Uq, step * Uu], [Uq, Uu]])

    if order == 1:
        return semi(h)
    half = semi(0.5 * h)
    return 2.0 * half @ half - semi(h)


class StepStability:
    """The suspension's linearised dynamics on the freely integrated coordinates.

    It also gives the largest stable fixed step of the scheme on them.
    """

    def __init__(self, model, state):
        self.model = model
        data = model.data
        self.free = _free_coordinates(model)
        G, H = suspension_matrices(model, state)
        self.G, self.H = G[:, :, self.free], H[:, :, self.free]
        k_s, c_s = data.spring_stiffness, data.spring_damping
        self.K = np.einsum('kj,kja,kjb->ab', k_s, self.G, self.G)
        self.C = np.einsum('kj,kja,kjb->ab', c_s, self.H, self.H)
        # a body's yaw restraint to ground acts on its yaw coordinate alone
        self.yaw_index = {}
        for b in range(model.nb):
            col = np.flatnonzero(self.free == mdl.NQB * b + mdl.IYAW)
            if col.size:
                self.K[col[0], col[0]] += data.body_yaw_stiffness[b]
                self.C[col[0], col[0]] += data.body_yaw_damping[b]
                self.yaw_index[b] = col[0]
        # bodies' mass matrix near the initial (small-angle) orientation
        masses = np.concatenate([np.r_[[m] * 3, inertia] for m, inertia
                                 in zip(data.body_mass, data.body_inertia, strict=True)])
        self.mass = masses[self.free]
        self.Minv_K = self.K / self.mass[:, None]
        self.Minv_C = self.C / self.mass[:, None]

    def spectral_radius(self, h: float, order: int) -> float:
        """Return the spectral radius of the amplification matrix of a step h (s) of ``order``."""
        A = _amplification(h, self.Minv_K, self.Minv_C, order)
        return float(np.max(np.abs(np.linalg.eigvals(A))))

    def stable(self, h: float, order: int) -> bool:
        """Return True when a step h (s) of ``order`` amplifies none of the suspension modes."""
        # rigid-body modes (free travel) are a defective eigenvalue 1 of the amplification
        # matrix, computed only to ~sqrt(machine epsilon): 1e-6 per step is far above that and
        # far below any numerical instability (a factor 1.1 per step at the limits above)
        return self.spectral_radius(h, order) <= 1.0 + 1e-6

    def largest_stable_step(self, order: int, h_hi: float = 1.0) -> float:
        """Largest h (s) for which the scheme is stable on the suspension (bisection)."""
        h_lo = 0.0
        if self.stable(h_hi, order):
            return h_hi
        for _ in range(60):
            h = 0.5 * (h_lo + h_hi)
            if self.stable(h, order):
                h_lo = h
            else:
                h_hi = h
        return h_lo

    def fastest_element(self) -> str:
        """Return the parameter behind the fastest mode, e.g. ``suspension.lateral_damping``.

        The element with the largest share of stiffness or damping per unit mass.
        """
        scale = 1.0 / np.sqrt(self.mass)
        # the symmetric forms M^-1/2 K M^-1/2 and M^-1/2 C M^-1/2: their largest eigenvalues
        # are the squared frequency and the damping rate of the fastest modes
        best, name = -1.0, 'the suspension'
        nw = self.model.nw
        data = self.model.data
        for matrix, kind, coef, J in ((self.K, 'stiffness', data.spring_stiffness, self.G),
                                      (self.C, 'damping', data.spring_damping, self.H)):
            sym = matrix * scale[:, None] * scale[None, :]
            w, vecs = np.linalg.eigh(sym)
            rate = np.sqrt(max(w[-1], 0.0)) if kind == 'stiffness' else max(w[-1], 0.0)
            if rate <= best:
                continue
            v = vecs[:, -1] * scale
            share = coef * np.einsum('kja,a->kj', J, v) ** 2
            k, axis = np.unravel_index(int(np.argmax(share)), share.shape)
            top = share[k, axis]
            prefix = ('suspension' if min(data.spring_body[k]) < nw
                      else 'secondary_suspension')
            name = f'{prefix}.{_AXES[axis]}_{kind}'
            for b, col in self.yaw_index.items():
                c = data.body_yaw_stiffness[b] if kind == 'stiffness' else data.body_yaw_damping[b]
                if c * v[col] ** 2 > top:
                    name = f'frame.yaw_{kind}'
            best = rate
        return name


def check_fixed_step(model, state, physics_rate: float, order: int,
                     publish_rate: float = 10.0) -> None:
    """Raise ConfigError when ``physics_rate`` is too low for the suspension's fastest modes.

    See the module docstring; the message names the element and the rate that would work: a
    whole multiple of ``publish_rate`` (Hz), as the physics rate must be.
    """
    stability = StepStability(model, state)
    h = 1.0 / physics_rate
    if stability.stable(SAFETY * h, order):
        return
    h_max = stability.largest_stable_step(order, h_hi=SAFETY * h)
    # Hz, rounded up (it is a minimum) to a rate the publish rate divides
    needed = publish_rate * math.ceil(SAFETY / h_max / publish_rate)
    raise ConfigError(
        f'{stability.fastest_element()}: the suspension is too stiff for physics_rate '
        f'{physics_rate:g} Hz (the explicitly integrated suspension needs at least '
        f'{needed:.0f} Hz to be stable with margin): raise physics_rate or soften it')
