"""Wheel-slide-protection control laws (ROS-free).

The interface the offline runner (``bogie_sim wsp-test``) and the ROS example controller
(``bogie_wsp_controller``) both use.
"""
from .controller import SlipWsp, WspController

__all__ = ['SlipWsp', 'WspController']
