"""ROS-free numeric core of bogie_sim_ros (numpy, scipy, numba only; SI units throughout).

Layers, each a module: profiles -> contact_geometry -> hertz / kalker / creep -> model ->
integrator -> simulation. The public names below are imported lazily so that importing one
layer does not pay for compiling the others.
"""
from importlib import import_module

from .errors import ConfigError, SimulationError

__all__ = [
    'ConfigError',
    'Simulation',
    'SimulationError',
    'creep_force',
    'hertz_semi_axes',
    'kalker_coefficients',
]

_LAZY = {
    'Simulation': '.simulation',
    'kalker_coefficients': '.kalker',
    'hertz_semi_axes': '.hertz',
    'creep_force': '.creep',
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
