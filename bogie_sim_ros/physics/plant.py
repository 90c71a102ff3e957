"""The plant a WSP unit talks to, per wheelset: brake actuator and tooth-wheel speed sensor.

The brake actuator (brake_actuator.py) and the tooth-wheel speed sensor (speed_sensor.py),
bundled for the compiled step loop.

:class:`PlantData` is a bundle of arrays (bundle.py) handed to the step loop
(``integrator.run_steps``, and the adaptive stepper's loop), which calls
:func:`plant_before_step` before each step (demand and valves -> cylinder pressure -> brake
torque into the step's brake command, for the pneumatic wheelsets only) and
:func:`plant_after_step` after it (edges of the tooth wheels from the spin angles, samples).
:class:`Plant` is the Python side: parameters, commands with their checks, outputs.
"""

import numpy as np

from ._jit import JIT_ENABLED, njit
from .brake_actuator import S_AIR, S_PRESSURE, BrakeActuators, actuator_step
from .bundle import ArrayBundle, BundleType, define_bundle, namedtuple_bundle, uncounted
from .speed_sensor import S_COUNT, S_OMEGA, SpeedSensors, sensor_step

__all__ = ['Plant', 'PlantData', 'plant_after_step', 'plant_before_step']

PLANT_DATA_FIELDS = (
    'AP', 'AS', 'demand', 'hold', 'dump', 'demand_line', 'valve_line',   # brake_actuator
    'SP', 'SS', 'edges',                                                 # speed_sensor
    'speed_index',    # (nw,) int: index of wheelset i's forward speed in u
    'spin_index',     # (nw,) int: index of wheelset i's spin angle in q
    'theta_before',   # (nw,) spin angles at the start of the step, rad
    'clock',          # (1,) local time of the plant, s (advanced by h per step)
)
_PLANT_DATA_DOC = 'Arrays of the brake actuators and speed sensors (see plant.py).'
if JIT_ENABLED:   # a bundle of arrays (bundle.py: one reference count per call, not 14)
    class PlantDataType(BundleType):
        """numba type of :class:`PlantData`."""

    class PlantData(ArrayBundle):
        """Arrays of the brake actuators and speed sensors (PLANT_DATA_FIELDS)."""

    @njit
    def _new_plant_data(*arrays):
        return PlantData(*uncounted(arrays))

    define_bundle(PlantData, PlantDataType, PLANT_DATA_FIELDS, _new_plant_data)
else:
    PlantData = namedtuple_bundle('PlantData', PLANT_DATA_FIELDS, _PLANT_DATA_DOC)


@njit
def plant_before_step(h, plant, u, q, brake_torque):
    """Before a step of length h: pneumatic actuators -> brake_torque[i] (N m).

    The spin angles are kept for the sensors.
    """
    actuator_step(h, plant.AP, plant.AS, plant.demand, plant.hold, plant.dump,
                  plant.demand_line, plant.valve_line, u, plant.speed_index, brake_torque)
    for i in range(plant.spin_index.shape[0]):
        plant.theta_before[i] = q[plant.spin_index[i]]


@njit
def plant_after_step(h, plant, q):
    """After a step of length h: tooth-wheel edges within the step and samples due."""
    t0 = plant.clock[0]
    for i in range(plant.spin_index.shape[0]):
        sensor_step(t0, h, plant.theta_before[i], q[plant.spin_index[i]], plant.SP, plant.SS,
                    plant.edges, i)
    plant.clock[0] = t0 + h


class Plant:
    """Actuators and sensors of all wheelsets of a simulation.

    Parameters
    ----------
    params : dict
        Resolved parameters (``brake.*``, ``speed_sensor.*``, ``wheel_radius``).
    num_wheelsets : int
    dt : float
        Physics step, s.
    speed_index, spin_index : sequence of int
        Where wheelset i's forward speed is in ``u`` and its spin angle in ``q``.
    """

    def __init__(self, params, num_wheelsets, dt, speed_index, spin_index):
        self.actuators = BrakeActuators(params, num_wheelsets, dt)
        self.sensors = SpeedSensors(params, num_wheelsets)
        a, s = self.actuators, self.sensors
        self.data = PlantData(a.AP, a.AS, a.demand, a.hold, a.dump, a.demand_line, a.valve_line,
                              s.SP, s.SS, s.edges, np.asarray(speed_index, dtype=np.int64),
                              np.asarray(spin_index, dtype=np.int64), np.zeros(num_wheelsets),
                              np.zeros(1))

    @property
    def pneumatic(self):
        """True when the brake actuators are pneumatic (brake.actuator: pneumatic)."""
        return self.actuators.pneumatic

    def reset(self, q):
        """Go back to the start: cylinders empty, commands cleared, local time 0.

        The sensors restart at the spin angles of ``q``.
        """
        self.actuators.reset()
        self.sensors.reset(q[self.data.spin_index])
        self.data.clock[0] = 0.0

    def state_copies(self):
        """Return copies of the actuators' and the sensors' states (for :meth:`outputs_of`)."""
        return self.data.AS.copy(), self.data.SS.copy()

    @staticmethod
    def outputs_of(actuator_states, sensor_states):
        """Return the plant's outputs of stacked :meth:`state_copies`, (n, nw) each (SI).

        ``brake_cylinder_pressure``, ``brake_air_used``, ``sensor_angular_velocity`` and
        ``sensor_pulse_count`` (as :meth:`wheelset_outputs`); ``actuator_states``,
        ``sensor_states``: (n, nw, slots).
        """
        return {'brake_cylinder_pressure': actuator_states[:, :, S_PRESSURE],
                'brake_air_used': actuator_states[:, :, S_AIR],
                'sensor_angular_velocity': sensor_states[:, :, S_OMEGA],
                'sensor_pulse_count': sensor_states[:, :, S_COUNT]}

    def sensor_angular_velocities(self):
        """Return the tooth-wheel sensors' last samples (nw,), rad/s (a copy)."""
        return self.data.SS[:, S_OMEGA].copy()

    def wheelset_outputs(self, i):
        """Return the plant's fields of wheelset i's ``WheelsetState`` (SI)."""
        return {'brake_cylinder_pressure': float(self.data.AS[i, S_PRESSURE]),
                'brake_air_used': float(self.data.AS[i, S_AIR]),
                'sensor_angular_velocity': float(self.data.SS[i, S_OMEGA]),
                'sensor_pulse_count': int(self.data.SS[i, S_COUNT])}
