"""The Python API of the numeric core: :class:`Simulation` (see ../shared/DESIGN.md).

>>> sim = Simulation.from_params_file('config/single_wheelset_bogie.yaml',
...                                   overrides={'initial_speed': 25.0})
>>> sim.set_brake_torque(0, 25_000.0)
>>> sim.advance(1.0)
>>> sim.wheelsets[0].speed

Everything is SI, in the track frame (x forward, y left, z up).
"""
from dataclasses import dataclass
import math
import time as _time

import numpy as np

from . import model as mdl
from .adhesion import RailAdhesion, adhesion_after_step, adhesion_before_step
from .brake import brake_torque_from_shoe_force, shoe_friction_karwatzki
from .errors import ConfigError, SimulationError
from .integrator import AdaptiveIntegrator, FixedStepIntegrator, run_fixed_steps_bound
from .model import Model, copy_state
from .params import PARAMETERS, load_params_file, resolve_params, validate_value
from .plant import Plant
from .stability import check_fixed_step

__all__ = ['Simulation', 'WheelsetState', 'BodyState', 'Model']

# Command limits: those of the parameters that schedule the same commands (one place each).
_MAX_BRAKE_TORQUE = PARAMETERS['brake_schedule.torques'].max            # N m
_LATERAL_FORCE_RANGE = (PARAMETERS['disturbance.lateral_force'].min,
                        PARAMETERS['disturbance.lateral_force'].max)     # N
_MU_RANGE = (PARAMETERS['friction_coefficient'].min, PARAMETERS['friction_coefficient'].max)
# N: the shoe force that gives the brake torque limit at the lowest shoe friction and the
# largest wheel radius would be far above any brake; 1 MN bounds a brake cylinder's output
_MAX_SHOE_FORCE = 1e6

_STATUS_TEXT = {
    mdl.ST_NONFINITE: 'non-finite state (numerical blow-up)',
    mdl.ST_TABLE_RANGE: 'wheelset left the contact table (|lateral displacement| > 15 mm or '
                        '|yaw| > 80 mrad: flange climbing, derailment or a blow-up)',
}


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
    """Snapshot of a rigid body other than a wheelset (frame, bogie frame, car body): SI units,
    track frame. ``orientation`` = (roll, pitch, yaw) of ``R = Rz(yaw) Rx(roll) Ry(pitch)``
    (the wheelsets' convention); ``angular_rates`` are their time derivatives."""

    name: str
    position: tuple
    orientation: tuple
    velocity: tuple
    angular_rates: tuple


class Simulation:
    """A running bogie simulation (see the module docstring and DESIGN.md).

    Parameters
    ----------
    params : dict
        Flat parameter dict (names of :data:`params.PARAMETERS`); missing names take defaults.
    """

    def __init__(self, params=None):
        self.params = resolve_params(params)
        p = self.params
        self.model = Model(p)
        self.num_wheelsets = self.model.nw
        self.dt = 1.0 / p['physics_rate']
        self.time_offset = 0.0
        self._wall_cost = 0.0
        self._mu = self._expand_mu(p['friction_coefficient'])
        nw = self.num_wheelsets
        # brake actuators and tooth-wheel sensors, stepped inside the compiled loop
        self.plant = Plant(p, nw, self.dt, [mdl.NQB * i + mdl.IX for i in range(nw)],
                           [mdl.NQB * i + mdl.ISPIN for i in range(nw)])
        self._init_run()
        if p['integrator'] != 'adaptive':
            # the suspension is explicit in the fixed step: refuse a rate it would blow up at
            # (once, at construction: reset() keeps the parameters)
            check_fixed_step(self.model, self.state, p['physics_rate'],
                             2 if p['integrator'] == 'extrapolated' else 1)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_params(cls, params):
        return cls(params)

    @classmethod
    def from_params_file(cls, path, overrides=None):
        """Load a ROS 2 parameter file (``config/*.yaml``) and apply ``overrides``."""
        params = load_params_file(str(path))
        for name, value in (overrides or {}).items():
            params[name] = validate_value(name, value)
        return cls(params)

    def _expand_mu(self, mu):
        mu = list(mu)
        if len(mu) == 1:
            mu = mu * self.num_wheelsets
        return np.array(mu, dtype=float)

    def _init_run(self):
        p = self.params
        nw = self.num_wheelsets
        self.state = self.model.initial_state(p['initial_speed'])
        self.x0 = self.state.q[[mdl.NQB * i for i in range(nw)]].copy()
        self.commands = self.model.new_commands()
        self.commands.friction_coefficient[:] = self._mu[:, None]
        # adhesion along the track and in time (adhesion.py); the step's contact x (O_TRACK_X)
        # is the model's x, so the zones are shifted by the model x of track x = 0 (wheelset
        # 0's start, P_XORIGIN: 0.9 m on the two-wheelset bogie)
        self.adhesion = RailAdhesion(p, nw, origin=float(self.model.P[mdl.P_XORIGIN]))
        self.adhesion.base_mu[:] = self._mu
        self._brake_torque = np.zeros(nw)
        self._shoe_force = np.full(nw, -1.0)  # < 0: brake given as torque
        self._traction = np.zeros(nw)
        self._lateral_held = np.zeros(nw)
        self._pulses = []  # (t_start, t_end, wheelset, force)
        if p['disturbance.time'] >= 0.0 and p['disturbance.lateral_force'] != 0.0:
            t0 = p['disturbance.time']
            self._pulses.append((t0, t0 + p['disturbance.duration'], p['disturbance.wheelset'],
                                 p['disturbance.lateral_force']))
        # scheduled torques, or pressure demands for a pneumatic brake (brake_actuator.py)
        values = p['brake_schedule.pressures' if self.plant.pneumatic
                   else 'brake_schedule.torques']
        events = sorted(zip(p['brake_schedule.times'], p['brake_schedule.wheelsets'], values,
                            strict=True))
        self._schedule = list(events)
        self._fault_time = p['fault_injection_time']   # testing aid; < 0: off
        self._steps = 0
        self.fault = None
        if p['integrator'] == 'adaptive':
            self._integrator = AdaptiveIntegrator(self.model, rtol=p['adaptive_tolerance'],
                                                  h_max=self.dt)
        else:
            order = 2 if p['integrator'] == 'extrapolated' else 1
            self._integrator = FixedStepIntegrator(self.model, self.dt, order,
                                                   plant=self.plant.data)
        # consistent normal loads before the first step: one evaluation at rest forces
        self._settle_normal_loads()
        self.plant.reset(self.state.q)     # cylinders empty, sensors start at t = 0

    def _settle_normal_loads(self):
        """Consistent normal loads before the first step: three evaluations of Eq. (4) at
        rest (a step of 1e-9 s), each with the loads of the previous one."""
        self._apply_commands(0.0)
        loads = self.state.tread_normal_loads.copy()
        for _ in range(3):
            s = copy_state(self.state)
            s.tread_normal_loads[:] = loads
            run_fixed_steps_bound(1, 1, 1e-9, self.model.data, self.commands, s,
                                  self._integrator.work, self.plant.data, 0.0,
                                  self.adhesion.data_off)
            loads[:] = s.tread_normal_loads
        self.state.tread_normal_loads[:] = loads
        self.state.out[:] = s.out
        # the friction available at the start positions (zones, schedule at t = 0): in the
        # commands of the first step and in the outputs before it (ws.friction_coefficients)
        out = self.state.out
        adhesion_before_step(self.adhesion.data, out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2], 0.0,
                             self.commands.friction_coefficient, self.commands.falling_friction)
        out[:, mdl.O_MU:mdl.O_MU + 2] = self.commands.friction_coefficient

    # ------------------------------------------------------------------ commands
    def _check_ws(self, i):
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.num_wheelsets):
            raise ValueError(f'no wheelset {i!r} (model has {self.num_wheelsets})')

    @staticmethod
    def _finite(name, value, lo=None, hi=None):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f'{name}: {value} is not finite')
        if lo is not None and value < lo:
            raise ValueError(f'{name}: {value} is below {lo}')
        if hi is not None and value > hi:
            raise ValueError(f'{name}: {value} is above {hi}')
        return value

    def _torque_actuated(self, what, value):
        """A torque or shoe-force command on a pneumatic brake: 0 is accepted (nothing to
        release: the cylinder makes the torque), anything else is refused."""
        if self.plant.pneumatic and value != 0.0:
            raise ValueError(f"{what}: the brake actuator is 'pneumatic' (give a pressure "
                             'demand: set_brake_pressure_demand)')

    def set_brake_torque(self, i, torque):
        """Brake torque magnitude on wheelset i (N m, >= 0); it opposes the rotation
        (brake.actuator 'torque')."""
        self._check_ws(i)
        value = self._finite('brake torque', torque, 0.0, _MAX_BRAKE_TORQUE)
        self._torque_actuated('brake torque', value)
        self._brake_torque[i] = value
        self._shoe_force[i] = -1.0

    def set_brake_shoe_force(self, i, force):
        """Brake shoe force F_B on wheelset i (N, >= 0); torque by the paper's Eq. 1
        (brake.actuator 'torque')."""
        self._check_ws(i)
        value = self._finite('brake shoe force', force, 0.0, _MAX_SHOE_FORCE)
        self._torque_actuated('brake shoe force', value)
        self._shoe_force[i] = value

    def set_brake_pressure_demand(self, i, pressure):
        """Brake cylinder pressure demand of wheelset i (Pa gauge, 0 <= p <=
        brake.supply_pressure; brake.actuator 'pneumatic'). The cylinder follows it through
        its dead time and fill / vent dynamics unless a valve is energised."""
        self.plant.actuators.set_pressure_demand(i, pressure)

    def set_hold_valve(self, i, on):
        """Energise (True) or release the hold valve of wheelset i: the inlet closes and the
        cylinder pressure stays (brake.actuator 'pneumatic')."""
        self.plant.actuators.set_hold_valve(i, on)

    def set_dump_valve(self, i, on):
        """Energise (True) or release the dump valve of wheelset i: the cylinder vents to
        atmosphere whatever the demand (brake.actuator 'pneumatic')."""
        self.plant.actuators.set_dump_valve(i, on)

    def release_brakes(self):
        """Every brake command to zero, whatever the actuator (torques and shoe forces; or
        pressure demands, with the valves released): what a watchdog does."""
        self._brake_torque[:] = 0.0
        self._shoe_force[:] = -1.0
        if self.plant.pneumatic:
            for i in range(self.num_wheelsets):
                self.plant.actuators.set_pressure_demand(i, 0.0)
                self.plant.actuators.set_hold_valve(i, False)
                self.plant.actuators.set_dump_valve(i, False)

    def set_sensor_dropout(self, i, on):
        """Testing aid: wheelset i's speed sensor signal lost (True) or back (False)."""
        self.plant.sensors.set_dropout(i, on)

    def set_traction_torque(self, i, torque):
        """Traction torque on wheelset i (N m, signed; positive drives forward)."""
        self._check_ws(i)
        self._traction[i] = self._finite('traction torque', torque, -_MAX_BRAKE_TORQUE,
                                         _MAX_BRAKE_TORQUE)

    def set_lateral_force(self, i, force):
        """External lateral force on wheelset i (N, + = left), held until changed."""
        self._check_ws(i)
        self._lateral_held[i] = self._finite('lateral force', force, *_LATERAL_FORCE_RANGE)

    def apply_lateral_force(self, i, force, duration):
        """Lateral force pulse on wheelset i (N) from now for ``duration`` seconds."""
        self._check_ws(i)
        force = self._finite('lateral force', force, *_LATERAL_FORCE_RANGE)
        duration = self._finite('duration', duration, 0.0)
        t = self._local_time
        self._pulses.append((t, t + duration, i, force))

    def set_friction_coefficient(self, mu, wheelset=None):
        """Wheel-rail friction coefficient (mu0): one value for all wheelsets or for
        ``wheelset``, or a sequence with one value per wheelset. It is a parameter, not a
        command: :meth:`reset` keeps it."""
        if wheelset is None and isinstance(mu, (list, tuple, np.ndarray)):
            values = [self._finite('friction coefficient', v, *_MU_RANGE) for v in mu]
            if len(values) not in (1, self.num_wheelsets):
                raise ValueError(f'friction coefficient: give 1 or {self.num_wheelsets} values')
            self._mu[:] = values if len(values) > 1 else values[0]
        else:
            value = self._finite('friction coefficient', mu, *_MU_RANGE)
            if wheelset is None:
                self._mu[:] = value
            else:
                self._check_ws(wheelset)
                self._mu[wheelset] = value
        self.params['friction_coefficient'] = [float(v) for v in self._mu]
        self.commands.friction_coefficient[:] = self._mu[:, None]
        self.adhesion.base_mu[:] = self._mu
        self.adhesion.override_schedule(self._local_time)   # the latest change wins

    def set_adhesion_parameters(self, changes):
        """Change adhesion zones or the cleaning energy while running: ``changes`` maps
        names of :data:`.adhesion.RUNTIME_PARAMETERS` to values, checked together with the
        rest (ConfigError, one line: nothing changes). The rails start uncleaned."""
        self.adhesion, accepted = self.adhesion.with_changes(self.params, changes)
        self.params.update(accepted)

    def inject_fault(self):
        """Testing aid: make the state non-finite, so the next step halts with a
        SimulationError (parameter ``fault_injection``); :meth:`reset` recovers."""
        self.state.u[mdl.IX] = math.nan

    # ------------------------------------------------------------------ time
    @property
    def _local_time(self):
        return self._steps * self.dt

    @property
    def time(self):
        """Simulation time, s. It keeps increasing across :meth:`reset`."""
        return self.time_offset + self._local_time

    @property
    def steps(self):
        return self._steps

    @property
    def last_step_cost(self):
        """Wall time of the last physics step, s."""
        return self._wall_cost

    def _apply_commands(self, t):
        """Scheduled events and pulses due at local time t -> kernel command arrays."""
        if 0.0 <= self._fault_time <= t + 1e-12:
            self._fault_time = -1.0
            self.inject_fault()
        while self._schedule and self._schedule[0][0] <= t + 1e-12:
            _, w, value = self._schedule.pop(0)
            targets = range(self.num_wheelsets) if w < 0 else [w]
            for k in targets:
                if self.plant.pneumatic:
                    self.plant.actuators.set_pressure_demand(k, value)
                else:
                    self._brake_torque[k] = value
                    self._shoe_force[k] = -1.0
        c = self.commands
        c.traction_torque[:] = self._traction
        c.lateral_force[:] = self._lateral_held
        # drop pulses that are over: a long run with many pulses must not slow down or grow
        self._pulses = [pl for pl in self._pulses if t + 1e-12 < pl[1]]
        for (t0, t1, w, f) in self._pulses:
            if t0 <= t + 1e-12 < t1:
                c.lateral_force[w] += f
        for i in range(self.num_wheelsets):
            if self._shoe_force[i] >= 0.0:
                c.brake_torque[i] = self._shoe_torque(i, self._shoe_force[i])
            else:
                c.brake_torque[i] = self._brake_torque[i]

    def _shoe_torque(self, i, force):
        p = self.params
        if p['brake.shoe_friction_law'] == 'karwatzki':
            speed = abs(self.state.u[mdl.NQB * i + mdl.IX])
            mu_b = shoe_friction_karwatzki(force, speed)
        else:
            mu_b = p['brake.shoe_friction']
        return brake_torque_from_shoe_force(force, mu_b, p['wheel_radius'])

    def _next_event_steps(self):
        """Steps until the next scheduled change (brake event or pulse edge)."""
        t = self._local_time
        edges = [e[0] for e in self._schedule] + [self._fault_time]
        for (t0, t1, _, _) in self._pulses:
            edges += [t0, t1]
        ahead = [e for e in edges if e > t + 1e-12]
        if not ahead:
            return None
        return max(1, int(math.ceil((min(ahead) - t) / self.dt - 1e-9)))

    def _raise_fault(self, status):
        cause = _STATUS_TEXT.get(status, f'kernel status {status}')
        if status == mdl.ST_TABLE_RANGE:
            # which wheelset, and where: lateral displacement or yaw beyond the table
            # (the wheelset nearest the edge: the step may have crossed it in an intermediate
            # evaluation and ended just inside)
            meta = self.model.table_meta
            y_max, yaw_max = -meta[0], -meta[3]
            worst = None
            for i in range(self.num_wheelsets):
                b = mdl.NQB * i
                y = float(self.state.q[b + mdl.IY]
                          - mdl.track_shift(self.state.q[b + mdl.IX], self.model.P)[0])
                yaw = float(self.state.q[b + mdl.IYAW])
                reach = max(abs(y) / y_max, abs(yaw) / yaw_max)
                if not (worst is not None and worst[0] >= reach):   # NaN counts as worst
                    worst = (reach, i, y, yaw)
            _, i, y, yaw = worst
            cause += f'; wheelset {i}: y = {1e3 * y:.2f} mm, yaw = {1e3 * yaw:.2f} mrad'
            slip = float(self.state.out[i, mdl.O_SLIP])
            if abs(yaw) / yaw_max >= abs(y) / y_max and slip > self.params['skid_slip_threshold']:
                # a sliding contact gives almost no yaw restraint, and the wheelset's weight on
                # the coned treads a negative yaw stiffness: the yaw grows exponentially
                cause += (' - yaw divergence of a sliding wheelset (locked wheels give no '
                          'creep yaw restraint; see frame.yaw_stiffness)')
        self.fault = SimulationError(cause, self.time)
        raise self.fault

    def _solver_fault(self, exc):
        """The SimulationError for an exception of the linear solve (kept in ``fault``)."""
        if not (np.all(np.isfinite(self.state.q)) and np.all(np.isfinite(self.state.u))):
            cause = _STATUS_TEXT[mdl.ST_NONFINITE]   # NaN/inf reached the solver
        else:
            cause = f'linear solve failed ({exc})'
        self.fault = SimulationError(cause, self.time)
        return self.fault

    def step(self):
        """One physics step of ``dt``. Raises SimulationError on a numerical fault."""
        if self.fault is not None:
            raise self.fault
        t_wall = _time.perf_counter()
        self._apply_commands(self._local_time)
        try:
            if isinstance(self._integrator, AdaptiveIntegrator):
                # the plant and the adhesion hooks at the physics step around the adaptive
                # sub-steps (the same kernels)
                self.plant.before_step(self.dt, self.state.u, self.state.q,
                                       self.commands.brake_torque)
                out = self.state.out
                adh = self.adhesion.data
                adhesion_before_step(adh, out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2],
                                     self._local_time, self.commands.friction_coefficient,
                                     self.commands.falling_friction)
                st = self._integrator.advance_to(self.state, self.commands, self._local_time,
                                                 self._local_time + self.dt)
                out = self.state.out
                adhesion_after_step(adh, out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2],
                                    out[:, mdl.O_POWER:mdl.O_POWER + 2], self.dt)
                self.plant.after_step(self.dt, self.state.q)
            else:
                st = self._integrator.step(self.state, self.commands, self._local_time,
                                           self.adhesion.data)
        except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError) as exc:
            self._steps += 1
            raise self._solver_fault(exc) from None
        self._steps += 1
        self._wall_cost = _time.perf_counter() - t_wall
        if st != mdl.ST_OK:
            self._raise_fault(st)

    def advance(self, duration):
        """Advance by ``duration`` seconds (rounded to whole steps; ValueError if not a finite
        number >= 0)."""
        nsteps = int(round(self._finite('duration', duration, 0.0) / self.dt))
        if self.fault is not None:
            raise self.fault
        if isinstance(self._integrator, AdaptiveIntegrator):
            for _ in range(nsteps):
                self.step()
            return
        while nsteps > 0:
            self._apply_commands(self._local_time)
            chunk = nsteps
            nxt = self._next_event_steps()
            if nxt is not None:
                chunk = min(chunk, nxt)
            if (self.params['brake.shoe_friction_law'] == 'karwatzki'
                    and np.any(self._shoe_force >= 0.0)):
                chunk = 1  # the shoe friction depends on the speed: re-evaluate every step
            try:
                done, st = self._integrator.run(self.state, self.commands, chunk,
                                                self._local_time, self.adhesion.data)
            except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError) as exc:
                raise self._solver_fault(exc) from None
            self._steps += done
            nsteps -= done
            if st != mdl.ST_OK:
                self._raise_fault(st)

    def reset(self):
        """Back to the initial state; commands cleared. Simulation time keeps increasing."""
        self.time_offset = self.time
        self._mu = self._expand_mu(self.params['friction_coefficient'])
        self._init_run()

    # ------------------------------------------------------------------ outputs
    @property
    def wheelsets(self):
        """List of :class:`WheelsetState` snapshots, index 0 = leading wheelset."""
        return [self._wheelset_state(i) for i in range(self.num_wheelsets)]

    def _wheelset_state(self, i):
        q, u, o = self.state.q, self.state.u, self.state.out[i]
        b = mdl.NQB * i
        pair = lambda k: (float(o[k]), float(o[k + 1]))  # noqa: E731
        V = float(u[b + mdl.IX])
        slip = float(o[mdl.O_SLIP])
        nf = pair(mdl.O_NF)
        x_origin = float(self.model.P[mdl.P_XORIGIN])   # track x = 0: wheelset 0's start
        return WheelsetState(
            index=i,
            speed=V,
            angular_velocity=float(u[b + mdl.ISPIN]),
            # from the (possibly shifted) track centreline, as DESIGN.md defines it
            lateral_displacement=float(q[b + mdl.IY]
                                       - mdl.track_shift(q[b + mdl.IX], self.model.P)[0]),
            yaw=float(q[b + mdl.IYAW]),
            distance=float(q[b + mdl.IX] - self.x0[i]),
            position=tuple(float(v) for v in q[b:b + 3]),
            orientation=(float(q[b + mdl.IROLL]), float(q[b + mdl.ISPIN]),
                         float(q[b + mdl.IYAW])),
            velocity=tuple(float(v) for v in u[b:b + 3]),
            angular_rates=(float(u[b + mdl.IROLL]), float(u[b + mdl.ISPIN]),
                           float(u[b + mdl.IYAW])),
            spin_angle=float(q[b + mdl.ISPIN]),
            normal_loads=pair(mdl.O_N),
            longitudinal_creep_forces=pair(mdl.O_FX),
            lateral_creep_forces=pair(mdl.O_FY),
            flange_forces=nf,
            flange_contact=(nf[0] > 0.0, nf[1] > 0.0),
            flange_gaps=pair(mdl.O_GAP),
            contact_forces=(tuple(float(v) for v in o[mdl.O_FVEC:mdl.O_FVEC + 3]),
                            tuple(float(v) for v in o[mdl.O_FVEC + 3:mdl.O_FVEC + 6])),
            rolling_radii=pair(mdl.O_R),
            contact_angles=pair(mdl.O_DELTA),
            creepages=(tuple(float(v) for v in o[mdl.O_XI:mdl.O_XI + 3]),
                       tuple(float(v) for v in o[mdl.O_XI + 3:mdl.O_XI + 6])),
            brake_torque=float(o[mdl.O_TB]),
            brake_torque_command=float(self.commands.brake_torque[i]),
            traction_torque=float(self._traction[i]),
            slip_ratio=slip,
            skid=bool(slip > self.params['skid_slip_threshold']
                      and V > self.params['adhesion.reference_speed_min']),
            friction_coefficients=pair(mdl.O_MU),
            frictional_power=pair(mdl.O_POWER),
            contact_track_x=(float(o[mdl.O_TRACK_X]) - x_origin,
                             float(o[mdl.O_TRACK_X + 1]) - x_origin),
            **self.plant.wheelset_outputs(i),
        )

    def body_state(self, name):
        """:class:`BodyState` of the body called ``name`` (``frame``, ``bogie_<j>``,
        ``car_body``; see ``model.body_names``)."""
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
        """Bogie frames of the four-axle vehicle (index 0 = leading), :class:`BodyState`;
        empty for the paper's models (their bogie is ``body_state('frame')``)."""
        return [self.body_state(n) for n in self.model.body_names if n.startswith('bogie_')]

    @property
    def car_body(self):
        """The car body of the four-axle vehicle (:class:`BodyState`), None otherwise."""
        return self.body_state('car_body') if 'car_body' in self.model.body_names else None

    def _sprung_body(self):
        names = self.model.body_names
        return 'car_body' if 'car_body' in names else 'frame'

    def frame_lateral_displacement(self):
        """Lateral displacement of the frame (the sprung mass; the car body of the four-axle
        vehicle) from the track centreline, m."""
        q, _ = self.frame_state()
        return float(q[mdl.IY] - mdl.track_shift(q[mdl.IX], self.model.P)[0])

    def frame_state(self):
        """Position and velocity of the frame (the sprung mass; the car body of the four-axle
        vehicle): (q[6], u[6])."""
        b = mdl.NQB * self.model.body_index(self._sprung_body())
        return self.state.q[b:b + 6].copy(), self.state.u[b:b + 6].copy()


__all__ += ['ConfigError']
