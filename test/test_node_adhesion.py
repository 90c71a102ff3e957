"""The node's adhesion interface over DDS.

``wheelset_<i>/adhesion`` (mean of both rails), both rails in the diagnostics, zones changed while
running (a refused change keeps the old zones).

One node for the module: the default single-wheelset bogie with a zone on the left rail at
mu = 0.1 over all the track it covers (the right rail keeps friction_coefficient = 0.3).
"""
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.parameter import Parameter
from ros_harness import NodeProcess, started_client
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros

NODE = '/bogie_sim'
ZONE_ARGS = ['-p', 'adhesion_zones.start:=[-5.0]', '-p', 'adhesion_zones.end:=[5000.0]',
             '-p', 'adhesion_zones.friction_coefficient:=[0.1]',
             '-p', 'adhesion_zones.rail:=[left]']


@pytest.fixture(scope='module')
def zone_client(domain):
    with (NodeProcess(domain, ros_args=ZONE_ARGS) as proc,
          started_client(domain, ['/wheelset_0/adhesion', '/diagnostics'], proc) as c):
        yield c


def _diag_values(array: DiagnosticArray, suffix: str) -> dict:
    for status in array.status:
        if status.name.endswith(suffix):
            return {kv.key: kv.value for kv in status.values}
    raise KeyError(suffix)


def _latest(client, topic, predicate, what):
    msgs = client.record(Float64, topic)
    client.wait_for(lambda: msgs and predicate(msgs[-1][1].data), what=what)
    return msgs[-1][1].data


def test_adhesion_topic_is_the_mean_of_both_rails(zone_client):
    types = zone_client.topic_types()
    assert types['/wheelset_0/adhesion'] == ['std_msgs/msg/Float64']
    # (0.1 + 0.3) / 2, exactly as the simulation computes it
    assert _latest(zone_client, '/wheelset_0/adhesion', lambda v: True,
                   'an adhesion message') == pytest.approx(0.2, abs=1e-12)


def test_diagnostics_carry_both_rails(zone_client):
    diags = zone_client.record(DiagnosticArray, '/diagnostics')

    def has_values():
        return any(s.name.endswith('wheelset_0') for _, m in diags for s in m.status)

    zone_client.wait_for(has_values, what='wheelset diagnostics')
    values = _diag_values([m for _, m in diags if any(
        s.name.endswith('wheelset_0') for s in m.status)][-1], 'wheelset_0')
    assert float(values['friction_coefficient_left']) == pytest.approx(0.1)
    assert float(values['friction_coefficient_right']) == pytest.approx(0.3)


def test_zones_change_while_running_and_a_bad_change_keeps_the_old_ones(zone_client):
    results = zone_client.set_parameters(
        NODE, [Parameter('adhesion_zones.friction_coefficient', value=[0.05])])
    assert results[0].successful, results[0].reason
    _latest(zone_client, '/wheelset_0/adhesion', lambda v: abs(v - 0.175) < 1e-9,
            'the new zone mu on the topic')
    # end before start: refused with the parameter, the value and the reason
    results = zone_client.set_parameters(NODE, [Parameter('adhesion_zones.end', value=[-10.0])])
    assert not results[0].successful
    assert "'adhesion_zones.end'" in results[0].reason and 'start < end' in results[0].reason
    assert zone_client.get_parameters(NODE, ['adhesion_zones.end']) == {
        'adhesion_zones.end': [5000.0]}
    assert _latest(zone_client, '/wheelset_0/adhesion', lambda v: True,
                   'an adhesion message') == pytest.approx(0.175, abs=1e-9)
    # an unknown rail is refused by the schema
    results = zone_client.set_parameters(
        NODE, [Parameter('adhesion_zones.rail', value=['middle'])])
    assert not results[0].successful and "'middle'" in results[0].reason


def test_wheelset_status_values_name_both_rails():
    # the status builder alone (no DDS): the two rails' friction coefficients as values
    from types import SimpleNamespace

    from bogie_sim_ros.ros import messages

    ws = SimpleNamespace(skid=False, flange_contact=(False, False), speed=20.0,
                         angular_velocity=47.0, slip_ratio=0.0, lateral_displacement=0.0,
                         distance=1.0, brake_torque=0.0, friction_coefficients=(0.05, 0.3))
    status = messages.wheelset_status('/bogie_sim', 1, ws, {})
    values = {kv.key: kv.value for kv in status.values}
    assert values['friction_coefficient_left'] == '0.05'
    assert values['friction_coefficient_right'] == '0.3'


def test_the_parameters_show_the_values_in_use_where_others_set_them(domain):
    # A named characteristic sets k_A, k_S, fall_A and fall_B from one source (param_schema:
    # Polach 2005 Table 2, wet row: 0.30, 0.10, 0.40, 0.20); the wake margin not given is
    # bounded by a tenth of the publish period (params.WAKE_MARGIN_FRACTION: 1e-4 s at
    # 1000 Hz, below the 5e-4 s default). `ros2 param get` must show those, not the schema's
    # defaults (1, 1, 1, 0 and 5e-4).
    names = ['adhesion.k_A', 'adhesion.k_S', 'adhesion.fall_A', 'adhesion.fall_B',
             'publish_wake_margin']
    # in a namespace of its own: the module's node runs on the same domain
    args = ['-r', '__ns:=/named', '-p', 'adhesion.characteristic:=polach_wet',
            '-p', 'publish_rate:=1000.0']
    with (NodeProcess(domain, ros_args=args) as proc,
          started_client(domain, ['/named/wheelset_0/adhesion'], proc) as client):
        shown = client.get_parameters('/named' + NODE, names)
    assert shown == pytest.approx({'adhesion.k_A': 0.30, 'adhesion.k_S': 0.10,
                                   'adhesion.fall_A': 0.40, 'adhesion.fall_B': 0.20,
                                   'publish_wake_margin': 1e-4}, rel=1e-12)
