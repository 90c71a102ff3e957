"""The state side of :class:`~.simulation.Simulation`: the snapshots it gives.

The snapshots (:class:`WheelsetState`, :class:`BodyState`) and the accessors that build them
from the state vectors and the per-wheelset outputs (``State.out``, slots ``model.O_*``).

Everything is SI, in the track frame (x forward, y left, z up).
"""
from dataclasses import dataclass

import numpy as np

from . import model as mdl

__all__ = ['BodyState', 'StateAccess', 'WheelsetSamples', 'WheelsetState', 'is_skid',
           'skid_flags', 'track_lateral_displacement', 'track_lateral_displacements']


@dataclass
class WheelsetState:
    """Snapshot of one wheelset (SI units, track frame; pairs are (left, right))."""

    index: int
    speed: float
    angular_velocity: float
    lateral_displacement: float
    yaw: float
    distance: float
    position: tuple
    orientation: tuple
    velocity: tuple
    angular_rates: tuple
    spin_angle: float
    normal_loads: tuple
    longitudinal_creep_forces: tuple
    lateral_creep_forces: tuple
    flange_forces: tuple
    flange_contact: tuple
    flange_gaps: tuple
    contact_forces: tuple
    rolling_radii: tuple
    contact_angles: tuple
    creepages: tuple
    brake_torque: float
    brake_torque_command: float
    traction_torque: float
    slip_ratio: float
    skid: bool
    friction_coefficients: tuple = (0.0, 0.0)
    frictional_power: tuple = (0.0, 0.0)
    contact_track_x: tuple = (0.0, 0.0)
    # the WSP plant (brake_actuator.py, speed_sensor.py)
    brake_cylinder_pressure: float = 0.0   # Pa gauge (0 with brake.actuator 'torque')
    brake_air_used: float = 0.0            # m^3 free air (101 325 Pa) since start / reset
    sensor_angular_velocity: float = 0.0   # rad/s, the tooth-wheel sensor's last sample
    sensor_pulse_count: int = 0            # cumulative sensor edges at the last sample


@dataclass
class BodyState:
    """Snapshot of a rigid body other than a wheelset (frame, bogie frame, car body).

    SI units, track frame. ``orientation`` = (roll, pitch, yaw) of
    ``R = Rz(yaw) Rx(roll) Ry(pitch)`` (the wheelsets' convention); ``angular_rates`` are their
    time derivatives.
    """

    name: str
    position: tuple
    orientation: tuple
    velocity: tuple
    angular_rates: tuple


def track_lateral_displacement(y, x, P):
    """Return a body's lateral displacement (m) from the track centreline at travel position x.

    ``y``: its lateral coordinate, m; ``P``: the model's scalar constants (the centreline's
    shift, ``model.track_shift``). What the lateral_displacement topic and CSV column give.
    """
    return float(y - mdl.track_shift(x, P)[0])


def track_lateral_displacements(y, x, P):
    """Return :func:`track_lateral_displacement` of arrays y, x (m,) of m: (m,), m."""
    return np.asarray(y, dtype=float) - mdl.track_shifts(np.ascontiguousarray(x, dtype=float), P)


def skid_flags(slip_ratio, speed, params):
    """Return whether a wheelset skids, element by element (floats or arrays alike).

    Its slip ratio is above ``skid_slip_threshold`` while its speed (m/s) is above
    ``adhesion.reference_speed_min``: below that speed the slip ratio says nothing.
    """
    return ((slip_ratio > params['skid_slip_threshold'])
            & (speed > params['adhesion.reference_speed_min']))


def is_skid(slip_ratio, speed, params):
    """Return True if a wheelset skids (the ``skid`` of its state; :func:`skid_flags`)."""
    return bool(skid_flags(slip_ratio, speed, params))


class StateAccess:
    """Snapshots of the state of :class:`~.simulation.Simulation` (a mixin).

    It reads ``state``, ``model``, ``commands``, ``plant``, ``params``, ``x0`` and
    ``_traction``.
    """

    @property
    def wheelsets(self):
        """List of :class:`WheelsetState` snapshots, index 0 = leading wheelset."""
        return [self._wheelset_state(i) for i in range(self.num_wheelsets)]

    def wheelset_arrays(self):
        """Return the fields of :attr:`wheelsets` a sampler reads each tick, as arrays (copies).

        Index 0 = leading wheelset. ``speed``, ``angular_velocity``, ``position_x`` (track
        frame, m), ``slip_ratio``, ``brake_torque`` and the plant's
        ``brake_cylinder_pressure``, ``brake_air_used``, ``sensor_angular_velocity``: (nw,);
        ``normal_loads``, ``longitudinal_creep_forces``, ``friction_coefficients``,
        ``frictional_power``: (nw, 2), (left, right). The same numbers as the snapshots, for
        the cost of a few array copies instead of one snapshot object per wheelset: one sample
        of :class:`WheelsetSamples`.
        """
        samples = WheelsetSamples(self)
        samples.take()
        return {name: value[0] for name, value in samples.arrays().items()}

    def wheelset_samples(self):
        """Return a new :class:`WheelsetSamples` of this simulation (no sample taken yet)."""
        return WheelsetSamples(self)

    def _wheelset_state(self, i):
        # the arrays as Python floats in one call each (a snapshot is taken at every publish
        # and every sample: float() of each numpy element costs more than the rest)
        b = mdl.NQB * i
        q = self.state.q[b:b + mdl.NQB].tolist()
        u = self.state.u[b:b + mdl.NQB].tolist()
        o = self.state.out[i].tolist()
        pair = lambda k: (o[k], o[k + 1])  # noqa: E731
        V = u[mdl.IX]
        slip = o[mdl.O_SLIP]
        nf = pair(mdl.O_NF)
        x_origin = float(self.model.P[mdl.P_XORIGIN])   # track x = 0: wheelset 0's start
        return WheelsetState(
            index=i,
            speed=V,
            angular_velocity=u[mdl.ISPIN],
            # from the (possibly shifted) track centreline, as the lateral_displacement topic
            # and CSV column define it
            lateral_displacement=track_lateral_displacement(q[mdl.IY], q[mdl.IX], self.model.P),
            yaw=q[mdl.IYAW],
            distance=float(q[mdl.IX] - self.x0[i]),
            position=tuple(q[0:3]),
            orientation=(q[mdl.IROLL], q[mdl.ISPIN], q[mdl.IYAW]),
            velocity=tuple(u[0:3]),
            angular_rates=(u[mdl.IROLL], u[mdl.ISPIN], u[mdl.IYAW]),
            spin_angle=q[mdl.ISPIN],
            normal_loads=pair(mdl.O_N),
            longitudinal_creep_forces=pair(mdl.O_FX),
            lateral_creep_forces=pair(mdl.O_FY),
            flange_forces=nf,
            flange_contact=(nf[0] > 0.0, nf[1] > 0.0),
            flange_gaps=pair(mdl.O_GAP),
            contact_forces=(tuple(o[mdl.O_FVEC:mdl.O_FVEC + 3]),
                            tuple(o[mdl.O_FVEC + 3:mdl.O_FVEC + 6])),
            rolling_radii=pair(mdl.O_R),
            contact_angles=pair(mdl.O_DELTA),
            creepages=(tuple(o[mdl.O_XI:mdl.O_XI + 3]), tuple(o[mdl.O_XI + 3:mdl.O_XI + 6])),
            brake_torque=o[mdl.O_TB],
            brake_torque_command=float(self.commands.brake_torque[i]),
            traction_torque=float(self._traction[i]),
            slip_ratio=slip,
            skid=is_skid(slip, V, self.params),
            friction_coefficients=pair(mdl.O_MU),
            frictional_power=pair(mdl.O_POWER),
            contact_track_x=(o[mdl.O_TRACK_X] - x_origin, o[mdl.O_TRACK_X + 1] - x_origin),
            **self.plant.wheelset_outputs(i),
        )

    def body_state(self, name):
        """Return the :class:`BodyState` of the body called ``name``.

        ``frame``, ``bogie_<j>``, ``car_body``; see ``model.body_names``.
        """
        b = mdl.NQB * self.model.body_index(name)
        q, u = self.state.q, self.state.u
        return BodyState(name=name,
                         position=tuple(float(v) for v in q[b:b + 3]),
                         orientation=(float(q[b + mdl.IROLL]), float(q[b + mdl.ISPIN]),
                                      float(q[b + mdl.IYAW])),
                         velocity=tuple(float(v) for v in u[b:b + 3]),
                         angular_rates=(float(u[b + mdl.IROLL]), float(u[b + mdl.ISPIN]),
                                        float(u[b + mdl.IYAW])))

    @property
    def bogies(self):
        """Bogie frames of the four-axle vehicle (index 0 = leading), :class:`BodyState`.

        Empty for the paper's models (their bogie is ``body_state('frame')``).
        """
        return [self.body_state(n) for n in self.model.body_names if n.startswith('bogie_')]

    @property
    def car_body(self):
        """The car body of the four-axle vehicle (:class:`BodyState`), None otherwise."""
        return self.body_state('car_body') if 'car_body' in self.model.body_names else None

    def _sprung_body(self):
        names = self.model.body_names
        return 'car_body' if 'car_body' in names else 'frame'

    def sprung_body_index(self):
        """Return the index of the frame's body (the sprung mass; the four-axle car body)."""
        return self.model.body_index(self._sprung_body())

    def frame_lateral_displacement(self):
        """Return the lateral displacement of the frame from the track centreline, m.

        The frame is the sprung mass; the car body of the four-axle vehicle.
        """
        q, _ = self.frame_state()
        return track_lateral_displacement(q[mdl.IY], q[mdl.IX], self.model.P)

    def frame_state(self):
        """Return the position and velocity of the frame: (q[6], u[6]).

        The frame is the sprung mass; the car body of the four-axle vehicle.
        """
        b = mdl.NQB * self.sprung_body_index()
        return self.state.q[b:b + 6].copy(), self.state.u[b:b + 6].copy()


class WheelsetSamples:
    """The state of a simulation at many instants, for a few array copies each.

    :meth:`take` copies the state vectors, the per-wheelset outputs and the plant's states
    as they are (one array copy each); :meth:`arrays` gives the fields of
    :meth:`StateAccess.wheelset_arrays` of every sample, sample axis first, derived once in
    whole-array operations; :meth:`stacked` the copies themselves (the offline record's
    columns, ``analysis.sampling``). A sampler that reads every tick of a long run (the WSP
    test: every 10 ms of a stop) thus pays for the field extraction once.
    """

    def __init__(self, sim):
        self._sim = sim
        self.num_wheelsets = sim.num_wheelsets
        self._end = mdl.NQB * self.num_wheelsets   # the wheelsets' coordinates come first
        self._time, self._x0, self._q, self._u, self._out = [], [], [], [], []
        self._actuator, self._sensor = [], []

    def __len__(self):
        """Return the number of samples taken."""
        return len(self._time)

    def take(self):
        """Sample now; return the wheelsets' forward speeds (nw,) of this sample, m/s (a view)."""
        sim = self._sim
        state = sim.state
        self._time.append(sim.time)
        self._x0.append(sim.x0)   # replaced, never changed in place, by a reset
        u = state.u.copy()
        self._q.append(state.q.copy())
        self._u.append(u)
        self._out.append(state.out.copy())
        actuator, sensor = sim.plant.state_copies()
        self._actuator.append(actuator)
        self._sensor.append(sensor)
        return u[mdl.IX:self._end:mdl.NQB]

    def stacked(self):
        """Return the copies stacked, sample axis first (n may be 0).

        ``time`` (n,) s; ``x0`` (n, nw) the wheelsets' start x the distances count from, m;
        ``q``, ``u`` (n, nq); ``out`` (n, nw, O_SIZE); ``actuator_state``, ``sensor_state``
        (n, nw, slots) for ``Plant.outputs_of``.
        """
        lists = {'time': self._time, 'x0': self._x0, 'q': self._q, 'u': self._u,
                 'out': self._out, 'actuator_state': self._actuator,
                 'sensor_state': self._sensor}
        if self._time:
            return {name: np.array(rows) for name, rows in lists.items()}
        sim = self._sim
        now = {'time': (), 'x0': sim.x0, 'q': sim.state.q, 'u': sim.state.u,
               'out': sim.state.out, 'actuator_state': sim.plant.data.AS,
               'sensor_state': sim.plant.data.SS}
        return {name: np.empty((0, *np.shape(value))) for name, value in now.items()}

    def arrays(self):
        """Return the samples as the fields of ``wheelset_arrays``, sample axis first.

        (n, nw) and, for the pairs, (n, nw, 2); n may be 0.
        """
        s = self.stacked()
        q, u, out, end = s['q'], s['u'], s['out'], self._end
        arrays = {'speed': u[:, mdl.IX:end:mdl.NQB],
                  'angular_velocity': u[:, mdl.ISPIN:end:mdl.NQB],
                  'position_x': q[:, mdl.IX:end:mdl.NQB], 'slip_ratio': out[:, :, mdl.O_SLIP],
                  'brake_torque': out[:, :, mdl.O_TB]}
        for name, slot in (('normal_loads', mdl.O_N), ('longitudinal_creep_forces', mdl.O_FX),
                           ('friction_coefficients', mdl.O_MU),
                           ('frictional_power', mdl.O_POWER)):
            arrays[name] = out[:, :, slot:slot + 2]
        plant = self._sim.plant.outputs_of(s['actuator_state'], s['sensor_state'])
        for name in ('brake_cylinder_pressure', 'brake_air_used', 'sensor_angular_velocity'):
            arrays[name] = plant[name]
        return arrays
