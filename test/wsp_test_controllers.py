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


class HangAfterWsp(WspController):
    """No WSP for the first runs of a campaign, then a controller that never returns.

    The runs take tickets in the folder ``$WSP_TEST_TICKETS`` as they start (a file each,
    created exclusively, so processes agree); the first ``$WSP_TEST_FINISHING`` runs energise
    no valve and end as a stop without WSP does, every later run hangs in its first step after
    leaving a ``hang<N>`` file there: a test sees from the files which runs have finished (a
    pool's worker takes a new run only after the last one ended), and a campaign stopped then
    must keep the finished ones without waiting for the hanging ones.
    """

    def reset(self, num_axles, wheel_radius):
        """Take the next ticket."""
        import os

        self.num_axles = num_axles
        folder = os.environ['WSP_TEST_TICKETS']
        n = 0
        while True:
            try:
                os.close(os.open(os.path.join(folder, f'ticket{n}'),
                                 os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                break
            except FileExistsError:
                n += 1
        self.ticket = n
        self.hangs = n >= int(os.environ['WSP_TEST_FINISHING'])
        self.folder = folder

    def step(self, time, sensor_angular_velocity):
        """Energise no valve; a hanging run announces itself and never returns."""
        if self.hangs:
            import os
            import threading

            open(os.path.join(self.folder, f'hang{self.ticket}'), 'w').close()
            threading.Event().wait()   # until the process ends
        return np.zeros((self.num_axles, 2), dtype=bool)


class HoldingWsp(WspController):
    """Holds every axle's valve from its start until ``RELEASE`` s of its time, then none.

    What the example controller did after a node's reset in a campaign over ROS (it saw its
    sensors jump from standstill back to the initial speed): a controller still holding at
    brake.time. ``RELEASE`` = inf: it never lets go.
    """

    RELEASE = 1.2

    def reset(self, num_axles, wheel_radius):
        """Keep the number of axles (the wheel radius is not needed)."""
        self.num_axles = num_axles

    def step(self, time, sensor_angular_velocity):
        """Energise every hold valve until RELEASE s, then no valve."""
        out = np.zeros((self.num_axles, 2), dtype=bool)
        out[:, 0] = time < self.RELEASE
        return out


class NeverReleasingWsp(HoldingWsp):
    """Holds every axle's valve for ever."""

    RELEASE = float('inf')
