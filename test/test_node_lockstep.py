"""Lock step, parameter file, namespaces and remapping, and agreement with the offline run.

Two simulators run the paper's Fig. 9 scenario (``config/paper_fig09.yaml``: 25 m/s, 25 kN m
brake from t = 2.5 s) in one DDS domain, started paused under /wagon1 and /wagon2 (the second
one also renamed and with ``joint_states`` remapped). Stepped through the ``step`` service with
the same commands they publish bit-identical states, equal to ``bogie_sim run`` of the same
file; a command sent to one does not reach the other.
"""
import csv
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from ros_harness import CONFIG, RELIABLE_QOS, NodeProcess, RosClient, pick_domain_id
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros

PARAMS = CONFIG / 'paper_fig09.yaml'
A, B = '/wagon1/bogie_sim', '/wagon2/sim_b'
N_STEPS = 300  # publish periods of 10 ms: 3 s, through the brake application at 2.5 s
TOPICS = [  # (type, topic relative to the namespace on A, on B)
    (Float64, 'wheelset_0/speed', 'wheelset_0/speed'),
    (Float64, 'wheelset_0/angular_velocity', 'wheelset_0/angular_velocity'),
    (Float64, 'wheelset_0/lateral_displacement', 'wheelset_0/lateral_displacement'),
    (Odometry, 'wheelset_0/odom', 'wheelset_0/odom'),
    (WrenchStamped, 'wheelset_0/left_contact', 'wheelset_0/left_contact'),
    (WrenchStamped, 'wheelset_0/right_contact', 'wheelset_0/right_contact'),
    (JointState, 'joint_states', 'wheel_joints'),
]


@pytest.fixture(scope='module')
def wagons():
    domain = pick_domain_id()
    common = ['--params-file', str(PARAMS)]
    a = NodeProcess(domain, ['--paused'], [*common, '-r', '__ns:=/wagon1'])
    b = NodeProcess(domain, ['--paused'], [
        *common, '-r', '__ns:=/wagon2', '-r', '__node:=sim_b', '-r', 'joint_states:=wheel_joints',
        '-p', 'publish_clock:=false'])  # one /clock per domain
    client = RosClient(domain)
    rec = {}
    for msg_type, ta, tb in TOPICS:
        rec[('a', ta)] = client.record(msg_type, f'/wagon1/{ta}', RELIABLE_QOS)
        rec[('b', ta)] = client.record(msg_type, f'/wagon2/{tb}', RELIABLE_QOS)
    rec['diag'] = client.record(DiagnosticArray, '/diagnostics', RELIABLE_QOS)
    # closed however the set-up ends: a node left running would load the machine for the rest
    # of the run (paused, it never exits by itself)
    try:
        try:
            client.wait_for_topics(['/wagon1/wheelset_0/speed', '/wagon2/wheel_joints'])
            count_pubs, count_subs = client.node.count_publishers, client.node.count_subscribers
            client.wait_for(lambda: all(count_pubs(f'/wagon{n}/wheelset_0/odom') for n in (1, 2)),
                            what='publishers')
            client.wait_for(lambda: all(count_subs(f'/wagon{n}/wheelset_0/lateral_force')
                                        for n in (1, 2)), what='subscriptions')
        except AssertionError:
            print(a.output(), b.output())
            raise
        # Both nodes started: the physics thread publishes /diagnostics only after the initial
        # (t = 0) state went out (a node may wait about a second for a namesake's claim first).
        client.wait_for(lambda: {f'{A}: simulator', f'{B}: simulator'} <= {
            s.name for _, m in rec['diag'] for s in m.status}, timeout=60.0, what='both started')
        client.spin_for(0.2)  # let the initial (t = 0) state published at start-up come in
        for key, received in rec.items():
            if key != 'diag':
                received.clear()
        yield client, rec, (a, b)
    finally:
        client.close()
        a.close()
        b.close()


def _step_both(client, rec, n):
    counts = {k: len(v) for k, v in rec.items() if k != 'diag'}
    for _ in range(n):
        for ns in ('/wagon1', '/wagon2'):  # services are relative to the namespace
            response = client.call(Trigger, f'{ns}/step')
            assert response.success, response.message
    client.wait_for(lambda: all(len(rec[k]) == c + n for k, c in counts.items()),
                    timeout=20.0, what='every stepped state')


def _command(diag, node: str, name: str):
    for _, array in reversed(diag):
        for status in array.status:
            if status.name == f'{node}: wheelset_0':
                return {kv.key: kv.value for kv in status.values}[f'command.{name}']
    return None


def _assert_identical(rec, start=0):
    for _, ta, _ in TOPICS:
        a = [m for _, m in rec[('a', ta)][start:]]
        b = [m for _, m in rec[('b', ta)][start:]]
        assert len(a) == len(b) > 0
        assert a == b, f'{ta} differs between the two lock-stepped simulators'


def test_lock_step_is_bit_identical_and_matches_the_offline_run(wagons, tmp_path):
    client, rec, _ = wagons
    _step_both(client, rec, N_STEPS)
    _assert_identical(rec)
    stamps = [m.header.stamp for _, m in rec[('a', 'wheelset_0/odom')]]
    assert [s.sec * 10**9 + s.nanosec for s in stamps] == [
        k * 10_000_000 for k in range(1, N_STEPS + 1)]
    # the offline run of the same file
    out = tmp_path / 'fig09.csv'
    subprocess.run([sys.executable, '-m', 'bogie_sim_ros.cli', 'run', str(PARAMS), '--duration',
                    f'{N_STEPS / 100.0}', '--csv', str(out)], check=True, capture_output=True)
    with open(out, newline='') as f:
        rows = list(csv.DictReader(f))[1:]  # row 0 is t = 0, before the first step
    assert len(rows) == N_STEPS
    for k, row in enumerate(rows):
        assert float(row['time']) == pytest.approx((k + 1) * 0.01, abs=1e-9)
        for col, topic in (('speed', 'wheelset_0/speed'),
                           ('angular_velocity', 'wheelset_0/angular_velocity'),
                           ('lateral_displacement', 'wheelset_0/lateral_displacement')):
            assert rec[('a', topic)][k][1].data == pytest.approx(
                float(row[f'wheelset_0_{col}']), rel=1e-9, abs=1e-12), (col, row['time'])
    # Fig. 9: braked from 2.5 s, the wheel decelerates much faster than the vehicle (skid)
    omega = [m.data for _, m in rec[('a', 'wheelset_0/angular_velocity')]]
    speed = [m.data for _, m in rec[('a', 'wheelset_0/speed')]]
    assert omega[-1] * 0.425 < 0.8 * speed[-1]
    joints = rec[('b', 'wheelset_0/speed')]
    assert joints


def test_same_commands_give_identical_states(wagons):
    client, rec, _ = wagons
    start = len(rec[('a', 'wheelset_0/speed')])
    pubs = [client.publisher(Float64, f'/wagon{n}/wheelset_0/lateral_force') for n in (1, 2)]
    for pub in pubs:
        client.wait_for_subscribers(pub)
    diag = rec['diag']
    for pub, node in zip(pubs, (A, B), strict=True):
        client.publish_until(pub, Float64(data=5000.0),
                             lambda node=node: _command(diag, node, 'lateral_force') == '5000.0',
                             what=f'the lateral force reaching {node}')
    _step_both(client, rec, 20)
    _assert_identical(rec, start)


def test_a_command_to_one_namespace_leaves_the_other_alone(wagons):
    client, rec, _ = wagons
    start = len(rec[('a', 'wheelset_0/lateral_displacement')])
    pub = client.publisher(Float64, '/wagon1/wheelset_0/lateral_force')
    diag = rec['diag']
    client.publish_until(pub, Float64(data=10_000.0),
                         lambda: _command(diag, A, 'lateral_force') == '10000.0',
                         what='the lateral force reaching wagon1')
    _step_both(client, rec, 20)
    ya = [m.data for _, m in rec[('a', 'wheelset_0/lateral_displacement')][start:]]
    yb = [m.data for _, m in rec[('b', 'wheelset_0/lateral_displacement')][start:]]
    assert abs(ya[-1] - yb[-1]) > 1e-5
    assert _command(diag, B, 'lateral_force') == '5000.0'


def test_parameter_file_names_and_remapping(wagons):
    client, rec, _ = wagons
    values = client.get_parameters(A, ['initial_speed', 'wheel_profile', 'brake_schedule.times',
                                       'brake_schedule.torques', 'friction_coefficient'])
    assert values['initial_speed'] == 25.0
    assert values['wheel_profile'] == 'paper_profile'
    assert list(values['brake_schedule.times']) == [2.5]
    assert list(values['brake_schedule.torques']) == [25000.0]
    assert list(values['friction_coefficient']) == [0.3]
    assert client.get_parameters(B, ['publish_clock'])['publish_clock'] is False
    names = {s.name for _, array in rec['diag'] for s in array.status}
    assert {f'{A}: simulator', f'{A}: wheelset_0', f'{B}: simulator',
            f'{B}: wheelset_0'} <= names
    types = client.topic_types()
    assert types['/wagon2/wheel_joints'] == ['sensor_msgs/msg/JointState']
    assert '/wagon2/joint_states' not in types
