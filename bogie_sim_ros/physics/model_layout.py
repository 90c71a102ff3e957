"""Layout of the multibody model's arrays: coordinates, constants, outputs and bundles.

The index constants of the generalised coordinates (``NQB`` per body), of the scalar
constants ``ModelData.P`` (``P_*``), of the per-wheelset outputs ``State.out`` (``O_*``) and of
one contact's result (``R_*``); the step status codes; the field lists of the bundles the
kernels take (:class:`ModelData`, :class:`Commands`, :class:`Work`, bundle.py) and the
integrated :class:`State`. Each field list is spelled once, here.
"""
from collections import namedtuple

from . import contact_geometry as cg
from ._jit import JIT_ENABLED, njit
from .bundle import ArrayBundle, BundleType, define_bundle, namedtuple_bundle, uncounted

# --- coordinates of one body -------------------------------------------------------------
NQB = 6
IX, IY, IZ, IROLL, ISPIN, IYAW = 0, 1, 2, 3, 4, 5

# --- scalar constants ModelData.P ----------------------------------------------------------
P_G = 0              # gravitational acceleration, m/s^2
P_R0 = 1             # nominal rolling radius, m
P_VMIN = 2           # creepage regularisation speed v_min, m/s
P_LAW = 3            # creep law: 0 Polach, 1 Kalker + Shen-Hedrick-Elkins
P_GMOD = 4           # shear modulus of steel, Pa
P_FALLA = 5          # Polach falling friction A
P_FALLB = 6          # Polach falling friction B, s/m
P_KA = 7             # Polach k_A
P_KS = 8             # Polach k_S
P_SHIFT = 9          # track lateral shift, m
P_SHIFTX = 10        # travel position (x) where the shift starts, m
P_SHIFTL = 11        # length of the shift ramp, m
P_FLZETA = 12        # flange contact damping ratio
P_XORIGIN = 13       # x of wheelset 0 at t = 0: origin of the track coordinate, m
P_SIZE = 14

MODEL_DATA_FIELDS = (
    'P',                    # (P_SIZE,) scalar constants, layout P_*
    'body_mass',            # (nb,) kg; bodies 0..nw-1 are the wheelsets
    'body_inertia',         # (nb, 3) principal moments Ixx, Iyy, Izz, kg m^2
    'body_pitch_fixed',     # (nb,) 1.0: the body's pitch (spin) is constrained to zero
    'body_yaw_stiffness',   # (nb,) yaw restraint to ground, N m/rad (0 = none)
    'body_yaw_damping',     # (nb,) yaw damping to ground, N m s/rad
    'wheelset_parent',      # (nw,) int: body carrying the brake reaction torque
    'spring_body',          # (ns, 2) int: bodies a, b of each spring-damper (force +F on a)
    'spring_point',         # (ns, 2, 3) attachment in body axes of a and of b, m
    'spring_stiffness',     # (ns, 3) x, y, z in track axes, N/m
    'spring_damping',       # (ns, 3) x, y, z, N s/m
    'spring_preload',       # (ns,) vertical preload (compression carries the weight), N
    'spring_offset',        # (ns, 3) deflection at t = 0 (zero force beyond the preload), m
    'table_meta',           # (8,) grid of the contact table (ContactTable.meta)
    'table_data',           # contact table (n_y n_yaw 9, N_MODEL_FIELDS) (model_table.py)
)

COMMANDS_FIELDS = (
    'brake_torque',          # (nw,) brake torque limit, N m, >= 0 (a friction torque)
    'traction_torque',       # (nw,) signed, N m, positive drives forward
    'lateral_force',         # (nw,) external lateral force on the wheelset, N
    'friction_coefficient',  # (nw, 2) wheel-rail mu0 per contact (left, right)
    'falling_friction',      # (nw, 2, 2) Polach falling law A (1), B (s/m) per contact
)

State = namedtuple('State', [
    'q',                    # (n,) generalised coordinates, NQB per body
    'u',                    # (n,) generalised velocities
    'tread_normal_loads',   # (nw, 2) tread normal loads of the last step, N (left, right)
    'out',                  # (nw, O_SIZE) per-wheelset outputs, layout O_*
])
State.__doc__ = 'The integrated state and the outputs of the last step.'

# Work: each field with its shape, in the dimensions n (coordinates), m (constraints), nw
# (wheelsets), nb (bodies), 'fields' (N_MODEL_FIELDS), 'result' (R_SIZE), 'out' (O_SIZE), 'nr'
# (1 + nw right-hand sides) and 'ncol' (nr + 3); allocated from this list by Model.new_work
WORK_LAYOUT = (
    ('M', ('n', 'n')),              # mass matrix
    ('D', ('n', 'n')),              # secant damping (creep, flange)
    ('K', ('n', 'n')),              # flange and yaw-restraint stiffness
    ('Q', ('n',)),                  # generalised forces
    ('C', ('m', 'n')),              # constraint Jacobian C_q
    ('Qd', ('m',)),                 # Q_d
    ('Bq', ('nw', 'n')),            # generalised force of a unit brake torque
    ('nmap', ('nw', 2, 2)),         # normal loads -> constraint forces on (z, roll)
    ('R', ('nb', 3, 3)),            # rotation
    ('Ra', ('nb', 3, 3)),           # rotation of the attachment frame
    ('E', ('nb', 3, 3)),            # angular-velocity map
    ('Gb', ('nb', 3, 3)),           # angular-velocity map, body axes
    ('gdr', ('nb', 3)),             # d(Gb)/dt @ rates
    ('omega', ('nb', 3)),           # angular velocity, rad/s
    ('omega_a', ('nb', 3)),         # angular velocity of the attachment frame, rad/s
    ('vals', ('nw', 'fields')),     # contact table look-up
    ('dz', ('nw', 5)),
    ('dphi', ('nw', 5)),
    ('vec', (8, 3)),                # scratch vectors
    ('jac', (3, 6)),                # scratch: point Jacobian
    ('S', (3, 6)),                  # scratch: creep map
    ('result', ('result',)),        # scratch: result of one contact
    # the contact table look-up in vals/dz/dphi: its (lateral displacement to the track, yaw)
    # and its clamp flag, NaN when none; a look-up at the same point is not repeated (the
    # projection's look-up at the end of a step is the next assembly's)
    ('tkey', ('nw', 3)),
    # storage of the velocity update (integrator._velocity_update): per body block the
    # right-hand sides Q, the unit torques of the brakes acting on the body (at most one per
    # wheelset), the body's own constraint rows (at most three: two contact constraints and a
    # fixed pitch)
    ('X', ('n', 'ncol')),
    ('blk', (6, 6)),
    ('schur', ('m', 'm')),
    ('lam', ('m', 'nr')),
    ('acc', ('n', 'nr')),
    ('tau', ('nw',)),
    ('delassus', ('nw', 'nw')),
    ('bvec', ('nw',)),
    # storage of the projection (model_assembly.project_dependent)
    ('pC', ('m', 'n')),
    ('pX', ('n', 3)),
    ('pS', ('m', 'm')),
    ('pmu', ('m', 1)),
    ('rot', (4, 3, 3)),
    ('rvec', (1, 3)),
    # two states' storage: the start of a step and a trial state (integrator.py)
    ('sq', ('n',)),
    ('su', ('n',)),
    ('sloads', ('nw', 2)),
    ('sout', ('nw', 'out')),
    ('tq', ('n',)),
    ('tu', ('n',)),
    ('tloads', ('nw', 2)),
    ('tout', ('nw', 'out')),
    ('uk', ('n',)),
    ('Q2', ('n',)),
)
WORK_FIELDS = tuple(name for name, _ in WORK_LAYOUT)

# --- the bundles: ModelData, Commands and Work are the arrays a kernel takes as one argument (a
# numba StructRef when compiled, a namedtuple without numba; bundle.py says why)
_MODEL_DATA_DOC = 'Topology and constants of a model, in arrays (see MODEL_DATA_FIELDS).'
_COMMANDS_DOC = 'Inputs of a step (arrays, changed in place between steps; see COMMANDS_FIELDS).'
_WORK_DOC = 'Preallocated storage of one assembly of Eq. (4) (see WORK_FIELDS).'
if JIT_ENABLED:
    class ModelDataType(BundleType):
        """numba type of :class:`ModelData`."""

    class ModelData(ArrayBundle):
        """Topology and constants of a model, in arrays (MODEL_DATA_FIELDS)."""

    class WorkType(BundleType):
        """numba type of :class:`Work`."""

    class Work(ArrayBundle):
        """Preallocated storage of one assembly of Eq. (4) (WORK_FIELDS)."""

    class CommandsType(BundleType):
        """numba type of :class:`Commands`."""

    class Commands(ArrayBundle):
        """Inputs of a step, changed in place between steps (COMMANDS_FIELDS)."""

    @njit
    def _new_commands(*arrays):
        return Commands(*uncounted(arrays))

    @njit
    def _new_model_data(*arrays):
        return ModelData(*uncounted(arrays))

    @njit
    def _new_work(*arrays):
        return Work(*uncounted(arrays))

    define_bundle(ModelData, ModelDataType, MODEL_DATA_FIELDS, _new_model_data)
    define_bundle(Work, WorkType, WORK_FIELDS, _new_work)
    define_bundle(Commands, CommandsType, COMMANDS_FIELDS, _new_commands)
else:
    Commands = namedtuple_bundle('Commands', COMMANDS_FIELDS, _COMMANDS_DOC)
    ModelData = namedtuple_bundle('ModelData', MODEL_DATA_FIELDS, _MODEL_DATA_DOC)
    Work = namedtuple_bundle('Work', WORK_FIELDS, _WORK_DOC)

# --- contact table fields: see model_table.py (geometry fields of contact_geometry.py plus
# the Hertz / Kalker fields per contact slot: 0 left tread, 1 right tread, 2/3 flanges)
T_Z = cg.F_Z
T_PHI = cg.F_ROLL

# --- per-wheelset outputs (State.out) --------------------------------------------------------
O_N = 0        # tread normal load left, right (N)
O_FX = 2       # longitudinal creep force left, right (N, along the rolling direction)
O_FY = 4       # lateral creep force left, right (N)
O_NF = 6       # flange normal force left, right (N)
O_GAP = 8      # flange gap left, right (m)
O_XI = 10      # creepages left (3), right (3): xi_x, xi_y (1), xi_sp (1/m)
O_R = 16       # rolling radius left, right (m)
O_TB = 18      # brake torque acting (N m, magnitude)
O_SLIP = 19    # slip ratio (V - omega r) / v_ref
O_DELTA = 20   # contact angle left, right (rad)
O_FVEC = 22    # total contact force on the wheel, track axes: left xyz, right xyz (N)
O_POWER = 28   # frictional power of the contact, left, right (W, >= 0: creep force . slip)
O_TRACK_X = 30  # x of the tread contact point in the track frame (the model's x), left,
               # right (m); the track coordinate (wheelset 0 starts at 0) is this - P[P_XORIGIN]
O_MU = 32      # friction coefficient mu0 the contact used, left, right (1)
O_SIZE = 34

# result slots of one creep contact (creep_contact)
R_FORCE = 0    # force on the wheel, track axes (3), N
R_FX = 3       # along the rolling direction t1, N
R_FY = 4       # along t2 = n x t1, N
R_POWER = 5    # frictional power, W
R_SIZE = 6

# step status codes
ST_OK = 0
ST_NONFINITE = 1
ST_TABLE_RANGE = 2

# m/s^2 (rad/s^2 for roll): bound of the constraints' curvature term Q_d (see
# wheelset_constraints)
QD_LIMIT = 50.0
