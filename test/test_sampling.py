"""The offline record's row (analysis/sampling.py) holds the numbers of the state snapshots.

``sample`` reads the state arrays directly (a snapshot object per wheelset costs as much as
two or three steps); the reference here is the row built from the documented
``Simulation.wheelsets`` snapshots, field by field in the order of ``columns``. Both take the
same floating-point operations on the same doubles, so they must agree exactly.
"""
from pathlib import Path

import pytest

from bogie_sim_ros.analysis.sampling import columns, sample
from bogie_sim_ros.physics import Simulation

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def _row_from_snapshots(sim):
    row = [sim.time]
    wheelsets = sim.wheelsets
    for ws in wheelsets:
        row += [ws.speed, ws.angular_velocity, ws.lateral_displacement, ws.yaw,
                ws.brake_torque, sum(ws.longitudinal_creep_forces), int(ws.skid),
                ws.distance, ws.slip_ratio, *ws.normal_loads, *ws.flange_forces]
    _, frame_velocity = sim.frame_state()
    row += [sim.frame_lateral_displacement(), float(frame_velocity[0])]
    for ws in wheelsets:
        row += [ws.brake_cylinder_pressure, ws.brake_air_used, ws.sensor_angular_velocity,
                ws.sensor_pulse_count]
    for ws in wheelsets:
        row += list(ws.friction_coefficients)
    return row


# (file, overrides, times to sample at): the track shift of Fig. 7 (lateral displacement from
# the shifted centreline), the skid of Fig. 9 (skid flag set), the pneumatic plant and its
# sensors on the four-axle vehicle (pressure, air, sensed rate, pulse count)
CASES = [
    ('paper_fig07.yaml', {}, (0.0, 0.9, 2.0)),
    ('paper_fig09.yaml', {}, (2.4, 3.5)),
    ('four_axle_vehicle.yaml', {'brake.actuator': 'pneumatic'}, (0.0, 0.6)),
]


@pytest.mark.parametrize('name, overrides, times', CASES, ids=[c[0] for c in CASES])
def test_sample_equals_the_row_of_the_snapshots(name, overrides, times):
    sim = Simulation.from_params_file(CONFIG / name, overrides=overrides)
    if sim.plant.pneumatic:
        for i in range(sim.num_wheelsets):
            sim.set_brake_pressure_demand(i, 3.8e5)
    skids = 0
    for t in times:
        sim.advance(t - sim.time)
        row = sample(sim)
        assert len(row) == len(columns(sim.num_wheelsets))
        assert row == _row_from_snapshots(sim)
        assert [type(v) for v in row] == [type(v) for v in _row_from_snapshots(sim)]
        skids += sum(int(ws.skid) for ws in sim.wheelsets)
    if name == 'paper_fig09.yaml':
        assert skids > 0        # the skid column is exercised, not only its zero
