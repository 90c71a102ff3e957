"""The command side of :class:`~.simulation.Simulation`: setters and the command schedule.

The setters with their checks, and the schedule that turns held commands, scheduled brake
events and lateral pulses into the kernel's ``Commands`` arrays before a step.

The limits are those of the parameters that schedule the same commands (one place each:
physics/params.py); a refused value raises ValueError and the previous command stays.
"""
import math

import numpy as np

from . import model as mdl
from .adhesion import RUNTIME_PARAMETERS as ADHESION_RUNTIME_PARAMETERS
from .brake import brake_torque_from_shoe_force, shoe_friction_karwatzki
from .constants import MAX_BRAKE_SHOE_FORCE
from .errors import CommandError, ConfigError, check_wheelset
from .params import PARAMETERS, friction_per_wheelset, validate_value

__all__ = ['COMMAND_LIMITS', 'CommandSetters', 'command_value']

#: The command table: admissible values (SI) of the torque and force commands, the one check
#: every way in uses (Python setters, the node's topics). They are the parameter ranges of the
#: same quantities, so a command can never ask for more than a parameter file could.
COMMAND_LIMITS = {
    'brake_torque': (0.0, PARAMETERS['brake_schedule.torques'].max),              # N m
    'brake_shoe_force': (0.0, MAX_BRAKE_SHOE_FORCE),                              # N
    'traction_torque': (-PARAMETERS['brake_schedule.torques'].max,
                        PARAMETERS['brake_schedule.torques'].max),                # N m
    'lateral_force': (PARAMETERS['disturbance.lateral_force'].min,
                      PARAMETERS['disturbance.lateral_force'].max),               # N
}
# commands a pneumatic brake makes itself (the cylinder gives the torque)
_CYLINDER_MADE = ('brake_torque', 'brake_shoe_force')


def command_value(name, value, pneumatic=False):
    """Return a command of :data:`COMMAND_LIMITS` as a float, or raise CommandError.

    Refused: not a finite number in the command's range; a brake torque or shoe force other
    than 0 on a pneumatic brake (0 is accepted: nothing to release).
    """
    lo, hi = COMMAND_LIMITS[name]
    what = name.replace('_', ' ')
    number = isinstance(value, (int, float, np.floating, np.integer)) and \
        not isinstance(value, bool)
    if not (number and math.isfinite(value) and lo <= value <= hi):
        raise CommandError(what, value, f'expected a finite value in [{lo:g}, {hi:g}]')
    if pneumatic and name in _CYLINDER_MADE and value != 0.0:
        raise CommandError(what, value, "the brake actuator is 'pneumatic' (give a pressure "
                           'demand: set_brake_pressure_demand, wheelset_<i>/'
                           'brake_pressure_demand)')
    return float(value)


class CommandSetters:
    """Command setters and the command schedule of :class:`~.simulation.Simulation` (a mixin).

    It works on the run state that ``Simulation._init_run`` creates: ``_brake_torque``,
    ``_shoe_force`` (< 0: the brake is given as a torque), ``_traction``, ``_lateral_held``
    (one value per wheelset), ``_pulses`` [(t_start, t_end, wheelset, force)], ``_schedule``
    [(time, wheelset, value)], ``_fault_time``, and on ``commands``, ``plant``, ``adhesion``,
    ``params``, ``state``.
    """

    def _init_commands(self):
        """Clear the commands; load the parameters' schedule and disturbance pulse.

        At the start and at :meth:`~.simulation.Simulation.reset`.
        """
        p = self.params
        nw = self.num_wheelsets
        self._brake_torque = np.zeros(nw)
        self._shoe_force = np.full(nw, -1.0)  # < 0: brake given as torque
        self._shoe_given = False    # a shoe force was ever set (else _shoe_force is all < 0)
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

    def _command(self, name, i, value):
        check_wheelset(i, self.num_wheelsets)
        return command_value(name, value, self.plant.pneumatic)

    def set_brake_torque(self, i, torque):
        """Set the brake torque magnitude on wheelset i (N m, >= 0).

        It opposes the rotation (brake.actuator 'torque'). Refused (CommandError, the
        previous command stays) as :func:`command_value` says.
        """
        self._brake_torque[i] = self._command('brake_torque', i, torque)
        self._shoe_force[i] = -1.0

    def set_brake_shoe_force(self, i, force):
        """Set the brake shoe force F_B on wheelset i (N, >= 0).

        The torque follows by the paper's Eq. 1 (brake.actuator 'torque').
        """
        self._shoe_force[i] = self._command('brake_shoe_force', i, force)
        self._shoe_given = True

    def set_brake_pressure_demand(self, i, pressure):
        """Set the brake cylinder pressure demand of wheelset i (Pa gauge).

        0 <= p <= brake.supply_pressure; brake.actuator 'pneumatic'. The cylinder follows it
        through its dead time and fill / vent dynamics unless a valve is energised.
        """
        self.plant.actuators.set_pressure_demand(i, pressure)

    def set_hold_valve(self, i, on):
        """Energise (True) or release the hold valve of wheelset i.

        Energised, the inlet closes and the cylinder pressure stays (brake.actuator
        'pneumatic').
        """
        self.plant.actuators.set_hold_valve(i, on)

    def set_dump_valve(self, i, on):
        """Energise (True) or release the dump valve of wheelset i.

        Energised, the cylinder vents to atmosphere whatever the demand (brake.actuator
        'pneumatic').
        """
        self.plant.actuators.set_dump_valve(i, on)

    def set_valves(self, valves):
        """Set the hold and dump valves of every wheelset (brake.actuator 'pneumatic').

        ``valves``: (nw, 2) bool, a row (hold, dump) per wheelset, what a WSP controller
        returns each period; :meth:`set_hold_valve` / :meth:`set_dump_valve` set one.
        """
        self.plant.actuators.set_valves(valves)

    def release_brakes(self):
        """Set every brake command to zero, whatever the actuator: what a watchdog does.

        Torques and shoe forces; or pressure demands, with the valves released.
        """
        self._brake_torque[:] = 0.0
        self._shoe_force[:] = -1.0
        if self.plant.pneumatic:
            for i in range(self.num_wheelsets):
                self.plant.actuators.set_pressure_demand(i, 0.0)
                self.plant.actuators.set_hold_valve(i, False)
                self.plant.actuators.set_dump_valve(i, False)

    def set_sensor_dropout(self, i, on):
        """Lose (True) or restore (False) wheelset i's speed sensor signal (testing aid)."""
        self.plant.sensors.set_dropout(i, on)

    def set_traction_torque(self, i, torque):
        """Traction torque on wheelset i (N m, signed; positive drives forward)."""
        self._traction[i] = self._command('traction_torque', i, torque)

    def set_lateral_force(self, i, force):
        """External lateral force on wheelset i (N, + = left), held until changed."""
        self._lateral_held[i] = self._command('lateral_force', i, force)

    def apply_lateral_force(self, i, force, duration):
        """Lateral force pulse on wheelset i (N) from now for ``duration`` seconds."""
        force = self._command('lateral_force', i, force)
        duration = self._finite('duration', duration, 0.0)
        t = self._local_time
        self._pulses.append((t, t + duration, i, force))

    @property
    def friction_coefficient(self):
        """The clean wheel-rail friction coefficient mu0 of each wheelset (a list).

        Held by :attr:`adhesion` (its ``base_mu``), the one home the step reads.
        """
        return self.adhesion.base_mu.tolist()

    def set_friction_coefficient(self, mu, wheelset=None):
        """Set the wheel-rail friction coefficient (mu0).

        One value for all wheelsets or for ``wheelset``, or a sequence with one value per
        wheelset; checked by the parameter schema (ConfigError, a ValueError). It is a
        parameter, not a command: :meth:`reset` keeps it.
        """
        if wheelset is not None:
            check_wheelset(wheelset, self.num_wheelsets)
            values = self.friction_coefficient
            values[wheelset] = mu
        elif isinstance(mu, (list, tuple, np.ndarray)):
            values = list(mu)
        else:
            values = [mu]
        self.set_runtime_parameters({'friction_coefficient': values})

    def set_adhesion_parameters(self, changes):
        """Change adhesion zones or the cleaning energy while running.

        ``changes`` maps names of :data:`.adhesion.RUNTIME_PARAMETERS` to values
        (:meth:`set_runtime_parameters`). The rails start uncleaned.
        """
        unknown = [name for name in changes if name not in ADHESION_RUNTIME_PARAMETERS]
        if unknown:
            raise ConfigError(f"parameter '{unknown[0]}' cannot be changed while running "
                              '(adhesion: ' + ', '.join(ADHESION_RUNTIME_PARAMETERS) + ')')
        self.set_runtime_parameters(changes)

    def set_runtime_parameters(self, changes):
        """Change parameters the schema marks ``runtime`` while the simulation runs.

        ``changes`` is {name: value}: friction_coefficient, the adhesion zones and cleaning
        energy, fault_injection. Each value is checked once, by the schema
        (:func:`.params.validate_value`), and the set together (zones whole, one mu or one per
        wheelset); a refusal raises ConfigError (one line) and nothing changes. Returns the
        values, canonical. Zones are built here (the thread that owns the simulation).
        """
        values = {}
        for name, value in changes.items():
            spec = PARAMETERS.get(name)
            if spec is not None and not spec.runtime:
                raise ConfigError(f"parameter '{name}' cannot be changed while the simulation "
                                  'runs; restart with the new value')
            values[name] = validate_value(name, value)
        mu = values.get('friction_coefficient')
        if mu is not None:
            mu = friction_per_wheelset(mu, self.num_wheelsets)
        zones = {k: v for k, v in values.items() if k in ADHESION_RUNTIME_PARAMETERS}
        adhesion = self.adhesion.with_changes(zones) if zones else self.adhesion
        self.adhesion = adhesion
        if mu is not None:
            adhesion.set_friction(mu, self._local_time)   # the latest change wins
        if values.get('fault_injection'):
            self.inject_fault()
        return values

    def inject_fault(self):
        """Make the state non-finite, so the next step halts with a SimulationError.

        A testing aid (parameter ``fault_injection``); :meth:`reset` recovers.
        """
        self.state.u[mdl.IX] = math.nan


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
        if self._pulses:
            # drop pulses that are over: a long run with many pulses must not slow down or grow
            self._pulses = [pl for pl in self._pulses if t + 1e-12 < pl[1]]
            for (t0, t1, w, f) in self._pulses:
                if t0 <= t + 1e-12 < t1:
                    c.lateral_force[w] += f
        # called before every step the node takes: whole-array copies, the per-wheelset
        # shoe-force path only where one is given
        c.brake_torque[:] = self._brake_torque
        if self._shoe_given:
            for i in range(self.num_wheelsets):
                if self._shoe_force[i] >= 0.0:
                    c.brake_torque[i] = self._shoe_torque(i, self._shoe_force[i])

    def _shoe_torque(self, i, force):
        p = self.params
        if p['brake.shoe_friction_law'] == 'karwatzki':
            speed = abs(self.state.u[mdl.NQB * i + mdl.IX])
            mu_b = shoe_friction_karwatzki(force, speed)
        else:
            mu_b = p['brake.shoe_friction']
        return brake_torque_from_shoe_force(force, mu_b, p['wheel_radius'])

    def _next_event_steps(self):
        """Return the steps until the next scheduled change (brake event or pulse edge)."""
        t = self._local_time
        edges = [e[0] for e in self._schedule] + [self._fault_time]
        for (t0, t1, _, _) in self._pulses:
            edges += [t0, t1]
        ahead = [e for e in edges if e > t + 1e-12]
        if not ahead:
            return None
        return max(1, math.ceil((min(ahead) - t) / self.dt - 1e-9))

