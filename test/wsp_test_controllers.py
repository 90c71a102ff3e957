"""WSP controllers that misbehave, for test_wsp_test (``--controller wsp_test_controllers:X``)."""
import numpy as np

from bogie_sim_ros.wsp import WspController


class RaisingWsp(WspController):
    """Raises one second after the demand (a controller bug or a lost sensor bus)."""

    def reset(self, num_axles, wheel_radius):
        """Keep the number of axles (the wheel radius is not needed)."""
        self.num_axles = num_axles

    def step(self, time, sensor_angular_velocity):
        """Energise no valve until 1 s, then raise RuntimeError."""
        if time > 1.0:
            raise RuntimeError('sensor bus timeout')
        return np.zeros((self.num_axles, 2), dtype=bool)


class NanWsp(WspController):
    """Returns NaN valve commands one second after the demand."""

    def reset(self, num_axles, wheel_radius):
        """Keep the number of axles (the wheel radius is not needed)."""
        self.num_axles = num_axles

    def step(self, time, sensor_angular_velocity):
        """Energise no valve until 1 s, then return NaN for axle 0's hold valve."""
        out = np.zeros((self.num_axles, 2))
        if time > 1.0:
            out[0, 0] = np.nan
        return out
