"""The Python API of the numeric core: :class:`Simulation` (see doc/architecture.md).

>>> sim = Simulation.from_params_file('config/single_wheelset_bogie.yaml',
...                                   overrides={'initial_speed': 25.0})
>>> sim.set_brake_torque(0, 25_000.0)
>>> sim.advance(1.0)
>>> sim.wheelsets[0].speed

Everything is SI, in the track frame (x forward, y left, z up). The class is in three parts:
this module (construction, add-on wiring, the run loop and its faults),
:mod:`.simulation_commands` (setters and the command schedule) and :mod:`.simulation_state`
(the snapshots).
"""
import math
import time as _time

import numpy as np

from . import model as mdl
from .adhesion import RailAdhesion, adhesion_before_step
from .errors import ConfigError, SimulationError
from .integrator import AdaptiveIntegrator, FixedStepIntegrator, run_steps
from .model import Model, copy_state
from .model_table import table_bounds
from .params import load_params_file, resolve_params, validate_value
from .plant import Plant
from .simulation_commands import CommandSetters
from .simulation_state import BodyState, StateAccess, WheelsetState, track_lateral_displacement
from .stability import check_fixed_step

__all__ = ['BodyState', 'Model', 'Simulation', 'WheelsetState']

_STATUS_TEXT = {
    mdl.ST_NONFINITE: 'non-finite state (numerical blow-up)',
    mdl.ST_TABLE_RANGE: 'wheelset left the contact table',
}

# A tread normal load is the multiplier of a bilateral constraint: negative, the rail pulls
# the wheel down, a lifted wheel the model cannot follow (its creep forces would use a load
# clipped to 0, the other treads carry more than the weight). A load negative at every check
# for LIFT_HOLD halts the run; the checks come every LIFT_CHECK. Shorter dips (the impulsive
# multiplier of a flange impact over a step or a few) are not a lift of the wheel.
LIFT_HOLD = 0.02    # s
LIFT_CHECK = 0.01   # s


class Simulation(CommandSetters, StateAccess):
    """A running bogie simulation (see the module docstring and doc/architecture.md).

    Its parts: construction and the add-on wiring (here), the run loop with its fault
    reports (here), the command setters and schedule (:class:`.simulation_commands.
    CommandSetters`) and the state snapshots (:class:`.simulation_state.StateAccess`).

    Parameters
    ----------
    params : dict
        Flat parameter dict (names of :data:`params.PARAMETERS`); missing names take defaults.
        Kept as ``params``: the values the simulation was built from. Those that may change
        while it runs (friction_coefficient, adhesion zones) live in :attr:`adhesion`.
    """

    def __init__(self, params=None):
        self.params = resolve_params(params)
        p = self.params
        self.model = Model(p)
        self.num_wheelsets = self.model.nw
        self.dt = 1.0 / p['physics_rate']
        self.time_offset = 0.0
        self._wall_cost = 0.0
        nw = self.num_wheelsets
        # brake actuators and tooth-wheel sensors, stepped inside the compiled loop
        self.plant = Plant(p, nw, self.dt, [mdl.NQB * i + mdl.IX for i in range(nw)],
                           [mdl.NQB * i + mdl.ISPIN for i in range(nw)])
        # adhesion along the track and in time, and the clean mu of each wheelset: the one
        # home of the friction state (adhesion.py). The step's contact x (O_TRACK_X) is the
        # model's x, so the zones are shifted by the model x of track x = 0 (wheelset 0's
        # start, P_XORIGIN: 0.9 m on the two-wheelset bogie)
        self.adhesion = RailAdhesion(p, nw, origin=float(self.model.P[mdl.P_XORIGIN]))
        self._init_run()
        if p['integrator'] != 'adaptive':
            # the suspension is explicit in the fixed step: refuse a rate it would blow up at
            # (once, at construction: reset() keeps the parameters)
            check_fixed_step(self.model, self.state, p['physics_rate'],
                             2 if p['integrator'] == 'extrapolated' else 1, p['publish_rate'])

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_params(cls, params):
        """Build a simulation from a parameter dict (the same as ``Simulation(params)``)."""
        return cls(params)

    @classmethod
    def from_params_file(cls, path, overrides=None):
        """Load a ROS 2 parameter file (``config/*.yaml``) and apply ``overrides``."""
        params = load_params_file(str(path))
        for name, value in (overrides or {}).items():
            params[name] = validate_value(name, value)
        return cls(params)

    def _init_run(self):
        p = self.params
        nw = self.num_wheelsets
        self.state = self.model.initial_state(p['initial_speed'])
        self.x0 = self.state.q[[mdl.NQB * i for i in range(nw)]].copy()
        # the kernel's inputs of a step; friction_coefficient and falling_friction are written
        # by the adhesion hook before each step, from self.adhesion
        self.commands = self.model.new_commands()
        self.adhesion.reset()   # rails uncleaned, the schedule ahead; the clean mu is kept
        self._init_commands()
        self._steps = 0
        self.fault = None
        self._lift_since = None   # simulation time of the first check with a negative load
        self._lift_check_steps = max(1, round(LIFT_CHECK / self.dt))
        self._next_lift_check = self._lift_check_steps
        self._integrator = self._new_integrator()
        # consistent normal loads before the first step: one evaluation at rest forces
        self._settle_normal_loads()
        self.plant.reset(self.state.q)     # cylinders empty, sensors start at t = 0

    def _new_integrator(self):
        """Return the stepper the ``integrator`` parameter names (the plant hooks in its loop).

        Both have one interface, ``run(state, commands, nsteps, time, adhesion)``.
        """
        p = self.params
        if p['integrator'] == 'adaptive':
            return AdaptiveIntegrator(self.model, self.dt, rtol=p['adaptive_tolerance'],
                                      plant=self.plant.data)
        order = 2 if p['integrator'] == 'extrapolated' else 1
        return FixedStepIntegrator(self.model, self.dt, order, plant=self.plant.data)

    def _settle_normal_loads(self):
        """Settle consistent normal loads before the first step.

        Three evaluations of Eq. (4) at rest (a step of 1e-9 s), each with the loads of the
        previous one.
        """
        self._apply_commands(0.0)
        loads = self.state.tread_normal_loads.copy()
        for _ in range(3):
            s = copy_state(self.state)
            s.tread_normal_loads[:] = loads
            run_steps(1, 1, 1e-9, self._integrator.bind(s, self.commands,
                                                          self.adhesion.data_off), 0.0, 0, 0)
            loads[:] = s.tread_normal_loads
        self.state.tread_normal_loads[:] = loads
        self.state.out[:] = s.out
        # the friction available at the start positions (zones, schedule at t = 0): in the
        # commands of the first step and in the outputs before it (ws.friction_coefficients)
        out = self.state.out
        adhesion_before_step(self.adhesion.data, out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2], 0.0,
                             self.commands.friction_coefficient, self.commands.falling_friction)
        out[:, mdl.O_MU:mdl.O_MU + 2] = self.commands.friction_coefficient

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
        """Physics steps taken since the start or the last :meth:`reset`."""
        return self._steps

    @property
    def last_step_cost(self):
        """Wall time of the last physics step, s."""
        return self._wall_cost

    def _raise_fault(self, status):
        """Keep and raise the SimulationError for a kernel status other than ST_OK."""
        cause = _STATUS_TEXT.get(status, f'kernel status {status}')
        if status == mdl.ST_TABLE_RANGE:
            cause += self._table_range_cause()
        self.fault = SimulationError(cause, self.time)
        raise self.fault

    def _table_range_cause(self):
        """Return which wheelset left the contact table, where, and what that means.

        Lateral displacement or yaw beyond it (the wheelset nearest the edge: the step may have
        crossed it in an intermediate evaluation and ended just inside). The table spans every
        state a wheelset between its rails can reach (constants.TABLE_YAW_MAX): beyond it the
        wheelset has derailed, or the state has blown up.
        """
        y_max, yaw_max = table_bounds(self.model.table_meta)
        worst = None
        for i in range(self.num_wheelsets):
            b = mdl.NQB * i
            y = track_lateral_displacement(self.state.q[b + mdl.IY], self.state.q[b + mdl.IX],
                                           self.model.P)
            yaw = float(self.state.q[b + mdl.IYAW])
            reach = max(abs(y) / y_max, abs(yaw) / yaw_max)
            if not (worst is not None and worst[0] >= reach):   # NaN counts as worst
                worst = (reach, i, y, yaw)
        _, i, y, yaw = worst
        cause = f'; wheelset {i}: y = {1e3 * y:.2f} mm, yaw = {1e3 * yaw:.2f} mrad'
        if not (math.isfinite(y) and math.isfinite(yaw)):
            return cause + ' (a numerical blow-up)'
        if abs(yaw) / yaw_max >= abs(y) / y_max:
            return cause + (f': derailment, the yaw is beyond {yaw_max * 1e3:.0f} mrad, where a '
                            'wheel no longer rests on its rail')
        return cause + (f': derailment, the lateral displacement is beyond {y_max * 1e3:.0f} mm, '
                        'past flange contact (the flange climbs its rail)')

    def _check_wheel_lift(self):
        """Halt (SimulationError) once a tread load has been negative for LIFT_HOLD."""
        loads = self.state.tread_normal_loads
        if not loads.min() < 0.0:
            self._lift_since = None
            return
        if self._lift_since is None:
            self._lift_since = self.time
            return
        if self.time - self._lift_since < LIFT_HOLD - 0.5 * self.dt:
            return
        i, side = np.unravel_index(int(np.argmin(loads)), loads.shape)
        self.fault = SimulationError(
            f'wheel lift: wheelset {i} {("left", "right")[side]} tread normal load negative '
            f'for {1e3 * (self.time - self._lift_since):.0f} ms, now {loads[i, side] / 1e3:.1f} '
            f'kN (traction or brake torque reactions, or a lateral force, beyond what the axle '
            f'load holds; the model keeps the wheels on the rails and cannot follow a lifted '
            f'wheel)', self.time)
        raise self.fault

    def _solver_fault(self, exc):
        """Return the SimulationError for an exception of the linear solve (kept in ``fault``)."""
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
            self._run(1)
        finally:
            self._wall_cost = _time.perf_counter() - t_wall

    def _run(self, nsteps):
        """Run up to ``nsteps`` steps through the stepper; count them; raise on a fault.

        Returns the steps done.
        """
        stride = self._lift_check_steps
        try:
            done, st = self._integrator.run(self.state, self.commands, nsteps,
                                            self._local_time, self.adhesion.data,
                                            self._next_lift_check - self._steps, stride)
        except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError) as exc:
            self._steps += 1
            raise self._solver_fault(exc) from None
        self._steps += done
        if st != mdl.ST_OK:
            self._raise_fault(st)
        if self._steps >= self._next_lift_check:
            # the checks passed within the run found every load >= 0 (the compiled loop stops
            # after one that does not): only a check at the last step is left to judge here
            last = self._next_lift_check + stride * ((self._steps - self._next_lift_check)
                                                     // stride)
            self._next_lift_check = last + stride
            if last == self._steps:
                self._check_wheel_lift()
        return done

    def advance(self, duration):
        """Advance by ``duration`` seconds, rounded to whole steps.

        ValueError if ``duration`` is not a finite number >= 0. The steps run in chunks up to
        the next scheduled change (brake event, pulse edge), each in one call of the stepper.
        """
        # Python floats (_finite's float(), dt = 1 / a float parameter): round() gives an int
        nsteps = round(self._finite('duration', duration, 0.0) / self.dt)
        if self.fault is not None:
            raise self.fault
        while nsteps > 0:
            self._apply_commands(self._local_time)
            chunk = nsteps
            nxt = self._next_event_steps()
            if nxt is not None:
                chunk = min(chunk, nxt)
            if self._lift_since is not None or not self._integrator.stops_at_lift:
                # a check that finds every load >= 0 ends a lift in progress: each is judged
                # here (the compiled loop only stops at a negative one)
                chunk = min(chunk, max(1, self._next_lift_check - self._steps))
            if (self.params['brake.shoe_friction_law'] == 'karwatzki'
                    and np.any(self._shoe_force >= 0.0)):
                chunk = 1  # the shoe friction depends on the speed: re-evaluate every step
            nsteps -= self._run(chunk)

    def reset(self):
        """Back to the initial state; commands cleared. Simulation time keeps increasing."""
        self.time_offset = self.time
        self._init_run()


__all__ += ['ConfigError']
