"""WSP test runs and campaigns (``bogie_sim wsp-test``), ROS-free.

EN 15595-style: stops from a set speed under degraded adhesion with the controller in the loop,
each compared with the reference stop the same demand gives on dry rail without sliding.

>>> from bogie_sim_ros.wsp_test import load_scenario, run_wsp_test
>>> result = run_wsp_test(load_scenario('config/wsp_low_adhesion.yaml'), controller='builtin')
>>> result['runs'][0]['extension_percent']
"""
from .campaign import WspTestError, json_document, run_task, run_wsp_test
from .controllers import ControllerError
from .reference import closed_form_stopping_distance, reference_params
from .runner import AXLE_KEYS, RUN_KEYS, run_stop
from .scenario import WSP_TEST_PARAMETERS, Scenario, draw_conditions, load_scenario

__all__ = [
           'AXLE_KEYS',
           'RUN_KEYS',
           'WSP_TEST_PARAMETERS',
           'ControllerError',
           'Scenario',
           'WspTestError',
           'closed_form_stopping_distance',
           'draw_conditions',
           'json_document',
           'load_scenario',
           'reference_params',
           'run_stop',
           'run_task',
           'run_wsp_test',
]
