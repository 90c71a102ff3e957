"""Former home of the simulator node; it now lives in :mod:`bogie_sim_ros.ros`.

Kept so that ``from bogie_sim_ros.node import BogieSimNode, main`` goes on working.
"""
from .ros.commands import COMMAND_LIMITS
from .ros.main import main
from .ros.node import BogieSimNode

__all__ = ['COMMAND_LIMITS', 'BogieSimNode', 'main']
