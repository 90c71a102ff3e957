"""Dask worker preload: a worker loads the simulator's compiled kernels when it starts.

``dask worker SCHEDULER --preload bogie_sim_ros.wsp.dask_preload`` (or
``LocalCluster(preload=['bogie_sim_ros.wsp.dask_preload'])``). Without it a worker's first
WSP run first imports the package and loads numba's target and the kernels (seconds); with
it that happens while the worker starts, so a campaign's runs (``bogie_sim wsp-test
--scheduler``) all run at full speed, as the local workers do: those are forked from the
campaign's process after its reference stop has loaded everything.
"""
import sys
import time

import numpy as np

__all__ = ['dask_setup', 'kernels_loaded', 'warm_up']


def warm_up() -> float:
    """Load the kernels a WSP run calls; return the seconds it took.

    A short stop of the default model with the pneumatic plant: the bundles' constructors,
    the step loop, the valve setter and the plant's force chain are the compiled functions a
    run calls from Python (all models share them; a scenario's own model table is read at its
    first run, memory-mapped).
    """
    t0 = time.perf_counter()
    from ..physics import Simulation

    sim = Simulation({'brake.actuator': 'pneumatic'})
    sim.set_valves([[False, False]] * sim.num_wheelsets)
    sim.plant.actuators.torque_from_pressure(1.0e5, 1.0)
    samples = sim.wheelset_samples()
    sim.advance(0.01)
    samples.take()
    sim.plant.actuators.torques_from_pressures([1.0e5], np.abs(samples.arrays()['speed'][0]))
    return time.perf_counter() - t0


def kernels_loaded() -> bool:
    """Return True if this process holds the compiled step loop (what :func:`warm_up` loads)."""
    integrator = sys.modules.get('bogie_sim_ros.physics.integrator')
    return integrator is not None and bool(getattr(integrator.run_steps, 'overloads', None))


def dask_setup(worker) -> None:
    """Warm the worker up (distributed calls this hook in each worker at its start)."""
    del worker  # the hook's argument: nothing of the worker itself is needed
    warm_up()
