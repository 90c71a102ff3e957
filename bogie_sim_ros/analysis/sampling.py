"""The one run sampler of the offline tools.

``bogie_sim run`` (CSV, plot) and the validation cases record a
:class:`~bogie_sim_ros.physics.simulation.Simulation` through it, so the CSV a user reads and
the series the validation judges are the same numbers.

A record is a list of column names and a list of rows (one per sample, SI units), sampled at
t = 0 and then every ``1 / rate`` s of simulated time. A halt ends the record: the rows up to
it are kept and ``sim.fault`` holds the :class:`SimulationError`.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..physics import model as mdl
from ..physics.errors import SimulationError
from ..physics.simulation_state import skid_flags, track_lateral_displacements

__all__ = ['ADHESION_QUANTITIES', 'PLANT_QUANTITIES', 'WHEELSET_QUANTITIES', 'Recorder',
           'columns', 'record_run', 'sample']

# Per wheelset i, column ``wheelset_<i>_<quantity>`` (the documented CSV columns of
# ``bogie_sim run`` first).
WHEELSET_QUANTITIES = (
    'speed',                      # m/s
    'angular_velocity',           # rad/s
    'lateral_displacement',       # m
    'yaw',                        # rad
    'brake_torque',               # N m
    'longitudinal_creep_force',   # N, both wheels
    'skid',                       # 0/1
    'distance',                   # m travelled
    'slip_ratio',                 # 1
    'normal_load_left',           # N
    'normal_load_right',          # N
    'flange_force_left',          # N
    'flange_force_right',         # N
)

# Per wheelset i, after the frame columns: the WSP plant (brake cylinder, tooth-wheel sensor).
PLANT_QUANTITIES = (
    'brake_cylinder_pressure',    # Pa (gauge; 0 with brake.actuator torque)
    'brake_air_used',             # m^3 of free air
    'sensor_angular_velocity',    # rad/s, as the sensor measures it
    'sensor_pulse_count',         # cumulative tooth edges
)

# Per wheelset i, last: the friction coefficient each contact had (adhesion zones, schedule,
# rail cleaning: what the controller was up against).
ADHESION_QUANTITIES = (
    'friction_coefficient_left',  # 1
    'friction_coefficient_right',  # 1
)


def columns(num_wheelsets: int) -> list[str]:
    """Return the column names of a record.

    ``time`` (s), the wheelset quantities, ``frame_lateral_displacement`` (m) and
    ``frame_speed`` (m/s), then the plant quantities of each wheelset, then the adhesion
    quantities of each wheelset.
    """
    cols = ['time']
    for i in range(num_wheelsets):
        cols += [f'wheelset_{i}_{name}' for name in WHEELSET_QUANTITIES]
    cols += ['frame_lateral_displacement', 'frame_speed']
    for i in range(num_wheelsets):
        cols += [f'wheelset_{i}_{name}' for name in PLANT_QUANTITIES]
    for i in range(num_wheelsets):
        cols += [f'wheelset_{i}_{name}' for name in ADHESION_QUANTITIES]
    return cols


class Recorder:
    """Rows of :func:`columns` of a simulation at many instants.

    Each :meth:`take` is one sample of the simulation's
    :class:`~bogie_sim_ros.physics.simulation_state.WheelsetSamples` (a few array copies);
    :meth:`rows` derives the columns of all samples at once, in whole-array operations, then
    gives them as Python numbers (ints for ``skid`` and ``sensor_pulse_count``): a record
    samples every few steps, and building each row field by field cost as much as the steps
    between.
    """

    def __init__(self, sim):
        self._sim = sim
        self._samples = sim.wheelset_samples()

    def __len__(self):
        """Return the number of samples taken."""
        return len(self._samples)

    def take(self) -> None:
        """Sample the simulation now."""
        self._samples.take()

    def rows(self) -> list[list[float]]:
        """Return the samples as rows of :func:`columns` (SI units)."""
        if not len(self._samples):
            return []
        sim = self._sim
        nw, P, params = sim.num_wheelsets, sim.model.P, sim.params
        s = self._samples.stacked()
        q, u, out, x0 = s['q'], s['u'], s['out'], s['x0']
        plant = sim.plant.outputs_of(s['actuator_state'], s['sensor_state'])
        cols = [s['time']]
        for i in range(nw):
            b, o = mdl.NQB * i, out[:, i]
            V, x, slip = u[:, b + mdl.IX], q[:, b + mdl.IX], o[:, mdl.O_SLIP]
            skid = skid_flags(slip, V, params)
            cols += [V, u[:, b + mdl.ISPIN], track_lateral_displacements(q[:, b + mdl.IY], x, P),
                     q[:, b + mdl.IYAW], o[:, mdl.O_TB], o[:, mdl.O_FX] + o[:, mdl.O_FX + 1],
                     skid, x - x0[:, i], slip, o[:, mdl.O_N], o[:, mdl.O_N + 1], o[:, mdl.O_NF],
                     o[:, mdl.O_NF + 1]]
        b = mdl.NQB * sim.sprung_body_index()
        cols += [track_lateral_displacements(q[:, b + mdl.IY], q[:, b + mdl.IX], P),
                 u[:, b + mdl.IX]]
        for i in range(nw):
            cols += [plant[name][:, i] for name in PLANT_QUANTITIES]
        for i in range(nw):
            cols += [out[:, i, mdl.O_MU], out[:, i, mdl.O_MU + 1]]
        rows = np.stack(cols, axis=1).astype(float).tolist()
        ints = [k for k, name in enumerate(columns(nw))
                if name.endswith(('_skid', '_sensor_pulse_count'))]
        for row in rows:
            for k in ints:
                row[k] = int(row[k])
        return rows


def sample(sim) -> list[float]:
    """Return one row of :func:`columns` for the current state of ``sim``.

    The numbers of the :attr:`~.physics.simulation.Simulation.wheelsets` snapshots (a test
    holds the two equal), through :class:`Recorder`.
    """
    recorder = Recorder(sim)
    recorder.take()
    return recorder.rows()[0]


def record_run(sim, duration: float, rate: float,
               progress: Callable[[float], None] | None = None
               ) -> tuple[list[str], list[list[float]]]:
    """Advance ``sim`` by ``duration`` s, sampling at ``rate`` Hz; returns (columns, rows).

    ``progress(fraction)`` is called every 50 samples. A halt stops the record early (rows up
    to the halt kept, ``sim.fault`` set); the caller decides whether that is an error.
    """
    n_samples = round(duration * rate)
    period = 1.0 / rate
    recorder = Recorder(sim)
    recorder.take()
    try:
        for k in range(n_samples):
            sim.advance(period)
            recorder.take()
            if progress is not None and k % 50 == 0:
                progress((k + 1) / n_samples)
    except SimulationError:
        pass  # sim.fault holds it
    return columns(sim.num_wheelsets), recorder.rows()
