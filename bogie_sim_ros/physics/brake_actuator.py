"""Brake actuator per wheelset: a direct torque, or a pneumatic brake cylinder.

The pneumatic brake cylinder comes with the hold and dump valves of a wheel-slide-protection
(WSP) unit, its rigging and its friction pair.

``brake.actuator: torque`` (default, the paper's cases): the brake torque is the commanded torque
(``set_brake_torque`` / ``set_brake_shoe_force``), applied at the next physics step; nothing of
this module runs.

``brake.actuator: pneumatic``: the command is a brake cylinder pressure demand ``p_d`` (Pa,
gauge), the state is the cylinder pressure ``p`` (Pa, gauge), and the torque follows from it:

* **Fill and vent, first order with dead time** (the empirical brake-cylinder model class of the
  air-brake survey by Wu et al., *Freight train air brake models*, Int. J. Rail Transp. 11
  (2023) 1-49, §3 "empirical models"; the HILS rig of Lee & Kang, Adv. Mech. Eng. 2015,
  doi:10.1177/1687814015616086, identifies its cylinder dynamics the same way)::

      p_d*(t) = p_d(t - T_d)                                   dead time T_d (pipes, relay valve)
      dp/dt   = (p_target - p) / tau                            first order
      inlet open, p_target = p_d* > p:   tau = tau_fill           (filling from the supply)
      inlet open, p_target = p_d* < p:   tau = tau_vent           (relay valve exhausting)
      hold valve energised:              dp/dt = 0                (inlet closed, outlet closed)
      dump valve energised:              p_target = 0, tau = tau_vent  (vented to atmosphere;
                                                                  the inlet is closed too)

  integrated exactly over a step of length h: ``p <- p_t + (p - p_t) exp(-h / tau)``, so a
  step of the demand reaches 63.2 % after ``T_d + tau_fill`` and a dump from ``p0`` reaches
  10 % of ``p0`` after ``tau_vent ln 10`` (both to the physics step; no integration error).
  The valve commands pass through a dead time of their own, ``brake.valve_response_time``
  (solenoid switching). Neither valve lets the pressure follow the demand.
* **Free air used** (m^3 at atmospheric pressure, per wheelset): the cylinder's air drawn from
  the supply, isothermal: ``dV_free = V_c dp / p_atm`` for every rise ``dp > 0`` of the
  pressure of the ``n_c`` cylinders (volume ``V_c`` each, taken constant at full stroke).
  Air dumped is air lost: each re-fill after a dump counts again (what WSP specifications
  bound).
* **Force chain**: piston force ``F_c = max(p A_c - F_s, 0)`` (area ``A_c``, return spring
  ``F_s``); rigging ``F_pad = i eta F_c`` (lever ratio ``i``, efficiency ``eta``) is the force
  of each pad on its disc (a caliper presses both faces) or of the shoes on the tread;
  friction pair per wheelset with ``n_c`` cylinders::

      disc:  T = n_c * 2 * mu_pad * F_pad * r_f               (two faces at friction radius r_f)
      tread: T = mu_b * (n_c * F_pad) * r0                    (paper Eq. 1; mu_b constant or
                                                               Karwatzki, see brake.py)

Kernels are written over flat arrays for the compiled step loop: :func:`actuator_step` once per
physics step before the dynamics (demand and valves -> pressure -> torque command). The Python
object :class:`BrakeActuators` validates commands and parameters and owns the arrays.
"""
import math

import numpy as np

from ._jit import njit
from .brake import brake_torque_from_shoe_force, shoe_friction_karwatzki
from .errors import CommandError, ConfigError, check_wheelset

__all__ = [
    'ACTUATORS',
    'ATMOSPHERIC_PRESSURE',
    'FRICTION_PAIRS',
    'BrakeActuators',
    'actuator_step',
    'first_order_pressure_update',
    'pneumatic_brake_torque',
]

#: Standard atmosphere, Pa (ISO 2533): the reference of "free air" volumes.
ATMOSPHERIC_PRESSURE = 101325.0

ACTUATORS = ('torque', 'pneumatic')
FRICTION_PAIRS = ('disc', 'tread')

# --- parameter slots of AP[i, :] ---
A_PNEUMATIC = 0    # 1 pneumatic, 0 torque
A_SUPPLY = 1       # supply pressure, Pa gauge (largest demand)
A_TAU_FILL = 2     # s
A_TAU_VENT = 3     # s
A_NDEAD = 4        # dead time of the demand, physics steps
A_NVALVE = 5       # dead time of the valve commands, physics steps
A_AREA = 6         # piston area, m^2
A_VOLUME = 7       # cylinder volume, m^3
A_SPRING = 8       # return spring force, N
A_NCYL = 9         # cylinders per wheelset
A_LEVER = 10       # rigging lever ratio
A_EFF = 11         # rigging efficiency
A_PAIR = 12        # 0 disc, 1 tread
A_MU_PAD = 13      # pad friction coefficient (disc)
A_RF = 14          # friction radius, m (disc)
A_SHOE_LAW = 15    # tread: 0 constant mu_b, 1 Karwatzki
A_MU_SHOE = 16     # tread: constant mu_b
A_R0 = 17          # tread: wheel radius, m
A_SIZE = 18

# --- state slots of AS[i, :] ---
S_PRESSURE = 0     # cylinder pressure, Pa gauge
S_AIR = 1          # free air used, m^3 (atmospheric)
S_TORQUE = 2       # brake torque of the last step, N m
S_CURSOR = 3       # write position of the delay lines
S_SIZE = 4


@njit
def first_order_pressure_update(pressure, target, tau, h):
    """Exact solution of ``dp/dt = (target - p) / tau`` over ``h`` seconds (Pa)."""
    return target + (pressure - target) * math.exp(-h / tau)


@njit
def pneumatic_brake_torque(pressure, ap, speed):
    """Brake torque (N m) of one wheelset from its cylinder pressure (module docstring).

    Parameters
    ----------
    pressure : float
        Cylinder pressure, Pa gauge.
    ap : ndarray (A_SIZE,)
        The wheelset's actuator parameters (slots ``A_*``).
    speed : float
        Forward speed of the wheelset, m/s (tread pair with Karwatzki's law only).
    """
    piston = max(pressure * ap[A_AREA] - ap[A_SPRING], 0.0)
    pad_force = ap[A_LEVER] * ap[A_EFF] * piston
    if ap[A_PAIR] == 0.0:
        return ap[A_NCYL] * 2.0 * ap[A_MU_PAD] * pad_force * ap[A_RF]
    shoe_force = ap[A_NCYL] * pad_force
    mu_b = ap[A_MU_SHOE]
    if ap[A_SHOE_LAW] == 1.0:
        mu_b = shoe_friction_karwatzki(shoe_force, speed)
    return brake_torque_from_shoe_force(shoe_force, mu_b, ap[A_R0])


@njit
def pneumatic_brake_torques(pressure, ap, speed):
    """Return :func:`pneumatic_brake_torque` of each element (m,), N m.

    ``pressure`` (m,) Pa gauge, ``speed`` (m,) m/s; ``ap`` as there.
    """
    torque = np.empty(pressure.shape[0])
    for k in range(pressure.shape[0]):
        torque[k] = pneumatic_brake_torque(pressure[k], ap, speed[k])
    return torque


@njit
def actuator_step(h, AP, AS, demand, hold, dump, demand_line, valve_line, u, speed_index,
                  brake_cmd):
    """One physics step of every pneumatic actuator: delay lines, pressure, torque command.

    Parameters
    ----------
    h : float
        Step length, s (the delay lines count steps of the fixed physics step).
    AP : ndarray (nw, A_SIZE)
        Parameters; wheelsets with ``AP[i, A_PNEUMATIC] == 0`` are left alone.
    AS : ndarray (nw, S_SIZE)
        State (pressure, air used, last torque, delay-line cursor), updated in place.
    demand, hold, dump : ndarray (nw,)
        Commands as given now: pressure demand (Pa), hold and dump valves (1.0 energised).
    demand_line, valve_line : ndarray (nw, L)
        Delay lines of the demand and of the valve bits (hold + 2 dump).
    u : ndarray
        Generalised velocities of the model; ``u[speed_index[i]]`` is wheelset i's speed, m/s.
    speed_index : ndarray of int (nw,)
    brake_cmd : ndarray (nw,)
        Output: brake torque command of the step, N m.
    """
    nw = AP.shape[0]
    length = demand_line.shape[1]
    for i in range(nw):
        ap = AP[i]
        if ap[A_PNEUMATIC] == 0.0:
            continue
        cursor = int(AS[i, S_CURSOR])
        demand_line[i, cursor] = demand[i]
        valve_line[i, cursor] = hold[i] + 2.0 * dump[i]
        d = demand_line[i, (cursor - int(ap[A_NDEAD])) % length]
        bits = valve_line[i, (cursor - int(ap[A_NVALVE])) % length]
        AS[i, S_CURSOR] = (cursor + 1) % length
        p = AS[i, S_PRESSURE]
        if bits >= 2.0:                     # dump: vent to atmosphere, inlet closed
            p_new = first_order_pressure_update(p, 0.0, ap[A_TAU_VENT], h)
        elif bits >= 1.0:                   # hold: inlet and outlet closed
            p_new = p
        elif d > p:
            p_new = first_order_pressure_update(p, d, ap[A_TAU_FILL], h)
        else:
            p_new = first_order_pressure_update(p, d, ap[A_TAU_VENT], h)
        if p_new > p:
            AS[i, S_AIR] += ap[A_NCYL] * ap[A_VOLUME] * (p_new - p) / ATMOSPHERIC_PRESSURE
        AS[i, S_PRESSURE] = p_new
        torque = pneumatic_brake_torque(p_new, ap, abs(u[speed_index[i]]))
        AS[i, S_TORQUE] = torque
        brake_cmd[i] = torque


def _positive(params, name):
    v = float(params[name])
    if not v > 0.0:
        raise ConfigError(f"parameter '{name}': must be > 0 for brake.actuator 'pneumatic'")
    return v


class BrakeActuators:
    """The brake actuators of all wheelsets: parameters, commands and state arrays.

    Parameters
    ----------
    params : dict
        Resolved parameters (names ``brake.*``, ``wheel_radius``).
    num_wheelsets : int
    dt : float
        Physics step, s: the dead times are whole steps ``round(T / dt)``.
    """

    def __init__(self, params, num_wheelsets, dt):
        self.kind = params['brake.actuator']
        if self.kind not in ACTUATORS:
            raise ConfigError(f"parameter 'brake.actuator': unknown value {self.kind!r}; "
                              f"valid: {', '.join(ACTUATORS)}")
        self.pneumatic = self.kind == 'pneumatic'
        self.num_wheelsets = nw = int(num_wheelsets)
        self.dt = float(dt)
        self.AP = np.zeros((nw, A_SIZE))
        n_dead = n_valve = 0
        self.supply_pressure = float(params['brake.supply_pressure'])
        if self.pneumatic:
            # Python floats (self.dt = float(dt)): round() gives an int
            n_dead = round(float(params['brake.dead_time']) / self.dt)
            n_valve = round(float(params['brake.valve_response_time']) / self.dt)
            pair = params['brake.friction_pair']
            if pair not in FRICTION_PAIRS:
                raise ConfigError(f"parameter 'brake.friction_pair': unknown value {pair!r}; "
                                  f"valid: {', '.join(FRICTION_PAIRS)}")
            ap = self.AP
            ap[:, A_PNEUMATIC] = 1.0
            ap[:, A_SUPPLY] = _positive(params, 'brake.supply_pressure')
            ap[:, A_TAU_FILL] = _positive(params, 'brake.fill_time_constant')
            ap[:, A_TAU_VENT] = _positive(params, 'brake.vent_time_constant')
            ap[:, A_NDEAD] = n_dead
            ap[:, A_NVALVE] = n_valve
            ap[:, A_AREA] = _positive(params, 'brake.cylinder_area')
            ap[:, A_VOLUME] = _positive(params, 'brake.cylinder_volume')
            ap[:, A_SPRING] = float(params['brake.return_spring_force'])
            ap[:, A_NCYL] = int(params['brake.cylinders_per_wheelset'])
            ap[:, A_LEVER] = _positive(params, 'brake.lever_ratio')
            ap[:, A_EFF] = _positive(params, 'brake.rigging_efficiency')
            ap[:, A_PAIR] = 0.0 if pair == 'disc' else 1.0
            ap[:, A_MU_PAD] = _positive(params, 'brake.pad_friction')
            ap[:, A_RF] = _positive(params, 'brake.friction_radius')
            ap[:, A_SHOE_LAW] = 1.0 if params['brake.shoe_friction_law'] == 'karwatzki' else 0.0
            ap[:, A_MU_SHOE] = float(params['brake.shoe_friction'])
            ap[:, A_R0] = float(params['wheel_radius'])
            spring_pressure = ap[0, A_SPRING] / ap[0, A_AREA]
            if spring_pressure >= self.supply_pressure:
                raise ConfigError(
                    "parameter 'brake.return_spring_force': the spring "
                    f'({ap[0, A_SPRING]:g} N) needs {spring_pressure:g} Pa, not less than '
                    f'brake.supply_pressure ({self.supply_pressure:g} Pa): the brake never '
                    'applies')
            if params['brake_schedule.torques']:
                raise ConfigError(
                    "parameter 'brake_schedule.torques': scheduled torques act on "
                    "brake.actuator 'torque' only; schedule a pneumatic brake's pressure "
                    'demands with brake_schedule.pressures')
            too_high = [v for v in params['brake_schedule.pressures']
                        if v > self.supply_pressure]
            if too_high:
                raise ConfigError(
                    f"parameter 'brake_schedule.pressures': {too_high[0]:g} Pa is above "
                    f'brake.supply_pressure ({self.supply_pressure:g} Pa)')
        length = max(n_dead, n_valve) + 1
        self.AS = np.zeros((nw, S_SIZE))
        self.demand_line = np.zeros((nw, length))
        self.valve_line = np.zeros((nw, length))
        self.demand = np.zeros(nw)
        self.hold = np.zeros(nw)
        self.dump = np.zeros(nw)

    # ---------------------------------------------------------------- commands
    def _require_pneumatic(self, what, value):
        if not self.pneumatic:
            raise CommandError(what, value, "the brake actuator is 'torque' (brake.actuator: "
                               'pneumatic for cylinders and valves)')

    def set_pressure_demand(self, i, pressure):
        """Brake cylinder pressure demand of wheelset i, Pa gauge, 0 <= p <= supply.

        The one check of the command (the node's topic reaches it too): CommandError.
        """
        check_wheelset(i, self.num_wheelsets)
        what = 'brake pressure demand'
        self._require_pneumatic(what, pressure)
        try:
            value = float(pressure)
        except (TypeError, ValueError):
            raise CommandError(what, pressure, 'not a number') from None
        if not math.isfinite(value):
            raise CommandError(what, pressure, 'not a finite number')
        if value < 0.0:
            raise CommandError(what, pressure, 'negative pressure')
        if value > self.supply_pressure:
            raise CommandError(what, pressure,
                               f'above the supply pressure {self.supply_pressure:g} Pa')
        self.demand[i] = value

    def _valve(self, name, i, on):
        check_wheelset(i, self.num_wheelsets)
        self._require_pneumatic(f'{name} valve', on)
        if not isinstance(on, (bool, np.bool_)) and on not in (0, 1):
            raise CommandError(f'{name} valve', on, 'expected on/off (bool)')
        return 1.0 if on else 0.0

    def set_hold_valve(self, i, on):
        """Energise (True) or release the hold valve of wheelset i (inlet closed)."""
        self.hold[i] = self._valve('hold', i, on)

    def set_dump_valve(self, i, on):
        """Energise (True) or release the dump valve of wheelset i (cylinder vented)."""
        self.dump[i] = self._valve('dump', i, on)

    def set_valves(self, valves):
        """Set every wheelset's hold and dump valve at once.

        ``valves``: (nw, 2) bool, per wheelset (hold, dump), energised = True. One check for
        all (CommandError; nothing changes then).
        """
        self._require_pneumatic('valves', valves)
        arr = np.asarray(valves)
        if arr.shape != (self.num_wheelsets, 2) or arr.dtype != np.bool_:
            raise CommandError('valves', valves, f'expected a ({self.num_wheelsets}, 2) bool '
                               'array (hold, dump per wheelset)')
        self.hold[:] = arr[:, 0]
        self.dump[:] = arr[:, 1]

    def reset(self):
        """Cylinders empty, valves released, no demand, air counters at zero."""
        for a in (self.AS, self.demand_line, self.valve_line, self.demand, self.hold,
                  self.dump):
            a[:] = 0.0

    # ---------------------------------------------------------------- outputs
    @property
    def pressure(self):
        """Cylinder pressure per wheelset, Pa gauge (copy)."""
        return self.AS[:, S_PRESSURE].copy()

    @property
    def air_used(self):
        """Free air used per wheelset since the start (or reset), m^3 at 101 325 Pa (copy)."""
        return self.AS[:, S_AIR].copy()

    def torque_from_pressure(self, pressure, speed=0.0):
        """Return the brake torque (N m) of one wheelset at ``pressure`` (Pa): the force chain."""
        return float(pneumatic_brake_torque(float(pressure), self.AP[0], float(speed)))

    def torques_from_pressures(self, pressure, speed):
        """:meth:`torque_from_pressure` of arrays of pressures (Pa) and speeds (m/s), N m.

        ``pressure`` and ``speed`` broadcast to one shape, which the torques have.
        """
        pressure, speed = np.broadcast_arrays(np.asarray(pressure, dtype=float),
                                              np.asarray(speed, dtype=float))
        torque = pneumatic_brake_torques(np.ascontiguousarray(pressure).ravel(), self.AP[0],
                                         np.ascontiguousarray(speed).ravel())
        return torque.reshape(pressure.shape)

    def step(self, h, u, speed_index, brake_cmd):
        """One step outside the compiled loop (tests; the loops use plant.plant_before_step)."""
        actuator_step(h, self.AP, self.AS, self.demand, self.hold, self.dump,
                      self.demand_line, self.valve_line, u, speed_index, brake_cmd)
