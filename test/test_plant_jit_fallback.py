"""The plant kernels compiled and as plain Python give the same numbers.

The plant kernels (brake_actuator.py, speed_sensor.py) compiled and as plain Python give the same
numbers: a pneumatic fill / hold / dump sequence and a jittered, decelerating tooth wheel, once
here (numba) and once in a subprocess with BOGIE_SIM_DISABLE_JIT=1.

Tolerance: bit-identical for the sensor (its arithmetic is exact-integer generator steps, a
floor and a few divisions: the same IEEE operations in both paths) and 1e-12 relative for the
pressures (exp from libm vs LLVM may differ in the last bit).
"""
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np

REPO = Path(__file__).resolve().parents[1]

_SCRIPT = r'''
import json
import numpy as np
from bogie_sim_ros.physics import model as mdl
from bogie_sim_ros.physics._jit import JIT_ENABLED
from bogie_sim_ros.physics.brake_actuator import BrakeActuators
from bogie_sim_ros.physics.params import resolve_params
from bogie_sim_ros.physics.speed_sensor import SpeedSensors
p = resolve_params({'brake.actuator': 'pneumatic', 'speed_sensor.noise': 2e-5,
                    'speed_sensor.method': 'period', 'speed_sensor.delay': 0.013})
act = BrakeActuators(p, 2, 1e-3)
sen = SpeedSensors(p, 2)
# the two wheelsets' forward speeds in the velocity vector (model layout: NQB per body)
idx = np.array([mdl.NQB * i + mdl.IX for i in range(2)])
u = np.zeros(2 * mdl.NQB)
u[idx] = [20.0, 19.0]
cmd = np.zeros(2)
pressures, omegas, counts = [], [], []
act.set_pressure_demand(0, 3.8e5)
act.set_pressure_demand(1, 2.0e5)
theta = np.array([0.3, 1.1])
for k in range(3000):
    if k == 1200:
        act.set_hold_valve(0, True)
    if k == 1800:
        act.set_dump_valve(0, True)
        act.set_dump_valve(1, True)
    act.step(1e-3, u, idx, cmd)
    omega = np.array([50.0 - 0.01 * k, 40.0 + 5.0 * np.sin(0.004 * k)])
    new = theta + omega * 1e-3
    sen.step(k * 1e-3, 1e-3, theta, new)
    theta = new
    pressures.append(act.pressure.tolist())
    omegas.append(sen.angular_velocity.tolist())
    counts.append(sen.pulse_count)
print(json.dumps({'jit': JIT_ENABLED, 'pressures': pressures, 'omegas': omegas,
                  'counts': counts, 'torque': cmd.tolist(), 'air': act.air_used.tolist()}))
'''


def _run(disable_jit):
    env = dict(os.environ)
    env.pop('NUMBA_DISABLE_JIT', None)
    env['BOGIE_SIM_DISABLE_JIT'] = '1' if disable_jit else '0'
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    out = subprocess.run([sys.executable, '-c', _SCRIPT], env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    return json.loads(out.stdout)


def test_plant_kernels_compiled_and_plain_python_agree():
    compiled, plain = _run(False), _run(True)
    assert compiled['jit'] and not plain['jit']
    assert compiled['counts'] == plain['counts']
    assert compiled['omegas'] == plain['omegas']
    np.testing.assert_allclose(compiled['pressures'], plain['pressures'], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(compiled['torque'], plain['torque'], rtol=1e-12)
    np.testing.assert_allclose(compiled['air'], plain['air'], rtol=1e-12)
