"""Multibody model of a railway vehicle in the fixed (inertial) track frame, paper section 4.1.

Bodies: ``nw`` wheelsets (index 0 = leading) first, then the other rigid bodies (the sprung
mass of section 5.1, the bogie frame of section 5.2, or bogie frames and a car body). Each body
has six generalised coordinates ``[x, y, z, roll, spin, yaw]`` with the orientation
``R = Rz(yaw) Rx(roll) Ry(spin)``: the wheelset's pitch (spin) is an explicit degree of freedom,
brake and traction torques act on it and the forward speed is an outcome. The rails are fixed to
ground (their lateral position may be shifted: the paper's track lateral displacement
disturbance).

Equations of motion in the augmented form of Eq. (4)::

    [ M   C_q^T ] [ qdd    ]   [ Q   ]        Q = Q_e + Q_v            (Eq. 5)
    [ C_q   0   ] [ lambda ] = [ Q_d ]

The surface-parameter rows of Eq. (4) (``C_s^T lambda = 0`` and the contact constraints
of Eq. 7-8) are solved by the contact geometry (Newton-Raphson, see contact_geometry.py) and
tabulated over the wheelset's lateral displacement and yaw. What remains per wheelset are two
constraints on the dependent coordinates, ``z - Z(y, yaw) = 0`` and ``roll - Phi(y, yaw) = 0``,
whose multipliers are mapped to the left and right normal loads. A body may have its pitch
removed by a constraint (the paper's section 5.1 sprung mass).

A model is a topology plus parameters, packed in :class:`ModelData` (a bundle of arrays
that the numba kernels take as one argument):

* a loop over bodies: inertia, gravity, Eq. 6 (:func:`body_inertia`), an optional yaw restraint
  to ground;
* a loop over wheelsets: the constraint rows (:func:`wheelset_constraints`), the normal-load map
  (:func:`normal_load_map`), the brake/traction generalised force with its reaction on the
  parent body (:func:`brake_generalised_force`);
* a loop over wheelsets' contacts: the flange and the creep contacts (:func:`wheelset_contacts`);
* a loop over spring-damper elements between two bodies at attachment points
  (:func:`spring_forces`).

:func:`assemble` calls them in that order. The pieces live in modules of one job each:
:mod:`.model_layout` (array layouts and bundles), :mod:`.model_bodies` (kinematics, inertia,
constraints), :mod:`.model_contacts` (creep and flange contacts), :mod:`.model_assembly`
(:func:`assemble`, the projection) and :mod:`.model_topology` (the shipped models); this module
builds a :class:`Model` from the parameters and gives their names in one place. The step
kernels that solve Eq. (4) live in integrator.py. Everything that runs per step is a numba
kernel (``_jit.njit``); with ``BOGIE_SIM_DISABLE_JIT=1`` the same code runs as plain Python.
"""
import numpy as np

from .constants import GRAVITY
from .model_assembly import (
    assemble,
    constraint_block_solve,
    copy_matrix,
    copy_state,
    copy_state_into,
    copy_vector,
    normal_loads_from_multipliers,
    outside_table,
    project_dependent,
    spring_forces,
    spring_state,
    start_state,
    trial_state,
    zero_work,
)
from .model_bodies import (
    add_point_force,
    body_constraint_rows,
    body_inertia,
    body_kinematics,
    body_mass_block,
    body_rotation,
    brake_generalised_force,
    constraint_rows,
    cross3,
    loads_from_multipliers,
    normal_load_map,
    nth_row,
    point_jacobian,
    table_interp,
    table_interp_held,
    table_outside,
    track_shift,
    track_shifts,
    wheelset_constraints,
)
from .model_contacts import (
    creep_contact,
    flange_contact,
    wheelset_contacts,
)
from .model_layout import (
    COMMANDS_FIELDS,
    IROLL,
    ISPIN,
    IX,
    IY,
    IYAW,
    IZ,
    MODEL_DATA_FIELDS,
    NQB,
    O_DELTA,
    O_FVEC,
    O_FX,
    O_FY,
    O_GAP,
    O_MU,
    O_N,
    O_NF,
    O_POWER,
    O_R,
    O_SIZE,
    O_SLIP,
    O_TB,
    O_TRACK_X,
    O_XI,
    P_FALLA,
    P_FALLB,
    P_FLZETA,
    P_G,
    P_GMOD,
    P_KA,
    P_KS,
    P_LAW,
    P_R0,
    P_SHIFT,
    P_SHIFTL,
    P_SHIFTX,
    P_SIZE,
    P_VMIN,
    P_XORIGIN,
    QD_LIMIT,
    R_FORCE,
    R_FX,
    R_FY,
    R_POWER,
    R_SIZE,
    ST_NONFINITE,
    ST_OK,
    ST_TABLE_RANGE,
    T_PHI,
    T_Z,
    WORK_FIELDS,
    WORK_LAYOUT,
    Commands,
    ModelData,
    State,
    Work,
)
from .model_table import N_MODEL_FIELDS, SLOT_RADIUS, build_model_table, geometry_from_params
from .model_topology import (
    TOPOLOGIES,
    choose_dependent_coordinates,
    paper_topology,
    scalar_constants,
    vehicle_topology,
)

__all__ = [
    'COMMANDS_FIELDS',
    'GRAVITY',
    'IROLL',
    'ISPIN',
    'IX',
    'IY',
    'IYAW',
    'IZ',
    'MODEL_DATA_FIELDS',
    'NQB',
    'O_DELTA',
    'O_FVEC',
    'O_FX',
    'O_FY',
    'O_GAP',
    'O_MU',
    'O_N',
    'O_NF',
    'O_POWER',
    'O_R',
    'O_SIZE',
    'O_SLIP',
    'O_TB',
    'O_TRACK_X',
    'O_XI',
    'P_FALLA',
    'P_FALLB',
    'P_FLZETA',
    'P_G',
    'P_GMOD',
    'P_KA',
    'P_KS',
    'P_LAW',
    'P_R0',
    'P_SHIFT',
    'P_SHIFTL',
    'P_SHIFTX',
    'P_SIZE',
    'P_VMIN',
    'P_XORIGIN',
    'QD_LIMIT',
    'R_FORCE',
    'R_FX',
    'R_FY',
    'R_POWER',
    'R_SIZE',
    'ST_NONFINITE',
    'ST_OK',
    'ST_TABLE_RANGE',
    'TOPOLOGIES',
    'T_PHI',
    'T_Z',
    'WORK_FIELDS',
    'WORK_LAYOUT',
    'Commands',
    'Model',
    'ModelData',
    'State',
    'Work',
    'add_point_force',
    'assemble',
    'body_constraint_rows',
    'body_inertia',
    'body_kinematics',
    'body_mass_block',
    'body_rotation',
    'brake_generalised_force',
    'choose_dependent_coordinates',
    'constraint_block_solve',
    'constraint_rows',
    'copy_matrix',
    'copy_state',
    'copy_state_into',
    'copy_vector',
    'creep_contact',
    'cross3',
    'flange_contact',
    'loads_from_multipliers',
    'normal_load_map',
    'normal_loads_from_multipliers',
    'nth_row',
    'outside_table',
    'paper_topology',
    'point_jacobian',
    'project_dependent',
    'scalar_constants',
    'spring_forces',
    'spring_state',
    'start_state',
    'table_interp',
    'table_interp_held',
    'table_outside',
    'track_shift',
    'track_shifts',
    'trial_state',
    'vehicle_topology',
    'wheelset_constraints',
    'wheelset_contacts',
    'zero_work',
]


class Model:
    """The assembled multibody model.

    :class:`ModelData` (constants, topology, contact table) and the initial state.

    Attributes
    ----------
    data : ModelData
        What the kernels take.
    nw, nb, n_coords, n_constraints : int
        Wheelsets, bodies, coordinates (6 per body), rows of C_q.
    body_names : list of str
        ``wheelset_<i>`` first, then the other bodies (``frame``; ``bogie_<j>``,
        ``car_body``).
    """

    def __init__(self, params: dict):
        self.params = params
        topo = TOPOLOGIES[params['model']](params)
        self.topology = topo
        self.nw = len(topo.parents)
        self.nb = len(topo.bodies)
        self.body_names = [b[0] for b in topo.bodies]
        self.pitch_constrained = any(b[3] for b in topo.bodies)
        self.n_coords = NQB * self.nb
        self.n_constraints = 2 * self.nw + sum(1 for b in topo.bodies if b[3])
        meta, data, self._geometry = build_model_table(params)
        ns = len(topo.springs)
        self.data = ModelData(
            P=scalar_constants(params),
            body_mass=np.array([b[1] for b in topo.bodies]),
            body_inertia=np.array([b[2] for b in topo.bodies]),
            body_pitch_fixed=np.array([1.0 if b[3] else 0.0 for b in topo.bodies]),
            body_yaw_stiffness=np.array([b[4] for b in topo.bodies]),
            body_yaw_damping=np.array([b[5] for b in topo.bodies]),
            wheelset_parent=np.array(topo.parents, dtype=np.int64),
            spring_body=np.array([s[:2] for s in topo.springs], dtype=np.int64).reshape(ns, 2),
            spring_point=np.array([[s[2], s[3]] for s in topo.springs],
                                  dtype=float).reshape(ns, 2, 3),
            spring_stiffness=np.array([s[4] for s in topo.springs], dtype=float).reshape(ns, 3),
            spring_damping=np.array([s[5] for s in topo.springs], dtype=float).reshape(ns, 3),
            spring_preload=np.array([s[6] for s in topo.springs], dtype=float).reshape(ns),
            spring_offset=np.zeros((ns, 3)),
            table_meta=meta,
            table_data=data,
        )
        self.data.P[P_XORIGIN] = topo.bodies[0][6]
        self.error_scale = (np.full(self.n_coords, 1e-4), np.full(self.n_coords, 1e-3))
        self._project_work = None   # the storage of project(), made on first use

    @property
    def P(self) -> np.ndarray:  # noqa: N802 - ModelData.P (layout P_*): public
        """Scalar constants (layout ``P_*``)."""
        return self.data.P

    @property
    def table_meta(self) -> np.ndarray:
        """The model table's grid description (``ModelData.table_meta``)."""
        return self.data.table_meta

    @property
    def table_data(self) -> np.ndarray:
        """The model table's node values (``ModelData.table_data``)."""
        return self.data.table_data

    @property
    def geometry(self):
        """The contact geometry (WheelsetGeometry) behind the table, built on first use."""
        if self._geometry is None:
            self._geometry = geometry_from_params(self.params)
        return self._geometry

    def body_index(self, name: str) -> int:
        """Return the index of the body called ``name`` (see ``body_names``)."""
        return self.body_names.index(name)

    def new_work(self) -> Work:
        """Preallocated storage for :func:`assemble` (zeros, shapes of :data:`WORK_LAYOUT`)."""
        dims = {'n': self.n_coords, 'm': self.n_constraints, 'nw': self.nw, 'nb': self.nb,
                'fields': N_MODEL_FIELDS, 'result': R_SIZE, 'out': O_SIZE,
                'nr': 1 + self.nw, 'ncol': 4 + self.nw}
        work = Work(*[np.zeros(tuple(dims.get(d, d) for d in shape))
                      for _, shape in WORK_LAYOUT])
        work.tkey[:] = np.nan       # no contact table look-up held yet
        return work

    def new_commands(self) -> Commands:
        """Return new :class:`Commands`: all zero (mu is set per step), the global falling law."""
        nw = self.nw
        falling = np.empty((nw, 2, 2))
        falling[:, :, 0] = self.data.P[P_FALLA]     # the global law; zones may change it
        falling[:, :, 1] = self.data.P[P_FALLB]
        return Commands(brake_torque=np.zeros(nw), traction_torque=np.zeros(nw),
                        lateral_force=np.zeros(nw), friction_coefficient=np.zeros((nw, 2)),
                        falling_friction=falling)

    def initial_state(self, speed: float) -> State:
        """Return the static equilibrium, rolling freely at ``speed`` (m/s) on the centreline."""
        nw, n = self.nw, self.n_coords
        d = self.data
        q = np.zeros(n)
        u = np.zeros(n)
        work = self.new_work()
        vals = np.empty(N_MODEL_FIELDS)
        dz = np.empty(5)
        dphi = np.empty(5)
        table_interp(d.table_meta, d.table_data, 0.0, 0.0, vals, dz, dphi)
        r_left = vals[SLOT_RADIUS[0]]
        r_right = vals[SLOT_RADIUS[1]]
        omega0 = speed / (0.5 * (r_left + r_right))
        for b, body in enumerate(self.topology.bodies):
            o = NQB * b
            q[o + IX] = body[6]
            q[o + IZ] = vals[T_Z] + body[7]
            u[o + IX] = speed
            if b < nw:
                u[o + ISPIN] = omega0
        project_dependent(q, u, d, work)
        # spring reference offsets: zero deflection (beyond the preload) at t = 0
        body_kinematics(d, q, u, work)
        d.spring_offset[:] = 0.0
        pa, pb, defl, rate = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        for k in range(d.spring_body.shape[0]):
            spring_state(k, d.spring_body, d.spring_point, d.spring_offset, q, u, work.Ra,
                         work.omega_a, pa, pb, defl, rate)
            d.spring_offset[k] = defl
        loads = np.full((nw, 2), float(np.sum(d.body_mass)) * GRAVITY / (2 * nw))
        return State(q, u, loads, np.zeros((nw, O_SIZE)))

    def project(self, state: State) -> int:
        """:func:`project_dependent` on ``state``; 1 if a wheelset left the table."""
        if self._project_work is None:
            self._project_work = self.new_work()
        return project_dependent(state.q, state.u, self.data, self._project_work)
