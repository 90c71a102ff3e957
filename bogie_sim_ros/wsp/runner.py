"""One WSP test stop: the simulation with the controller in the loop, and its figures.

The runner advances the simulation in ticks of the controller's own period (``period`` of the
:class:`~bogie_sim_ros.wsp.WspController`; without a controller ``wsp_test.sample_period``).
At the start of each tick the controller gets the tooth-wheel sensor outputs
(``ws.sensor_angular_velocity``) and returns the hold and dump valve states, which act during
the tick; at its end the runner samples every axle for the figures and the plots. Nothing of
the true wheel or vehicle speed reaches the controller.
"""
import math

import numpy as np

from ..physics.errors import ConfigError, SimulationError
from . import metrics
from .controllers import NONE, ControllerError, checked_valves, make_controller
from .reference import build_up_end, equivalent_mass

__all__ = ['AXLE_KEYS', 'RUN_KEYS', 'figure_settings', 'run_stop']

#: JSON keys of a run and of each of its axles (stable: scripts rely on them).
RUN_KEYS = ('stopping_distance', 'stopping_time', 'reference_stopping_distance',
            'reference_stopping_distance_closed_form', 'extension_percent', 'mean_deceleration',
            'mean_deceleration_after_build_up', 'build_up_end', 'wsp_active_start',
            'wsp_active_time', 'adhesion_utilisation', 'mean_available_friction', 'failed',
            'error', 'axles', 'transport', 'bag', 'refused_commands')
AXLE_KEYS = ('max_slip', 'time_sliding', 'longest_locked', 'air_used', 'wrm_flag',
             'adhesion_utilisation', 'time_above_slip', 'distance_above_slip', 'sliding_energy',
             'sliding_energy_wheels')


def _expand(values, n):
    return list(values) * n if len(values) == 1 else list(values)


def figure_settings(params: dict, block: dict, num_axles: int) -> dict:
    """Return the constants :func:`.metrics.stop_figures` needs, from a scenario.

    ``params``: the resolved simulator parameters; ``block``: the ``wsp_test`` block.
    """
    return {
        'slip_levels': list(block['slip_levels']),
        'slide_threshold': block['slide_threshold'],
        'locked_slip': block['locked_slip'],
        'wrm_limit': block['wrm_limit'],
        'wrm_min_speed': block['wrm_min_speed'],
        'build_up_end': build_up_end(params, block, num_axles),
        'wheel_radius': params['wheel_radius'],
        'wheel_inertia': params['wheelset.inertia'][1],
        'equivalent_mass': equivalent_mass(params, num_axles),
    }


class _Trace:
    """Samples of a stop, one per tick, turned into the arrays of the figures at the end.

    The keys of :mod:`.metrics` plus, for the plots, the axles' peripheral speeds, their brake
    (cylinder pressure in Pa, or torque in N m), its demand (same unit) and the track x.
    Per-axle keys are (nw, n), ``frictional_power`` (nw, 2, n). A tick copies the state
    (:class:`~bogie_sim_ros.physics.simulation_state.WheelsetSamples`); the fields are
    derived once, in :meth:`arrays`.
    """

    def __init__(self, sim, demand, pressures, origin):
        """``demand``: per axle, the full demand (Pa if ``pressures``, else N m)."""
        self._sim = sim
        self._samples = sim.wheelset_samples()
        self._demand = np.asarray(demand, dtype=float)
        self._pressures = pressures
        self._origin = origin
        self.time, self.speed, self._share = [], [], []

    def sample(self, t_rel, share):
        """Sample the simulation ``t_rel`` s into the stop; ``share`` of the demand applies."""
        speed = self._samples.take()
        self.time.append(t_rel)
        self.speed.append(float(speed.sum()) / len(speed))   # np.mean's sum and division
        self._share.append(share)

    def sensor_angular_velocity(self):
        """Return the tooth-wheel sensors' outputs (nw,) at the last sample, rad/s."""
        return self._sim.plant.sensor_angular_velocities()

    def arrays(self):
        """Return the trace: the keys of the class docstring, the tick axis last."""
        ws = self._samples.arrays()
        n, nw = len(self.time), self._samples.num_wheelsets
        sim = self._sim
        pneumatic = sim.plant.pneumatic
        if self._pressures:   # the torque the demanded pressure gives (the plant's force chain)
            demand = np.broadcast_to(self._demand, (n, nw))
            demand_torque = sim.plant.actuators.torques_from_pressures(demand,
                                                                       np.abs(ws['speed']))
        else:   # the demand's share now (a build-up ramp)
            demand = demand_torque = np.asarray(self._share, dtype=float)[:, None] * self._demand
        mu, fx, normal = (ws['friction_coefficients'], ws['longitudinal_creep_forces'],
                          ws['normal_loads'])
        rows = {
            'peripheral_speed': ws['angular_velocity'] * sim.params['wheel_radius'],
            'slip': ws['slip_ratio'],
            # pneumatic: cylinder pressure (Pa) and free air (m^3); torque: torque (N m)
            'brake': ws['brake_cylinder_pressure'] if pneumatic else ws['brake_torque'],
            'brake_demand': demand, 'demand_torque': demand_torque,
            'air': ws['brake_air_used'] if pneumatic else np.full((n, nw), math.nan),
            'friction': 0.5 * (mu[:, :, 0] + mu[:, :, 1]),
            # forces on the wheel oppose the slip: braking gives Fx < 0
            'creep_force': -(fx[:, :, 0] + fx[:, :, 1]),
            'normal_load': normal[:, :, 0] + normal[:, :, 1],
            # track coordinate of the adhesion zones: wheelset 0 starts at x = 0
            'track_x': ws['position_x'] - self._origin,
            'frictional_power': ws['frictional_power'],
        }
        out = {'time': np.asarray(self.time, dtype=float),
               'speed': np.asarray(self.speed, dtype=float)}
        for name, value in rows.items():
            # the tick axis goes last (contiguous, so that the figures' sums run in the order
            # of a trace built axis by axis)
            out[name] = np.ascontiguousarray(np.moveaxis(np.asarray(value, dtype=float), 0, -1))
        return out


def _failed(message, conditions=None, trace=None):
    out = {k: None for k in RUN_KEYS}
    out.update(failed=True, error=message, axles=[], conditions=conditions or {})
    if trace is not None:
        out['trace'] = trace
    return out


def _valves(controller, controller_spec, t_rel, trace, nw):
    sensed = trace.sensor_angular_velocity()
    try:
        valves = controller.step(t_rel, sensed)
    except Exception as exc:  # noqa: BLE001 - the controller under test
        raise ControllerError(f'controller {controller_spec}: step raised '
                              f'{type(exc).__name__}: {exc}') from None
    return checked_valves(controller_spec, valves, nw)


def _stop_loop(sim, block, controller, controller_spec, tick, trace):
    """Brake from the demand until the stop (True) or ``stop.max_time`` (False)."""
    nw = sim.num_wheelsets
    pressures = bool(block['brake.pressures'])
    demand = _expand(block['brake.pressures'] or block['brake.torques'], nw)
    v_stop, max_time, ramp = block['stop.speed'], block['stop.max_time'], block['brake.ramp_time']
    t0 = sim.time
    if pressures:
        for i in range(nw):
            sim.set_brake_pressure_demand(i, demand[i])
    trace.sample(0.0, 1.0 if ramp <= 0.0 else 0.0)
    while True:
        t_rel = sim.time - t0
        # linear build-up of a torque demand, evaluated mid-tick (staircase of the ramp)
        share = 1.0 if ramp <= 0.0 else min(1.0, (t_rel + 0.5 * tick) / ramp)
        if not pressures:
            for i in range(nw):
                sim.set_brake_torque(i, share * demand[i])
        if controller is not None:
            sim.set_valves(_valves(controller, controller_spec, t_rel, trace, nw))
        sim.advance(tick)
        t_rel = sim.time - t0
        trace.sample(t_rel, share)
        if trace.speed[-1] <= v_stop:
            return True
        if t_rel >= max_time:
            return False


def run_stop(params: dict, block: dict, controller_spec: str = NONE, conditions=None,
             record: bool = True) -> dict:
    """Simulate one stop and return its figures (keys :data:`RUN_KEYS`, SI units).

    ``params``: simulator parameters (flat, unresolved: the scenario's with the run's drawn
    conditions); ``block``: the scenario's ``wsp_test`` block; ``controller_spec``: 'none',
    'builtin' or 'MODULE:CLASS'. The reference figures are filled in by the caller. A
    controller that raises or returns a bad value, a numerical fault of the simulation or a
    stop that does not end within ``stop.max_time`` gives ``failed = True`` and the message in
    ``error``; ``trace`` holds the sampled time series (numpy arrays, the keys of
    :mod:`.metrics`) when ``record``. The figures are :func:`.metrics.stop_figures` of the
    trace.
    """
    from ..physics.simulation import Simulation

    p = dict(params)
    p['initial_speed'] = block['initial_speed']
    sim = Simulation.from_params(p)
    nw, dt = sim.num_wheelsets, sim.dt
    origin = sim.wheelsets[0].position[0]
    try:
        controller = make_controller(controller_spec, nw, sim.params['wheel_radius'], dt)
    except ControllerError as exc:
        return _failed(str(exc), conditions)
    tick = controller.period if controller is not None else block['sample_period']
    n_tick = max(1, round(float(tick / dt)))   # float(): a numpy scalar's round() may not be int
    tick = n_tick * dt
    trace = _Trace(sim, _expand(block['brake.pressures'] or block['brake.torques'], nw),
                   bool(block['brake.pressures']), origin)
    try:
        sim.advance(block['brake.time'])   # free rolling up to the demand
        x0 = sim.wheelsets[0].distance
        stopped = _stop_loop(sim, block, controller, controller_spec, tick, trace)
    except (ControllerError, SimulationError) as exc:
        return _failed(str(exc), conditions, trace.arrays() if record else None)
    tr = trace.arrays()
    if not stopped:
        return _failed(f"no stop within stop.max_time = {block['stop.max_time']:g} s (speed "
                       f'still {trace.speed[-1]:.2f} m/s)', conditions, tr if record else None)
    out = {k: None for k in RUN_KEYS}
    out.update(metrics.stop_figures(tr, tick, figure_settings(sim.params, block, nw)))
    out.update(stopping_distance=float(sim.wheelsets[0].distance - x0), failed=False,
               error=None, conditions=conditions or {}, tick=tick,
               slide_threshold=block['slide_threshold'],
               initial_speed_measured=float(tr['speed'][0]))
    if record:
        out['trace'] = tr
    return out


def check_runnable(scenario, controller_spec: str) -> None:
    """Raise ConfigError if the scenario's model cannot take this controller.

    Valves need the pneumatic actuator.
    """
    from ..physics.params import resolve_params

    actuator = resolve_params(scenario.params).get('brake.actuator', 'torque')
    if controller_spec != NONE and actuator != 'pneumatic':
        raise ConfigError(f'{scenario.path}: --controller {controller_spec} drives hold and '
                          "dump valves, which need 'brake.actuator: pneumatic' (the model's "
                          f"actuator is '{actuator}'); use --controller none")
