"""Mechanical energy and forward momentum of a :class:`~.simulation.Simulation` (ROS-free).

For tests and diagnostics, from ``sim.state.q`` / ``sim.state.u`` with the model's own pieces:
the bodies' kinematics (:func:`.model.body_kinematics`), the spring-damper elements' deflection
(:func:`.model.spring_state`) and the contact table.

Energy = kinetic (translation + rotation, body-axis angular velocity ``Gb @ rates`` with the
principal moments) + gravitational (``m g z``) + spring-damper elements + yaw restraints to
ground + elastic flange contacts. A spring-damper's force on its body a is
``F = K d - preload e_z`` with the deflection d (:func:`.model.spring_state`);
``dd/dx_a = -1`` gives the potential ``V = 1/2 sum_j K_j d_j^2 - preload d_z``. The flange
contact (``N = K_H pen^1.5`` plus damping) stores ``0.4 K_H pen^2.5``; its interpolated ``K_H``
is read from the contact table at the current position, so it is exact only up to the table's
interpolation.
"""
import numpy as np

from ..physics import model as mdl
from ..physics.model_table import M_KH, N_MODEL_FIELDS, SLOT_GAP, SLOT_MECH

__all__ = ['energy_terms', 'forward_momentum', 'mechanical_energy']


def energy_terms(sim) -> dict:
    """Return the energy terms of the current state, J.

    A dict with ``kinetic``, ``gravity``, ``springs``, ``flange`` and their sum ``total``.
    """
    model = sim.model
    d = model.data
    q = np.ascontiguousarray(sim.state.q, dtype=float)
    u = np.ascontiguousarray(sim.state.u, dtype=float)
    work = model.new_work()
    mdl.body_kinematics(d, q, u, work)
    g = d.P[mdl.P_G]
    kinetic = 0.0
    gravity = 0.0
    springs = 0.0
    for b in range(model.nb):
        base = mdl.NQB * b
        wbar = work.Gb[b] @ u[base + 3:base + 6]
        kinetic += 0.5 * d.body_mass[b] * float(u[base:base + 3] @ u[base:base + 3])
        kinetic += 0.5 * float(np.sum(d.body_inertia[b] * wbar * wbar))
        gravity += d.body_mass[b] * g * float(q[base + mdl.IZ])
        springs += 0.5 * d.body_yaw_stiffness[b] * float(q[base + mdl.IYAW]) ** 2
    pa, pb, defl, rate = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for k in range(d.spring_body.shape[0]):
        mdl.spring_state(k, d.spring_body, d.spring_point, d.spring_offset, q, u, work.Ra,
                         work.omega_a, pa, pb, defl, rate)
        springs += (0.5 * float(np.sum(d.spring_stiffness[k] * defl * defl))
                    - d.spring_preload[k] * float(defl[2]))
    flange = 0.0
    vals = np.empty(N_MODEL_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    for i in range(model.nw):
        base = mdl.NQB * i
        yt, _, _ = mdl.track_shift(float(q[base + mdl.IX]), d.P)
        mdl.table_interp(d.table_meta, d.table_data, float(q[base + mdl.IY] - yt),
                         float(q[base + mdl.IYAW]), vals, dz, dphi)
        for slot in (2, 3):
            gap = vals[SLOT_GAP[slot]]
            if gap < 0.0:
                flange += 0.4 * vals[SLOT_MECH[slot] + M_KH] * (-gap) ** 2.5
    total = kinetic + gravity + springs + flange
    return {'kinetic': kinetic, 'gravity': gravity, 'springs': springs, 'flange': flange,
            'total': total}


def mechanical_energy(sim) -> float:
    """Kinetic + gravitational + suspension spring + flange contact energy, J."""
    return energy_terms(sim)['total']


def forward_momentum(sim) -> float:
    """Mass-weighted sum of the bodies' forward (x) speeds, kg m/s."""
    d = sim.model.data
    u = sim.state.u
    return float(sum(d.body_mass[b] * float(u[mdl.NQB * b + mdl.IX])
                     for b in range(sim.model.nb)))
