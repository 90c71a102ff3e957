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

from ..physics import model as mdl
from ..physics.brake_actuator import S_AIR, S_PRESSURE
from ..physics.errors import SimulationError
from ..physics.simulation_state import is_skid, track_lateral_displacement
from ..physics.speed_sensor import S_COUNT, S_OMEGA

__all__ = ['ADHESION_QUANTITIES', 'PLANT_QUANTITIES', 'WHEELSET_QUANTITIES', 'columns',
           'record_run', 'sample']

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


def sample(sim) -> list[float]:
    """Return one row of :func:`columns` for the current state of ``sim``.

    The numbers of the :attr:`~.physics.simulation.Simulation.wheelsets` snapshots (a test
    holds the two equal), read from the state arrays as Python floats in one call per array:
    a snapshot object per wheelset costs as much as two or three steps, and a record samples
    every few steps.
    """
    nw = sim.num_wheelsets
    q, u, out = sim.state.q.tolist(), sim.state.u.tolist(), sim.state.out.tolist()
    plant = sim.plant.data
    pressure, air = plant.AS[:, S_PRESSURE].tolist(), plant.AS[:, S_AIR].tolist()
    omega, count = plant.SS[:, S_OMEGA].tolist(), plant.SS[:, S_COUNT].tolist()
    P, x0, params = sim.model.P, sim.x0.tolist(), sim.params
    row = [sim.time]
    for i in range(nw):
        b, o = mdl.NQB * i, out[i]
        V, x = u[b + mdl.IX], q[b + mdl.IX]
        slip = o[mdl.O_SLIP]
        row += [V, u[b + mdl.ISPIN], track_lateral_displacement(q[b + mdl.IY], x, P),
                q[b + mdl.IYAW], o[mdl.O_TB], o[mdl.O_FX] + o[mdl.O_FX + 1],
                int(is_skid(slip, V, params)), float(x - x0[i]), slip,
                o[mdl.O_N], o[mdl.O_N + 1], o[mdl.O_NF], o[mdl.O_NF + 1]]
    _, frame_velocity = sim.frame_state()
    row += [sim.frame_lateral_displacement(), float(frame_velocity[0])]
    for i in range(nw):
        row += [pressure[i], air[i], omega[i], int(count[i])]
    for i in range(nw):
        row += [out[i][mdl.O_MU], out[i][mdl.O_MU + 1]]
    return row


def record_run(sim, duration: float, rate: float,
               progress: Callable[[float], None] | None = None
               ) -> tuple[list[str], list[list[float]]]:
    """Advance ``sim`` by ``duration`` s, sampling at ``rate`` Hz; returns (columns, rows).

    ``progress(fraction)`` is called every 50 samples. A halt stops the record early (rows up
    to the halt kept, ``sim.fault`` set); the caller decides whether that is an error.
    """
    n_samples = round(duration * rate)
    period = 1.0 / rate
    rows = [sample(sim)]
    try:
        for k in range(n_samples):
            sim.advance(period)
            rows.append(sample(sim))
            if progress is not None and k % 50 == 0:
                progress((k + 1) / n_samples)
    except SimulationError:
        pass  # sim.fault holds it
    return columns(sim.num_wheelsets), rows
